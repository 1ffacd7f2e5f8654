"""foxglove_bridge with the real plant and controller, read by an independent Foxglove client.

The client (ws_client.py: `websockets` + the protocol spec) subscribes /wdm/estimates and
/wdm/controller_state, decodes the CDR with rosbags from the advertised schema text, and the
values are compared with what a plain rclpy subscriber receives from the controller directly.
"""

import asyncio
import math
import time
from pathlib import Path

import pytest
from ws_client import FoxgloveClient

SRC = Path(__file__).resolve().parents[2]
PLANT_CFG = SRC / 'wdm_plant_sim' / 'config' / 'plant_sim.yaml'
CTL_CFG = SRC / 'wdm_controller' / 'config' / 'adaptive_controller.yaml'
EXP_CFG = SRC / 'wdm_experiments' / 'config' / 'delta_adaptive.yaml'
WATCHED = ('/wdm/estimates', '/wdm/controller_state')


class Direct:
    """The test's own rclpy node: direct subscriptions to the controller, a /diagnostics publisher."""

    def __init__(self, ctx):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from wdm_msgs.msg import ControllerState, ParameterEstimates
        from wdm_ros import topics
        self.node = rclpy.create_node('foxglove_test_direct', context=ctx)
        self.got = {t: {} for t in WATCHED}
        for topic, cls, qos in ((topics.ESTIMATES, ParameterEstimates, topics.estimates_qos()),
                                (topics.CONTROLLER_STATE, ControllerState, topics.rig_qos())):
            self.node.create_subscription(cls, topic, self._store(topic), qos)
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.node)

    def spin(self, n=5):
        """Handle up to ``n`` ready callbacks (called from the client's receive loop)."""
        for _ in range(n):
            self.executor.spin_once(timeout_sec=0.0)

    def _store(self, topic):
        def cb(msg):
            self.got[topic][(msg.header.stamp.sec, msg.header.stamp.nanosec)] = msg
        return cb

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()


def _same(a, b) -> bool:
    return a == b or (math.isnan(a) and math.isnan(b))


def _bridge_subscriptions(node):
    names = node.get_subscriber_names_and_types_by_node('foxglove_bridge', '/')
    return [t for t, _ in names if t != '/parameter_events']


def _key(msg):
    return (msg.header.stamp.sec, msg.header.stamp.nanosec)


async def _watch(url, direct, nodes):
    client = await FoxgloveClient.connect(url)
    client.idle = direct.spin
    try:
        assert await client.pump(5, lambda: client.server_info is not None)
        # read-only by default: the server does not offer client publishing
        assert 'clientPublish' not in client.server_info['capabilities']
        assert 'services' not in client.server_info['capabilities']   # nor the controller's services
        # the bridge was started before the rig: its topics appear as they are discovered
        plant = nodes.start('plant_sim', 'wdm_plant_sim', 'plant_sim', [
            '--ros-args', '--params-file', PLANT_CFG, '--params-file', EXP_CFG, '-p', 'lockstep:=false'])
        ctl = nodes.start('controller', 'wdm_controller', 'adaptive_controller', [
            '--ros-args', '--params-file', CTL_CFG, '--params-file', EXP_CFG, '-p', 'trigger:=timer',
            '-p', 'use_sim_time:=false'])
        t0 = time.monotonic()
        assert await client.pump(40, lambda: all(t in client.channels for t in WATCHED)), \
            (client.channels.keys(), ctl.log.read_text())
        print(f'channels after {time.monotonic() - t0:.1f} s')
        for topic in WATCHED:
            ch = client.channels[topic]
            assert (ch['encoding'], ch['schemaEncoding']) == ('cdr', 'ros2msg')
            # the full definition with its dependencies, so no wdm_msgs is needed to decode it
            assert 'MSG: std_msgs/Header' in ch['schema'] and 'MSG: builtin_interfaces/Time' in ch['schema']
        assert client.channels['/wdm/estimates']['schemaName'] == 'wdm_msgs/msg/ParameterEstimates'
        # nothing watched yet: the bridge has no graph subscription
        assert _bridge_subscriptions(direct.node) == []
        await client.subscribe_flowing(WATCHED)
        assert sorted(_bridge_subscriptions(direct.node)) == sorted(WATCHED)
        # a late topic of another kind: /diagnostics published by the test itself
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
        diag_pub = direct.node.create_publisher(DiagnosticArray, '/diagnostics', 10)
        other_pub = direct.node.create_publisher(DiagnosticArray, '/not_selected', 10)
        # measure once the controller tracks (its maneuver starts ~2 s after the first fresh sample)
        t0 = time.monotonic()

        def tracking():   # (and the test's direct subscriber matched too: it is the reference)
            frames = client.received.get('/wdm/controller_state')
            return (bool(frames) and all(direct.got.values())
                    and math.isfinite(client.decode('/wdm/controller_state', frames[-1][2]).e))
        while not tracking() and time.monotonic() - t0 < 30:
            await client.pump(0.25)
        assert tracking(), ctl.log.read_text()
        print(f'tracking after {time.monotonic() - t0:.1f} s')
        for topic in WATCHED:
            client.received[topic] = []
        t_end = time.monotonic() + 5.0
        while time.monotonic() < t_end:
            msg = DiagnosticArray(status=[DiagnosticStatus(name='foxglove_test', message='ok')])
            diag_pub.publish(msg)
            other_pub.publish(msg)
            await client.pump(0.25)
        assert plant.poll() is None and ctl.poll() is None, ctl.log.read_text()
        assert '/diagnostics' in client.channels
        assert client.channels['/diagnostics']['schemaName'] == 'diagnostic_msgs/msg/DiagnosticArray'
        assert '/not_selected' not in client.channels
        return client
    finally:
        await client.close()


