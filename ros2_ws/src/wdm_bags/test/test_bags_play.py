"""The player over DDS: timing (loose sanity bounds), selection/remap/clock, reference bags."""

import csv
import os
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from wdm_bags import bagfile as bf

rclpy = pytest.importorskip('rclpy')
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402

REFERENCE = Path(os.environ.get('WDM_REFERENCE_BAGS', Path(__file__).resolve().parents[5]
                                / 'shared' / 'reference-bags'))


class Listener:
    """Subscribes in the test process and keeps (topic, receive time, message)."""

    def __init__(self, ctx, subs):
        self.node = rclpy.create_node('bags_test_listener', context=ctx)
        self.got = []
        for topic, cls in subs:
            self.node.create_subscription(
                cls, topic, lambda m, t=topic: self.got.append((t, time.monotonic(), m)),
                QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        self.executor = SingleThreadedExecutor(context=ctx)
        self.executor.add_node(self.node)
        self.stop = False
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while not self.stop:
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        self.stop = True
        self.thread.join(timeout=5)
        self.node.destroy_node()

    def topic(self, name):
        return [g for g in self.got if g[0] == name]


def _make_bag(path: Path) -> Path:
    from wdm_bags.synthetic import SyntheticBag
    bag = SyntheticBag(path)
    t0 = 100.0
    # 2 s of encoder at 100 Hz, wing angle at 20 Hz with a jittered spacing
    for i in range(200):
        bag.encoder(t0 + i * 0.01, angle=0.001 * i, counts=i)
    for i in range(40):
        bag.wing_angle(t0 + i * 0.05 + (0.003 if i % 2 else 0.0), phi=0.01 * i)
    return bag.close()


def _play(exe, env, *args, timeout=60):
    return subprocess.run([str(exe('play')), *map(str, args)], env=env, capture_output=True,
                          text=True, timeout=timeout)


def _timing(path: Path):
    rows = list(csv.DictReader(open(path)))
    t = np.array([int(r['log_time_ns']) for r in rows]) / 1e9
    w = np.array([int(r['wall_ns']) for r in rows]) / 1e9
    return t, w


def test_player_without_subscribers_waits_the_whole_match_timeout(tmp_path, exe, ros_env, rclpy_context):
    """An unrelated node in the graph does not end the wait for subscribers (wdm_bags/README.md, Playing):
    only a subscription on one of the bag's topics does, so here play waits all of --match-timeout."""
    import re

    import rclpy
    other = rclpy.create_node('unrelated_node', context=rclpy_context)
    try:
        res = _play(exe, ros_env, _make_bag(tmp_path / 'nobody'), '--match-timeout', '1.5', '--discovery', '0.2',
                    '--delay', '0', '--rate', '20')
    finally:
        other.destroy_node()
    assert res.returncode == 0, res.stderr
    waited = float(re.search(r'0 subscriber\(s\) matched; waited ([\d.]+) s', res.stderr).group(1))
    assert waited >= 1.5, res.stderr


def test_player_timing_and_delivery(tmp_path, exe, ros_env, rclpy_context):
    from wdm_msgs.msg import EncoderReading, WingAngle
    bag = _make_bag(tmp_path / 'timing')
    listener = Listener(rclpy_context, [('/wdm/encoder', EncoderReading),
                                        ('/wdm/wing_angle', WingAngle)])
    try:
        res = _play(exe, ros_env, bag, '--timing-log', tmp_path / 't1.csv',
                    '--wait-subscribers', '10', '--delay', '0.3')
        time.sleep(0.5)
    finally:
        listener.close()
    assert res.returncode == 0, res.stderr
    assert 'published 240 messages' in res.stderr
    enc = listener.topic('/wdm/encoder')
    assert [m.counts for _, _, m in enc] == list(range(200))
    assert len(listener.topic('/wdm/wing_angle')) == 40
    t, w = _timing(tmp_path / 't1.csv')
    err = (w - w[0]) - (t - t[0])
    # loose sanity bounds on a shared 2-core machine; the benchmark measures precisely
    assert np.percentile(np.abs(err - np.median(err)), 95) < 0.005
    assert abs((w[-1] - w[0]) - (t[-1] - t[0])) < 0.05
    intervals = np.diff(w) - np.diff(t)
    assert np.percentile(np.abs(intervals), 95) < 0.005


def test_player_rate_offset_selection_remap_and_clock(tmp_path, exe, ros_env, rclpy_context):
    from rosgraph_msgs.msg import Clock

    from wdm_msgs.msg import EncoderReading, WingAngle
    bag = _make_bag(tmp_path / 'options')
    listener = Listener(rclpy_context, [('/replayed', EncoderReading),
                                        ('/wdm/wing_angle', WingAngle), ('/clock', Clock)])
    try:
        res = _play(exe, ros_env, bag, '--rate', '2', '--start-offset', '1.0',
                    '--topics', '/wdm/encoder', '--remap', '/wdm/encoder:=/replayed',
                    '--clock', '50', '--timing-log', tmp_path / 't2.csv',
                    '--wait-subscribers', '10', '--delay', '0.3')
        time.sleep(0.5)
    finally:
        listener.close()
    assert res.returncode == 0, res.stderr
    replayed = listener.topic('/replayed')
    assert [m.counts for _, _, m in replayed] == list(range(100, 200))   # offset 1 s
    assert listener.topic('/wdm/wing_angle') == []                     # not selected
    t, w = _timing(tmp_path / 't2.csv')
    assert (w[-1] - w[0]) == pytest.approx((t[-1] - t[0]) / 2.0, abs=0.05)  # rate 2
    clocks = [m.clock.sec + m.clock.nanosec * 1e-9 for _, _, m in listener.topic('/clock')]
    assert len(clocks) >= 10
    assert all(b >= a for a, b in zip(clocks, clocks[1:]))
    assert 100.9 <= clocks[0] and clocks[-1] <= 102.1


@pytest.mark.skipif(not (REFERENCE / 'talker').is_dir(), reason='no reference bags')
def test_player_plays_rosbag2_reference_bag(exe, ros_env, rclpy_context):
    from std_msgs.msg import String
    listener = Listener(rclpy_context, [('/topic', String)])
    try:
        res = _play(exe, ros_env, REFERENCE / 'talker', '--topics', '/topic',
                    '--wait-subscribers', '10',
                    '--delay', '0.3', '--rate', '4')
        time.sleep(0.5)
    finally:
        listener.close()
    assert res.returncode == 0, res.stderr
    reader = bf.BagReader(REFERENCE / 'talker')
    from rclpy.serialization import deserialize_message
    expected = [deserialize_message(m.data, String).data for m in reader.messages(['/topic'])]
    assert [m.data for _, _, m in listener.topic('/topic')] == expected
    assert len(expected) == 10


@pytest.mark.skipif(not REFERENCE.is_dir(), reason='no reference bags')
@pytest.mark.parametrize('name,missing', [
    ('cdr_test', ['test_msgs/msg/Arrays', 'test_msgs/msg/BasicTypes']),
    ('bag_with_topics_and_service_events', ['test_msgs/msg/Strings',
                                            'test_msgs/srv/BasicTypes_Event']),
])
def test_player_names_missing_types(exe, ros_env, name, missing):
    res = _play(exe, ros_env, REFERENCE / name, '--delay', '0')
    for msgtype in missing:
        assert f'message type {msgtype} is not installed' in res.stderr
    assert res.returncode == 1 and 'nothing to play' in res.stderr


def test_player_converts_estimates_recorded_before_basis_names(tmp_path, exe, ros_env, rclpy_context):
    """A bag from before ParameterEstimates named its basis (float64[4] beta) is played as the installed
    type: subscribers get the values and the paper's four names (wdm_bags/upgrade.py)."""
    from wdm_bags.synthetic import SyntheticBag
    from wdm_bags.upgrade import legacy_definition
    from wdm_msgs.msg import ParameterEstimates
    bag = SyntheticBag(tmp_path / 'old', definitions={
        'wdm_msgs/msg/ParameterEstimates': legacy_definition('wdm_msgs/msg/ParameterEstimates')})
    for i in range(20):
        bag.estimates(100.0 + 0.02 * i, [0.1 * i, -0.2, 0.3, -0.4], inertia_ratio=1.5)
    listener = Listener(rclpy_context, [('/wdm/estimates', ParameterEstimates)])
    try:
        res = _play(exe, ros_env, bag.close(), '--match-timeout', '0', '--wait-subscribers', '10', '--delay', '0.3')
        time.sleep(0.5)
    finally:
        listener.close()
    assert res.returncode == 0, res.stderr
    assert 'recorded with an older wdm_msgs/msg/ParameterEstimates' in res.stderr
    got = [m for _, _, m in listener.topic('/wdm/estimates')]
    assert [m.beta.tolist() for m in got] == [[0.1 * i, -0.2, 0.3, -0.4] for i in range(20)]
    assert all(list(m.basis_names) == ['gravity', 'stiffness', 'damping', 'stiffness_nl'] for m in got)
    assert all(m.inertia_ratio == 1.5 for m in got)
