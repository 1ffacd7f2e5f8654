"""foxglove_bridge node: the rig's topics on a Foxglove WebSocket server (foxglove-sdk).

Every selected topic (default: /wdm/*, /diagnostics, /clock; new topics are picked up by a
discovery timer) is advertised as a channel, and has a raw graph subscription while at least one
client subscribes to that channel; each message is forwarded unchanged (its CDR bytes)
on a Foxglove channel with encoding 'cdr', schema encoding 'ros2msg' and the full message
definition exactly as the bags embed it (wdm_bags.bagfile.message_definition), so Foxglove
decodes it without wdm_msgs.  A message's log time is its publisher's source timestamp (ns).
Read-only unless client_publish is true; /wdm/wing_cmd is never published (policy.py).
"""

import importlib
import queue
import sys

import foxglove
from foxglove import Channel, Schema
from foxglove.websocket import Capability, ServerListener, StatusLevel
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from wdm_bags.bagfile import MissingDefinitionError, message_definition
from wdm_core.errors import ConfigError
from wdm_foxglove import policy
from wdm_ros.params import SchemaParams
from wdm_ros.run import run_node

QUEUE_DEPTH = 100


def _import_type(msgtype: str):
    pkg, ns, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{ns}'), name)


class BridgeListener(ServerListener):
    """foxglove-sdk server callbacks (they run on the server's threads): hand over to the node."""

    def __init__(self, node: 'FoxgloveBridge') -> None:
        self.node = node

    def on_subscribe(self, client, channel) -> None:
        self.node.requests.put(('subscribe', client.id, channel.topic))
        self.node.wake.trigger()

    def on_unsubscribe(self, client, channel) -> None:   # also on a client's disconnect
        self.node.requests.put(('unsubscribe', client.id, channel.topic))
        self.node.wake.trigger()

    def on_client_advertise(self, client, channel) -> None:
        self.node.requests.put(('advertise', client.id, channel))
        self.node.wake.trigger()

    def on_client_unadvertise(self, client, client_channel_id: int) -> None:
        self.node.requests.put(('unadvertise', client.id, client_channel_id))
        self.node.wake.trigger()

    def on_message_data(self, client, client_channel_id: int, data: bytes) -> None:
        pub = self.node.client_pubs.get((client.id, client_channel_id))
        if pub is None:
            return
        try:   # only well-formed messages of the advertised type reach the graph
            deserialize_message(data, pub.msg_type)
        except Exception as exc:   # rclpy raises its own error types for a malformed buffer
            self.node.get_logger().warning(f'client {client.id}: dropped a malformed message on '
                                           f'{pub.topic_name} ({exc})', throttle_duration_sec=5.0)
            return
        pub.publish(data)