def test_live_values_and_rate_over_websocket(nodes, start_bridge, rclpy_context):
    bridge, url = start_bridge()   # the defaults: RELIABLE subscriptions, read-only
    direct = Direct(rclpy_context)
    try:
        client = asyncio.run(_watch(url, direct, nodes))
        counts = {t: len(client.received[t]) for t in WATCHED}
        assert all(counts.values()), (counts, bridge.log.read_text())
        # let the direct subscriber catch up with the client
        last = {t: _key(client.decode(t, client.received[t][-1][2])) for t in WATCHED}
        end = time.monotonic() + 10
        while time.monotonic() < end and not all(last[t] in direct.got[t] for t in WATCHED):
            direct.spin()
        # the client has gone: the bridge drops its graph subscriptions
        end = time.monotonic() + 10
        while time.monotonic() < end and _bridge_subscriptions(direct.node):
            direct.spin()
        assert _bridge_subscriptions(direct.node) == []
    finally:
        direct.close()
        nodes.stop_together(list(nodes.procs))   # bridge, plant and controller at once (no order needed)
    for topic in WATCHED:
        frames = client.received[topic]
        assert len(frames) > 150, f'{topic}: {len(frames)} messages in 5 s'
        decoded = [client.decode(topic, payload) for _, _, payload in frames]
        direct_msgs = direct.got[topic]
        keys = {_key(m) for m in decoded}
        assert len(keys) == len(decoded)
        # the bridge lost nothing: every message the direct subscriber got in that span came through
        span = [k for k in direct_msgs if _key(decoded[0]) <= k <= _key(decoded[-1])]
        assert set(span) <= keys, (topic, len(set(span) - keys), len(span))
        # and every message the client got is one the controller published, with the same values
        common = [m for m in decoded if _key(m) in direct_msgs]
        assert len(common) == len(decoded), (topic, len(common), len(decoded))
        # the log time is the controller's publish time: after the step's stamp, before receipt
        for (recv_ns, log_time, _), m in zip(frames, decoded):
            stamp_ns = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
            assert stamp_ns <= log_time <= recv_ns, (stamp_ns, log_time, recv_ns)
        # the rate: from the forwarded log times (the controller's publish times, ns)
        rate = (len(frames) - 1) / ((frames[-1][1] - frames[0][1]) * 1e-9)
        stamp_s = [k[0] + k[1] * 1e-9 for k in sorted(span)]
        direct_rate = (len(stamp_s) - 1) / (stamp_s[-1] - stamp_s[0])
        print(f'{topic}: {len(frames)} messages, {rate:.2f} Hz over the WebSocket, '
              f'{direct_rate:.2f} Hz published')
        # about 61 Hz: the controller's 61.03 Hz, less what it missed itself on a loaded machine
        assert rate == pytest.approx(direct_rate, rel=0.03)
        assert 30.0 < rate < 63.0, f'{topic}: {rate:.2f} Hz'
        for m in common:
            ref = direct_msgs[_key(m)]
            if topic == '/wdm/estimates':
                assert list(m.beta) == list(ref.beta)
                assert (m.inertia_ratio, m.inertia, m.adapting, m.in_deadband) == \
                    (ref.inertia_ratio, ref.inertia, ref.adapting, ref.in_deadband)
            else:
                for field in ('theta_d', 'theta', 'theta_dot', 'e', 'e1', 'xi', 'phi_cmd',
                              'maneuver_cycle', 'sample_age'):
                    assert _same(getattr(m, field), getattr(ref, field)), field
        last = decoded[-1]
        if topic == '/wdm/estimates':
            assert last.inertia_ratio == pytest.approx(1.0) and last.inertia > 0.0
            assert all(math.isfinite(b) for b in last.beta)
        else:
            # the maneuver: theta_d within its amplitude, a real (finite) tracking state
            assert abs(last.theta_d) < math.radians(45.0)
            assert all(math.isfinite(getattr(last, f)) for f in ('theta', 'e', 'e1', 'phi_cmd'))
