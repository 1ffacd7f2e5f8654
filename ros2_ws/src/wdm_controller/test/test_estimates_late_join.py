"""Integration: the latched /wdm/estimates_array gives a late joiner the NEWEST estimates, live ones every update.

The late joiner is the README's own snippet (section "Reading the estimates from other tools"), cut out
of README.md and run as a process.  Measured (printed): time from the snippet's start to its first value,
and that value's age.
1. Idle publisher (a lockstep run has ended, the controller is still up): the snippet prints exactly one
   value, the last step's, at once (the publisher keeps only the newest, TRANSIENT_LOCAL).
2. Live publisher at 61 Hz (timer trigger, two CPU-bound processes beside it): the snippet's first value
   is fresh (age below two periods plus start-up scheduling), stamps never run backwards; a reliable live
   subscriber of /wdm/estimates_array receives exactly the updates /wdm/estimates carries (every one).
"""
import math
import os
import re
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip('rclpy')

ROOT = Path(__file__).resolve().parents[4]
CFG = ROOT / 'ros2_ws' / 'src' / 'wdm_controller' / 'config'
EXP_CFG = ROOT / 'ros2_ws' / 'src' / 'wdm_experiments' / 'config'
PLANT_CFG = ROOT / 'ros2_ws' / 'src' / 'wdm_plant_sim' / 'config' / 'plant_sim.yaml'
PERIOD = 1.0 / 61.03


def readme_snippet() -> str:
    text = (ROOT / 'README.md').read_text()
    section = text.split('## Reading the estimates from other tools', 1)[1].split('\n## ', 1)[0]
    code = re.search(r'```python\n(.*?)```', section, re.S)
    assert code, 'README: no python snippet in "Reading the estimates from other tools"'
    return code.group(1)


READ_POLL_S = 0.005   # s between reads of the snippet's output (the arrival times' resolution)


class Snippet:
    """The README snippet as a process of the supervisor ``nodes`` (a user's script: start_cmd); its
    printed dicts, read from its log as they are written (unbuffered), with the wall time they arrived."""

    def __init__(self, nodes):
        self.values = []      # (wall time s, dict)
        self.other = []
        self.t_start = time.time()
        self.proc = nodes.start_cmd('readme_snippet', [sys.executable, '-c', readme_snippet()])
        self.closed = False
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        with open(self.proc.log, errors='replace') as out:
            partial = ''
            while True:
                done = self.closed      # read what is left, then end
                chunk = out.read()
                now = time.time()
                partial += chunk
                *lines, partial = partial.split('\n')
                for line in lines:
                    line = line.strip()
                    if line.startswith('{'):
                        self.values.append((now, eval(line, {'nan': math.nan, 'inf': math.inf})))  # noqa: S307
                    elif line:
                        self.other.append(line)
                if done:
                    return
                if not chunk:
                    time.sleep(READ_POLL_S)

    def wait(self, n, timeout):
        end = time.monotonic() + timeout
        while len(self.values) < n and time.monotonic() < end and self.proc.alive():
            time.sleep(0.01)
        return len(self.values) >= n

    def close(self):
        self.closed = True
        self.thread.join(timeout=5)


