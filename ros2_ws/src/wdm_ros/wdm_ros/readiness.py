"""Start-up handshake on /wdm/ready: no lockstep step is published before every consumer has matched.

Why a count gate plus a sleep was not enough: a DDS writer and a reader match each other
independently.  ``Publisher.get_subscription_count()`` tells the writer side only; a VOLATILE
reader that has not yet matched the writer drops (never receives) what the writer sends in
between, so a recording lost its first steps under load even after a 1 s settle.

The handshake checks every writer -> reader edge from both ends:

* Reader side -- :class:`Announcer`.  plant_sim, adaptive_controller, the excitation node,
  and the bag recorder announce, on the latched topic
  ``/wdm/ready`` (std_msgs/String, JSON; RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1 per node),
  their node name and, for each topic subscribed, how many publishers its subscription
  has matched (``Subscription.get_publisher_count()``, the reader's own match state).  It
  re-announces whenever a count changes.  Announcing never waits for anything, so the
  handshake cannot deadlock.
* Writer side -- :class:`ReadyGate`.  A node whose first data must reach everyone (the
  lockstep plant, the controller, the excitation node) opens its gate only when, for every
  node named in its ``ready_wait_for`` parameter, that node's announcement has arrived and
  lists, for each topic this node publishes and that node subscribes to, at least as many
  matched publishers as this node sees in its graph (itself included); and its own publishers
  have matched (``get_subscription_count()``) at least as many subscriptions as there are
  such consumers, and at least as many as the QoS-compatible subscriptions of the topic in
  its graph (so an extra monitoring tool cannot stand in for a recorder that has not matched
  yet).  Only then does it publish its first message.

Every edge that carries a step is therefore matched at the writer (checked by the writer)
and at the reader (announced by the reader, and the announcement is latched, so it reaches
the writer whenever the two discover each other) before the first step exists.  RELIABLE
delivery between matched endpoints then loses nothing.  This is a condition, not a delay:
under any load the gate just opens later.  The announcements on /wdm/ready are themselves
TRANSIENT_LOCAL, so they are not subject to the race they close.  The polls run on a steady
clock: a use_sim_time node's own timers stand still until /clock runs, i.e. until after this.

Limits: node names must be unique in the domain (as ROS requires anyway); a consumer that
subscribes to a topic only after discovering its publisher (a recorder in ``--all`` mode
for a topic it did not subscribe at start-up) is covered from the moment it has subscribed.
"""

import json
import os
from typing import Callable, Dict, Iterable, List, Mapping, Sequence

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSCompatibility,
    QoSProfile,
    ReliabilityPolicy,
    qos_check_compatible,
)
from std_msgs.msg import String

from wdm_ros.topics import READY

POLL_PERIOD_S = 0.05   # s between match-state polls (the handshake's latency, not a settle time)


def _poll_timer(node: Node, callback):
    """A steady-clock timer: with use_sim_time a node's own timers stand still until /clock runs,
    and /clock runs only after this handshake."""
    return node.create_timer(POLL_PERIOD_S, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))


def ready_qos() -> QoSProfile:
    """QoS of /wdm/ready: RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 1 (each node's newest announcement)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def parse_wait_for(text: str) -> List[str]:
    """Node names from a ``ready_wait_for`` value: comma-separated, blanks ignored."""
    names = [n.strip() for n in str(text).split(',') if n.strip()]
    for n in names:
        if not n.replace('_', 'a').isalnum() or n[0].isdigit():
            raise ValueError(f"{n!r} is not a ROS node name (give node names, comma-separated, "
                             f"e.g. 'adaptive_controller,wdm_bag_recorder')")
    return names


def gate_problems(published: Mapping[str, int], own_publishers: Mapping[str, int],
                  graph_compatible_subs: Mapping[str, int], wait_for: Sequence[str],
                  announcements: Mapping[str, Mapping[str, int]]) -> List[str]:
    """What still keeps a ReadyGate closed (empty list = open).  Pure logic, no ROS calls.

    published: topic -> matched subscription count of this node's publisher (writer side).
    own_publishers: topic -> publishers of the topic this node sees in its graph (>= 1).
    graph_compatible_subs: topic -> QoS-compatible subscriptions of the topic in the graph.
    wait_for: node names that must have announced.
    announcements: node -> {topic: matched publisher count} (reader side, as announced).
    """
    problems = []
    for name in wait_for:
        if name not in announcements:
            problems.append(f'no announcement from {name} yet')
    for topic, matched in published.items():
        consumers = [n for n in wait_for if topic in announcements.get(n, {})]
        need_pubs = max(1, own_publishers.get(topic, 1))
        for n in consumers:
            got = announcements[n][topic]
            if got < need_pubs:
                problems.append(f'{n} has matched {got} of {need_pubs} publisher(s) of {topic}')
        need = max(len(consumers), graph_compatible_subs.get(topic, 0))
        if matched < need:
            problems.append(f'{topic}: {matched} of {need} subscription(s) matched here')
    return problems


def wait_all_acked(publishers: Iterable, timeout_s: float = 5.0) -> List[str]:
    """At the end of a run: wait (at most ``timeout_s`` s in all) until every matched reliable
    reader has acknowledged every message of ``publishers``; return the topics still unacknowledged."""
    import time

    from rclpy.duration import Duration
    end = time.monotonic() + timeout_s
    late = []
    for pub in publishers:
        left = max(0.0, end - time.monotonic())
        if not pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))):
            late.append(pub.topic_name)
    return late


class Announcer:
    """Announces this node's reader-side match state on /wdm/ready (latched), on every change.

    ``subscriptions``: a callable returning the node's subscriptions to report (so a recorder
    that adds subscriptions later reports them too).
    """

    def __init__(self, node: Node, subscriptions: Callable[[], Iterable]) -> None:
        self.node = node
        self.subscriptions = subscriptions
        self.last = None
        self.pub = node.create_publisher(String, READY, ready_qos())
        self.timer = _poll_timer(node, self.update)
        self.update()

    def state(self) -> Dict[str, int]:
        """topic -> matched publisher count of this node's subscription (the smallest, if several)."""
        out: Dict[str, int] = {}
        for sub in self.subscriptions():
            if sub.topic_name == READY:
                continue
            count = sub.get_publisher_count()
            out[sub.topic_name] = min(count, out.get(sub.topic_name, count))
        return out

    def update(self) -> None:
        """Publish the match state if it changed since the last announcement."""
        state = self.state()
        if state == self.last:
            return
        self.last = state
        self.pub.publish(String(data=json.dumps(
            {'node': self.node.get_name(), 'pid': os.getpid(), 'matched': state}, sort_keys=True)))


