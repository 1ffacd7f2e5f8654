"""Client publishing: refused by default (nothing reaches the graph); opt-in; never /wdm/wing_cmd."""

import asyncio
import time

from ws_client import FoxgloveClient

STRING_DEF = 'string data\n'


def _cdr_string(text: str) -> bytes:
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    msg = store.types['std_msgs/msg/String'](data=text)
    return bytes(store.serialize_cdr(msg, 'std_msgs/msg/String'))


def _wing_cmd_cdr() -> bytes:
    from rclpy.serialization import serialize_message

    from wdm_msgs.msg import WingCommand
    return serialize_message(WingCommand(phi=0.7))


class Listener:
    """The test's rclpy node: subscribers on the client topics, the bridge's publishers in the graph."""

    def __init__(self, ctx):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from std_msgs.msg import String

        from wdm_msgs.msg import WingCommand
        from wdm_ros import topics
        self.node = rclpy.create_node('foxglove_test_listener', context=ctx)
        self.chatter, self.wing_cmd = [], []
        self.node.create_subscription(String, '/foxglove_test/chatter', self.chatter.append, 10)
        self.node.create_subscription(WingCommand, topics.WING_CMD, self.wing_cmd.append, topics.rig_qos())
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.node)

    def spin(self, n=5):
        for _ in range(n):
            self.executor.spin_once(timeout_sec=0.0)

    def bridge_publishers(self):
        """Topics the bridge node publishes, other than the ones every node has."""
        names = self.node.get_publisher_names_and_types_by_node('foxglove_bridge', '/')
        return sorted(t for t, _ in names if t not in ('/rosout', '/parameter_events'))

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()


async def _attempt(url, listener, seconds=2.0):
    """Advertise /foxglove_test/chatter and /wdm/wing_cmd and publish on both for ``seconds``."""
    client = await FoxgloveClient.connect(url)
    client.idle = listener.spin
    try:
        assert await client.pump(10, lambda: client.server_info is not None)
        await client.advertise(1, '/foxglove_test/chatter', 'std_msgs/msg/String', STRING_DEF)
        await client.advertise(2, '/wdm/wing_cmd', 'wdm_msgs/msg/WingCommand', '')
        await client.pump(1.0)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            await client.publish(1, _cdr_string('from foxglove'))
            await client.publish(1, b'\x00\x01\x00\x00\xff\xff\xff\x7f')   # malformed: dropped
            await client.publish(2, _wing_cmd_cdr())
            await client.pump(0.05)
        await client.pump(0.5)
        # the bridge's publishers while the client is still connected (it drops a client's
        # publishers when the client leaves)
        client.bridge_publishers_seen = listener.bridge_publishers()
        return client
    finally:
        await client.close()


def test_client_publish_refused_by_default_and_never_on_wing_cmd(nodes, start_bridge, rclpy_context):
    listener = Listener(rclpy_context)
    try:
        # default: read-only
        bridge, url = start_bridge('bridge_default')
        assert url.startswith('ws://127.0.0.1:')   # bound to loopback by default
        client = asyncio.run(_attempt(url, listener))
        assert 'clientPublish' not in client.server_info['capabilities']
        assert listener.chatter == [] and listener.wing_cmd == []
        assert client.bridge_publishers_seen == [], bridge.log.read_text()
        assert listener.bridge_publishers() == [], bridge.log.read_text()
        nodes.stop(bridge)
        # opt-in: a harmless topic is published, /wdm/wing_cmd still refused with a reason
        bridge, url = start_bridge('bridge_publish', 'client_publish:=true')
        client = asyncio.run(_attempt(url, listener))
        assert 'clientPublish' in client.server_info['capabilities']
        assert listener.chatter, bridge.log.read_text()
        # the node logged the port it chose (port 0 = any free port): the one the kernel shows it
        # listening on (logged before its node spins, i.e. before it published the chatter above)
        assert f'listening on {url} ' in bridge.log.read_text()
        assert all(m.data == 'from foxglove' for m in listener.chatter)
        assert 'dropped a malformed message' in bridge.log.read_text()
        assert listener.wing_cmd == []
        assert client.bridge_publishers_seen == ['/foxglove_test/chatter']
        refusals = [s['message'] for s in client.status if s.get('level') == 2]
        assert any('/wdm/wing_cmd is never published' in m for m in refusals), client.status
    finally:
        listener.close()