class FoxgloveBridge(SchemaParams, Node):
    """Wires graph topics to foxglove-sdk channels (and, opt-in, client channels to publishers)."""

    def __init__(self):
        super().__init__('foxglove_bridge')
        self.declare_schema(policy.SCHEMA)
        self.cfg = policy.make_config(policy.SCHEMA.values_of(self.settings))
        self.select = policy.TopicSelection(self.cfg.topics, self.cfg.topic_regex)
        self.channels = {}   # topic -> foxglove Channel (advertised once the topic is seen)
        self.types = {}      # topic -> message class
        self.subs = {}       # topic -> raw graph subscription, while a client watches the topic
        self.watchers = {}   # topic -> ids of the clients subscribed to its channel
        self.skipped = set()
        self.client_pubs = {}
        self.requests = queue.SimpleQueue()
        self.wake = self.create_guard_condition(self.handle_requests)
        caps = [Capability.ClientPublish] if self.cfg.client_publish else []
        try:
            self.server = foxglove.start_server(
                name='wdm_foxglove_bridge', host=self.cfg.address, port=self.cfg.port,
                capabilities=caps, supported_encodings=[policy.MESSAGE_ENCODING],
                server_listener=BridgeListener(self))
        except Exception as exc:   # the SDK raises its own error type for a failed bind
            raise ConfigError('port', f'cannot listen on {self.cfg.address}:{self.cfg.port} ({exc}); '
                              'is another bridge running? Stop it or choose another port') from None
        self.get_logger().info(
            f'Foxglove WebSocket server listening on ws://{self.cfg.address}:{self.server.port} '
            f'(client publishing {"ENABLED" if self.cfg.client_publish else "disabled"})')
        if not policy.is_loopback(self.cfg.address):
            self.get_logger().warning(f'bound to {self.cfg.address}: reachable from the network')
        self.qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=QUEUE_DEPTH,
                              durability=DurabilityPolicy.VOLATILE,
                              reliability=(ReliabilityPolicy.RELIABLE if self.cfg.reliable
                                           else ReliabilityPolicy.BEST_EFFORT))
        self.discover()
        self.create_timer(self.cfg.discovery_period_s, self.discover)

    def discover(self) -> None:
        """Advertise a channel for every newly seen selected topic (subscribed while watched)."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self.channels or topic in self.skipped or not self.select(topic):
                continue
            if not self.get_publishers_info_by_topic(topic):
                continue   # only subscribers so far (e.g. /wdm/wing_cmd before the controller)
            msgtype = types[0]
            try:
                cls = _import_type(msgtype)
                encoding, text = message_definition(msgtype)
            except (ImportError, AttributeError, ValueError, MissingDefinitionError) as exc:
                self.skipped.add(topic)
                self.get_logger().warning(f'not forwarding {topic}: type {msgtype} is not '
                                          f'installed here ({exc!r})')
                continue
            channel = Channel(topic, message_encoding=policy.MESSAGE_ENCODING,
                              schema=Schema(name=msgtype, encoding=encoding,
                                            data=text.encode()))
            self.channels[topic] = channel
            self.types[topic] = cls
            self.get_logger().info(f'forwarding {topic} [{msgtype}]')

    def watch(self, kind: str, client_id: int, topic: str) -> None:
        """A graph subscription exists while at least one client subscribes to the topic's channel."""
        watchers = self.watchers.setdefault(topic, set())
        (watchers.add if kind == 'subscribe' else watchers.discard)(client_id)
        sub = self.subs.get(topic)
        if watchers and sub is None and topic in self.channels:
            self.subs[topic] = self.create_subscription(
                self.types[topic], topic, self._forward(self.channels[topic]), self.qos, raw=True)
        elif not watchers and sub is not None:
            self.destroy_subscription(self.subs.pop(topic))

    @staticmethod
    def _forward(channel: Channel):
        log = channel.base.log

        def on_message(data: bytes, msg_info) -> None:
            stamp = (msg_info or {}).get('source_timestamp') or None
            log(data, stamp, None)
        return on_message

    def handle_requests(self) -> None:
        """Client requests, on the executor thread: (un)subscriptions, advertisements (publishers)."""
        while True:
            try:
                kind, client_id, item = self.requests.get_nowait()
            except queue.Empty:
                return
            if kind in ('subscribe', 'unsubscribe'):
                self.watch(kind, client_id, item)
                continue
            if kind == 'unadvertise':
                pub = self.client_pubs.pop((client_id, item), None)
                if pub is not None:
                    self.destroy_publisher(pub)
                continue
            graph = dict(self.get_topic_names_and_types())
            refusal = policy.client_publish_refusal(
                self.cfg.client_publish, item.topic, item.encoding, item.schema_name,
                (graph.get(item.topic) or [None])[0])
            cls = None
            if refusal is None:
                try:
                    cls = _import_type(item.schema_name)
                except (ImportError, AttributeError, ValueError):
                    refusal = f'type {item.schema_name} is not installed on the rig computer'
            if refusal is not None:
                self.get_logger().warning(f'client {client_id}: {refusal}')
                self.server.publish_status(refusal, StatusLevel.Error)
                continue
            self.client_pubs[(client_id, item.id)] = self.create_publisher(cls, item.topic, 10)
            self.get_logger().info(f'client {client_id} publishes {item.topic} [{item.schema_name}]')

    def on_shutdown(self) -> None:
        self.server.stop()


def main(args=None):
    sys.exit(run_node(FoxgloveBridge, args, name='foxglove_bridge'))


if __name__ == '__main__':
    main()