def announcements_qos() -> QoSProfile:
    """QoS of a /wdm/ready reader: RELIABLE, TRANSIENT_LOCAL, KEEP_LAST 100 (every node's newest)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def parse_announcement(text: str) -> tuple:
    """(node name, {topic: matched publisher count}) of one /wdm/ready message; ValueError if malformed."""
    try:
        ann = json.loads(text)
        return str(ann['node']), {str(k): int(v) for k, v in ann['matched'].items()}
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ValueError(f'malformed announcement on {READY}: {text!r}') from exc


class Announcements:
    """The newest /wdm/ready announcement of every node (``table``: node -> {topic: matched publishers}).

    For tools that wait on the reader side of their subscribers without a gate of their own
    (the bag player); ``on_change`` is called after each new announcement.
    """

    def __init__(self, node: Node, on_change: Callable[[], None] = lambda: None) -> None:
        self.node = node
        self.table: Dict[str, Dict[str, int]] = {}
        self.on_change = on_change
        self.sub = node.create_subscription(String, READY, self._on_ready, announcements_qos())

    def _on_ready(self, msg: String) -> None:
        try:
            name, matched = parse_announcement(msg.data)
        except ValueError as exc:
            self.node.get_logger().warning(f'ignoring a {exc}')
            return
        self.table[name] = matched
        self.on_change()


class ReadyGate:
    """Opens (once, for good) when the handshake holds for ``publishers``; then calls ``on_open``.

    ``wait_for``: node names (the ``ready_wait_for`` parameter); empty = open at once.
    """

    def __init__(self, node: Node, publishers: Sequence, wait_for: Sequence[str],
                 on_open: Callable[[], None] = lambda: None) -> None:
        self.node = node
        self.publishers = list(publishers)
        self.wait_for = list(wait_for)
        self.on_open = on_open
        self.announcements: Dict[str, Dict[str, int]] = {}
        self.open = False
        self.timer = None
        if not self.wait_for:
            self.open = True
            return
        self.listener = Announcements(node, self.check)
        self.announcements = self.listener.table
        self.timer = _poll_timer(node, self.check)

    def _compatible_subs(self, pub) -> int:
        n = 0
        for info in self.node.get_subscriptions_info_by_topic(pub.topic_name):
            compat, _ = qos_check_compatible(pub.qos_profile, info.qos_profile)
            n += compat != QoSCompatibility.ERROR
        return n

    def problems(self) -> List[str]:
        """What still keeps the gate closed (empty once open)."""
        if self.open:
            return []
        published = {p.topic_name: p.get_subscription_count() for p in self.publishers}
        own = {p.topic_name: self.node.count_publishers(p.topic_name) for p in self.publishers}
        subs = {p.topic_name: self._compatible_subs(p) for p in self.publishers}
        return gate_problems(published, own, subs, self.wait_for, self.announcements)

    def check(self) -> bool:
        """Evaluate the handshake; open the gate (and call on_open) when it holds."""
        if self.open:
            return True
        problems = self.problems()
        if problems:
            self.node.get_logger().info('start-up handshake: waiting: ' + '; '.join(problems),
                                        throttle_duration_sec=2.0)
            return False
        self.open = True
        if self.timer is not None:
            self.timer.cancel()
        matched = ', '.join(f'{p.topic_name}: {p.get_subscription_count()}' for p in self.publishers)
        self.node.get_logger().info(f'start-up handshake complete ({", ".join(self.wait_for)} ready; '
                                    f'matched subscriptions {matched})')
        self.on_open()
        return True