def test_late_joiner_of_an_idle_controller_gets_exactly_the_last_step(nodes):
    exp = str(EXP_CFG / 'delta_adaptive.yaml')
    duration = 1.0
    nodes.start('controller', 'wdm_controller', 'adaptive_controller',
                ['--ros-args', '--params-file', CFG / 'adaptive_controller.yaml', '--params-file', exp])
    # the plant opens its gate only once the controller has announced itself and matched (wdm_ros.readiness)
    plant = nodes.start('plant', 'wdm_plant_sim', 'plant_sim',
                        ['--ros-args', '--params-file', PLANT_CFG, '--params-file', exp,
                         '-p', f'max_sim_time_s:={duration}', '-p', 'ready_wait_for:=adaptive_controller'],
                        expect_exit=True)
    assert nodes.wait_exit(plant, 120) == 0, plant.tail(30)
    last_stamp = int(duration * 61.03) * PERIOD    # the last step's stamp (sim time, s)
    snip = Snippet(nodes)
    try:
        assert snip.wait(1, 60.0), f'the README snippet printed nothing: {snip.other}'
        time.sleep(1.0)   # long enough for any backlog to show up (there must be none)
        first_wall, first = snip.values[0]
        print(f'idle publisher: first value {first_wall - snip.t_start:.3f} s after the snippet started, '
              f'{len(snip.values)} value(s), stamp {first["stamp"]:.6f} s (last step {last_stamp:.6f} s)',
              file=sys.stderr)
        assert len(snip.values) == 1, [v for _, v in snip.values]
        assert first['stamp'] == pytest.approx(last_stamp, abs=1e-9)
        assert first['t'] == pytest.approx(last_stamp, abs=1e-9)
    finally:
        snip.close()


def test_late_joiner_of_a_live_controller_gets_the_newest_and_live_subscribers_every_update(nodes, cpu_load):
    import rclpy
    import rclpy.executors
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray

    from wdm_msgs.msg import ParameterEstimates
    from wdm_ros import topics

    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=nodes.domain_id)
    node = rclpy.create_node('estimates_monitor', context=ctx)
    executor = rclpy.executors.SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    arrays, ests = [], []
    live = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
    arr_sub = node.create_subscription(Float64MultiArray, topics.ESTIMATES_ARRAY,
                                       lambda m: arrays.append(m.data[-1]), live)
    est_sub = node.create_subscription(ParameterEstimates, topics.ESTIMATES,
                                       lambda m: ests.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9),
                                       live)   # the controller's own float for the array's stamp entry
    snip = None
    try:
        # timer trigger, no encoder: 61 Hz
        nodes.start('controller', 'wdm_controller', 'adaptive_controller',
                    ['--ros-args', '--params-file', CFG / 'adaptive_controller.yaml'])
        end = time.monotonic() + 60.0
        while not (arrays and ests) and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        assert arrays and ests, 'no estimates from the controller'
        assert arr_sub.get_publisher_count() == 1 and est_sub.get_publisher_count() == 1
        t_spin = time.monotonic() + 1.0
        while time.monotonic() < t_spin:
            executor.spin_once(timeout_sec=0.02)
        snip = Snippet(nodes)
        ok = False
        end = time.monotonic() + 60.0
        while time.monotonic() < end and not ok:
            executor.spin_once(timeout_sec=0.02)
            ok = len(snip.values) >= 60
        assert ok, f'the README snippet printed {len(snip.values)} values: {snip.other}'
        t_more = time.monotonic() + 0.5
        while time.monotonic() < t_more:
            executor.spin_once(timeout_sec=0.02)
        first_wall, first = snip.values[0]
        age = first_wall - first['stamp']
        stamps = [v['stamp'] for _, v in snip.values]
        print(f'live publisher under load: first value {first_wall - snip.t_start:.3f} s after the snippet '
              f'started, age {age * 1e3:.1f} ms; {len(stamps)} values, load {os.getloadavg()}', file=sys.stderr)
        assert all(b > a for a, b in zip(stamps, stamps[1:])), 'stamps ran backwards or repeated'
        assert age < 2 * PERIOD + 0.25, f'first value {age:.3f} s old'
        # the live subscriber of the latched topic saw exactly the updates of the complete stream
        lo, hi = max(arrays[0], ests[0]), min(arrays[-1], ests[-1])
        a = [s for s in arrays if lo <= s <= hi]
        e = [s for s in ests if lo <= s <= hi]
        print(f'live subscriber: {len(a)} updates on /wdm/estimates_array, {len(e)} on /wdm/estimates '
              f'over {hi - lo:.1f} s', file=sys.stderr)
        assert len(e) > 100
        assert a == e
    finally:      # the processes: stopped by the nodes fixture
        if snip is not None:
            snip.close()
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
