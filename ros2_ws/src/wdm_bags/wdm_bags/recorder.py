"""The recorder's node wiring: raw subscriptions, discovery, QoS adaptation, the BagWriter.

Used by ``record`` (the CLI).  Receive time = the middleware's received_timestamp.
"""

import importlib
import sys
import time
from typing import Dict, List, Optional

from . import bagfile as bf

# The rig's topics and their types.  These are subscribed at start-up, before discovery, with
# the rig QoS (wdm_ros.topics.rig_qos: RELIABLE + VOLATILE, which also matches the latched
# /wdm/estimates_array publisher), so a fast (lockstep) run is recorded from its first message;
# the bag's QoS record comes from the real publishers' offers.
RIG_TYPES = {
    '/wdm/encoder': 'wdm_msgs/msg/EncoderReading',
    '/wdm/wing_cmd': 'wdm_msgs/msg/WingCommand',
    '/wdm/wing_angle': 'wdm_msgs/msg/WingAngle',
    '/wdm/estimates': 'wdm_msgs/msg/ParameterEstimates',
    '/wdm/estimates_array': 'std_msgs/msg/Float64MultiArray',
    '/wdm/controller_state': 'wdm_msgs/msg/ControllerState',
    '/clock': 'rosgraph_msgs/msg/Clock',
}
RIG_TOPICS = list(RIG_TYPES)
SUB_DEPTH = 10000          # 10 s of the encoder at 1 kHz queued in the middleware
DRAIN_BATCH = 10000
PENDING_LIMIT_S = 2.0    # hold a topic's early messages this long for its publishers to show


def _import_type(msgtype: str):
    pkg, ns, name = bf.normalize_type(msgtype).split('/')
    return getattr(importlib.import_module(f'{pkg}.{ns}'), name)


def _qos_dict(q) -> Dict:
    return bf.make_qos(int(q.history), q.depth, int(q.reliability), int(q.durability),
                       q.deadline.nanoseconds, q.lifespan.nanoseconds, int(q.liveliness),
                       q.liveliness_lease_duration.nanoseconds,
                       q.avoid_ros_namespace_conventions)


def _hash_str(type_hash) -> str:
    try:
        if type_hash is not None and int(type_hash.version) == 1:
            return 'RIHS01_' + bytes(type_hash.value).hex()
    except (AttributeError, TypeError, ValueError):
        pass
    return ''


