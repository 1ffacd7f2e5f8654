"""The player's scheduling loop and publisher QoS (used by ``play``).

Times: bag log times in ns; wall clock = time.monotonic().
"""

import time
from typing import Dict, List


def publisher_qos(offers: List[Dict]):
    """The QoS to offer on replay: the recorded one when all publishers agreed."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    reliability, durability = ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE
    if offers:
        rel = {o.get('reliability') for o in offers}
        dur = {o.get('durability') for o in offers}
        if rel == {'best_effort'}:
            reliability = ReliabilityPolicy.BEST_EFFORT
        if dur == {'transient_local'}:
            durability = DurabilityPolicy.TRANSIENT_LOCAL
    depth = 1000
    if durability == DurabilityPolicy.TRANSIENT_LOCAL:
        depth = max(1, max(int(o.get('depth') or 0) for o in offers))
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
                      durability=durability)


def _compatible(offered, requested) -> bool:
    """Whether a subscription (``requested``, as the graph reports it) can match a publisher
    offering ``offered``: reliability and durability only (the graph reports unset
    deadlines and leases as infinite, which rclpy's full check takes for set ones)."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    if requested.reliability == ReliabilityPolicy.RELIABLE and \
            offered.reliability == ReliabilityPolicy.BEST_EFFORT:
        return False
    return not (requested.durability == DurabilityPolicy.TRANSIENT_LOCAL and
                offered.durability == DurabilityPolicy.VOLATILE)


class ReadyListener:
    """The /wdm/ready announcements (wdm_ros.readiness) as the player's wait sees them."""

    def __init__(self, node) -> None:
        from rclpy.executors import SingleThreadedExecutor

        from wdm_ros.readiness import Announcements
        self.announcements = Announcements(node)
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)

    def table(self) -> Dict[str, Dict[str, int]]:
        """node name -> {topic: publishers its subscription has matched}."""
        return self.announcements.table

    def spin(self, seconds: float) -> None:
        """Take announcements for up to ``seconds`` s."""
        self.executor.spin_once(timeout_sec=seconds)


def wait_for_discovered(node, pubs, timeout: float, stop, quiet_s: float = 1.5,
                        settle_s: float = 0.5, announced=None, spin=None):
    """Wait until every publisher has matched each QoS-compatible subscription the graph
    shows on its topic (the subscribers already running when play starts).

    Returns once a QoS-compatible subscription on one of the topics has been discovered (another node
    alone is not enough: the graph may show an unrelated node before the subscribers), all are matched
    (the publisher's side), no
    new node or subscription has appeared for ``quiet_s`` s (the running participants are
    still being discovered), every subscriber node that announces on /wdm/ready
    (``announced()``: node name -> {topic: matched publishers}, wdm_ros.readiness) reports
    the topic's publishers matched on its side too, and the last match is ``settle_s`` s old
    (the subscriber's side of the match for nodes that do not announce, which the publisher
    cannot observe); or after ``timeout`` s (so a graph without a subscriber on the topics costs the full timeout).
    ``spin(seconds)`` services the node's subscriptions while waiting (else it sleeps).
    Returns (subscriptions seen, topics still unmatched).
    """
    t0 = time.monotonic()
    last_change = last_match = t0
    previous = None
    own = (node.get_name(), node.get_namespace())
    nodes = set()
    while True:
        now = time.monotonic()
        seen_nodes = set(node.get_node_names_and_namespaces()) - {own}
        if not seen_nodes <= nodes:
            nodes |= seen_nodes
            last_change = now
        total, pending, state = 0, [], []
        for pub in pubs.values():
            wanted = 0
            for info in node.get_subscriptions_info_by_topic(pub.topic_name):
                wanted += int(_compatible(pub.qos_profile, info.qos_profile))
            matched = pub.get_subscription_count()
            total += wanted
            state.append((wanted, matched))
            if matched < wanted or _unannounced(node, pub.topic_name, announced):
                pending.append(pub.topic_name)
        if state != previous:
            if previous is None or any(w > pw for (w, _), (pw, _) in zip(state, previous)):
                last_change = now
            if previous is None or any(m > pm for (_, m), (_, pm) in zip(state, previous)):
                last_match = now
            previous = state
        if stop['flag'] or now - t0 >= timeout:
            return total, pending
        if total and not pending and now - last_change >= quiet_s and \
                now - last_match >= settle_s:
            return total, pending
        if spin is not None:
            spin(0.02)
        else:
            time.sleep(0.02)


def _unannounced(node, topic: str, announced) -> bool:
    """True while a subscriber node of ``topic`` that announces on /wdm/ready has not yet matched, on its own
    (reader) side, every publisher of the topic the graph shows, or while its subscription is not yet in this
    node's graph at all (its announcement, latched, can arrive before discovery shows its endpoints: the
    publisher could not have matched it yet)."""
    if announced is None:
        return False
    table = announced()
    need = node.count_publishers(topic)
    subscribers = {info.node_name for info in node.get_subscriptions_info_by_topic(topic)}
    for name, matched in table.items():
        got = matched.get(topic)
        if got is not None and (name not in subscribers or got < need):
            return True
    return False


def wait_for_subscribers(pubs, timeout: float, stop, needed: int = 1) -> None:
    deadline = time.monotonic() + timeout
    while timeout > 0 and not stop['flag'] and time.monotonic() < deadline:
        if all(p.get_subscription_count() >= needed for p in pubs.values()):
            return
        time.sleep(0.05)


def play_once(reader, pubs, clock_pub, args, stop, log, upgrades=None) -> int:
    """Publish the bag once on ``pubs`` ({topic: publisher}) with its recorded timing; ``upgrades``
    ({topic: bytes -> bytes}, wdm_bags/upgrade.py) converts a topic recorded with an older type definition.
    Returns the number of messages published."""
    upgrades = upgrades or {}
    from rosgraph_msgs.msg import Clock
    bag0 = reader.start_ns + int(args.start_offset * 1e9)
    spin = args.spin_us * 1e-6
    clock_period = 1.0 / args.clock if args.clock else 0.0
    wall0 = None
    next_clock = 0.0
    count = 0

    def publish_clock(bag_ns: int) -> None:
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(int(bag_ns), 1_000_000_000)
        clock_pub.publish(msg)

    for item in reader.messages(topics=list(pubs), start_ns=bag0):
        if wall0 is None:  # start the clock once the first message is at hand
            wall0 = time.monotonic()
            next_clock = wall0
        target = wall0 + (item.log_time - bag0) / 1e9 / args.rate
        while True:
            if stop['flag']:
                return count
            now = time.monotonic()
            if clock_pub is not None and now >= next_clock:
                publish_clock(bag0 + (now - wall0) * args.rate * 1e9)
                next_clock += clock_period
                continue
            remaining = target - now
            if remaining <= 0:
                break
            wake = min(target, next_clock) if clock_pub is not None else target
            gap = wake - now - spin
            if gap > 0:
                time.sleep(min(gap, 0.1))
        up = upgrades.get(item.topic)
        pubs[item.topic].publish(item.data if up is None else up(item.data))
        if args.timing_log:
            log.append((item.topic, item.log_time, time.monotonic_ns()))
        count += 1
    return count