class Recorder:
    """The recording node's wiring: discovery timer, raw subscriptions, the BagWriter.

    A topic's MCAP channel (and its metadata.yaml entry, from the same TopicInfo) is created
    once, when its publishers are known: at the discovery poll that first sees them, or at
    its first message, whichever comes first; ``offered_qos_profiles`` is then what those
    publishers offer (one profile per publisher, as rosbag2 writes it) and never changes.
    A pre-subscribed topic's messages that arrive before any publisher is visible in the
    graph are held (``pending``) and written once the channel exists.
    """

    def __init__(self, node, writer: bf.BagWriter, select) -> None:
        self.node = node
        self.writer = writer
        self.select = select
        self.channels: Dict[str, int] = {}       # topic -> channel id (created channels)
        self.subscribed: Dict[str, Dict] = {}    # topic -> {'msgtype', 'type_hash', 'since'}
        # topic -> [(recv ns, data, sent ns)] received before its channel exists
        self.pending: Dict[str, List] = {}
        self.subs = []
        self.skipped: Dict[str, str] = {}
        self.error: Optional[str] = None
        self.matched: Dict[str, int] = {}

    def report_matches(self) -> None:
        """Print 'record: matched TOPIC (N publishers)' when a topic's matched count changes
        (orchestrators such as whatif wait for these lines before starting a run)."""
        for sub in self.subs:
            count = sub.get_publisher_count()
            if count != self.matched.get(sub.topic_name, 0):
                self.matched[sub.topic_name] = count
                print(f'record: matched {sub.topic_name} ({count} publishers)',
                      file=sys.stderr, flush=True)

    def discover(self) -> None:
        """Subscribe to newly seen selected topics; create the channels of topics whose
        publishers are now known; write out held messages that waited too long."""
        for topic, types in self.node.get_topic_names_and_types():
            if topic in self.subscribed:
                if topic not in self.channels:
                    self.ensure_channel(topic)
                continue
            if topic in self.skipped or not self.select(topic):
                continue
            pubs = self.node.get_publishers_info_by_topic(topic)
            if not pubs:
                continue
            msgtype = types[0]
            try:
                cls = _import_type(msgtype)
            except (ImportError, AttributeError, ValueError):
                self.skipped[topic] = msgtype
                print(f'record: skipping {topic}: type {msgtype} is not installed',
                      file=sys.stderr, flush=True)
                continue
            offers = [_qos_dict(p.qos_profile) for p in pubs]
            self.subscribe(topic, msgtype, cls, offers, _hash_str(pubs[0].topic_type_hash))
            self.ensure_channel(topic)
        for topic in list(self.pending):
            if topic not in self.channels and \
                    time.monotonic() - self.subscribed[topic]['since'] > PENDING_LIMIT_S:
                self.ensure_channel(topic, force=True)

    def presubscribe(self) -> None:
        """Subscribe to the selected rig topics right away (known types), so a fast run is
        recorded from its first message; their channels come when the publishers do."""
        for topic, msgtype in RIG_TYPES.items():
            if not self.select(topic) or topic in self.subscribed:
                continue
            try:
                cls = _import_type(msgtype)
            except (ImportError, AttributeError):
                continue
            from wdm_ros.topics import rig_qos
            offer = _qos_dict(rig_qos())
            self.subscribe(topic, msgtype, cls, [offer], '')

    def subscribe(self, topic: str, msgtype: str, cls, offers: List[Dict],
                  type_hash: str) -> None:
        """Create the topic's raw subscription, its QoS adapted to ``offers`` (the channel
        is created later, by ensure_channel)."""
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
        reliable = all(o['reliability'] == 'reliable' for o in offers)
        latched = all(o['durability'] == 'transient_local' for o in offers)
        qos = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=SUB_DEPTH,
            reliability=(ReliabilityPolicy.RELIABLE if reliable
                         else ReliabilityPolicy.BEST_EFFORT),
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if latched
                        else DurabilityPolicy.VOLATILE))
        self.subscribed[topic] = {'msgtype': msgtype, 'type_hash': type_hash,
                                  'fallback': list(offers), 'since': time.monotonic()}
        holder: Dict = {}
        sub = self.node.create_subscription(cls, topic, self._callback(topic, cls, holder),
                                            qos, raw=True)
        holder['sub'] = sub
        self.subs.append(sub)
        print(f'record: subscribed to {topic} [{msgtype}]', file=sys.stderr, flush=True)

    def ensure_channel(self, topic: str, force: bool = False) -> Optional[int]:
        """The topic's channel id; creates the channel from the publishers' current offers.

        None while no publisher is visible (unless ``force``: then the offers assumed at
        subscription, for a topic whose publisher went away before discovery saw it).
        """
        cid = self.channels.get(topic)
        if cid is not None:
            return cid
        entry = self.subscribed[topic]
        pubs = self.node.get_publishers_info_by_topic(topic)
        if pubs:
            offers = [_qos_dict(p.qos_profile) for p in pubs]
            type_hash = entry['type_hash'] or _hash_str(pubs[0].topic_type_hash)
        elif force:
            offers, type_hash = entry['fallback'], entry['type_hash']
            print(f'record: {topic}: no publisher visible; the bag states the assumed QoS',
                  file=sys.stderr, flush=True)
        else:
            return None
        msgtype = entry['msgtype']
        try:
            encoding, text = bf.message_definition(msgtype)
        except bf.MissingDefinitionError as exc:
            print(f'record: no .msg definition for {exc} ({topic}); the bag will not be '
                  f'self-describing for it', file=sys.stderr, flush=True)
            encoding, text = 'unknown', ''
        info = bf.TopicInfo(name=topic, msgtype=msgtype, qos=offers,
                            type_hash=type_hash or bf.type_hash_from_share(msgtype),
                            schema_encoding=encoding, schema_text=text)
        try:
            cid = self.writer.add_topic(info)
            self.channels[topic] = cid
            for recv, data, sent in self.pending.pop(topic, []):
                self.writer.write(cid, recv, data, sent)
        except bf.BagWriteError as exc:
            self.error = str(exc)
            return None
        return cid

    def close_pending(self) -> None:
        """Before closing: write what is still held (channels with the assumed offers)."""
        for topic in list(self.pending):
            self.ensure_channel(topic, force=True)

    def _callback(self, topic: str, cls, holder: Dict):
        writer = self.writer

        def store(data, msg_info) -> bool:
            recv = msg_info.get('received_timestamp', 0) if msg_info else 0
            sent = msg_info.get('source_timestamp', 0) if msg_info else 0
            recv = recv or time.time_ns()
            cid = self.channels.get(topic)
            if cid is None:
                cid = self.ensure_channel(topic)
                if cid is None:
                    if self.error:
                        return False
                    self.pending.setdefault(topic, []).append((recv, bytes(data), sent or recv))
                    return True
            try:
                writer.write(cid, recv, data, sent or recv)
            except bf.BagWriteError as exc:
                self.error = str(exc)
                return False
            return True

        def on_message(data, msg_info):
            # One executor wake-up per message is the expensive part in rclpy; after a stall
            # (a busy machine, a slow disk) drain what is queued on this subscription
            # directly, so the recorder catches up fast instead of overflowing its queue.
            if self.error or not store(data, msg_info):
                return
            sub = holder.get('sub')
            if sub is None:
                return
            for _ in range(DRAIN_BATCH):
                with sub.handle:
                    taken = sub.handle.take_message(cls, True)
                if taken is None or not store(taken[0], taken[1]):
                    return
        return on_message
