"""Integration tests: the installed plant_sim executable as a process, driven over DDS by rclpy.

The plant runs under the ``nodes`` supervisor (ros2_ws/src/conftest.py) on the test's private domain;
the test's own rclpy context joins the same domain (``nodes.domain_id``).
"""

import math
import time
from pathlib import Path
from typing import Optional

import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from wdm_core import model
from wdm_core.encoder import angle_to_counts, count_size
from wdm_core.sim_config import build_plant, plant_sim_config
from wdm_msgs.msg import EncoderReading, WingAngle, WingCommand
from wdm_ros.supervisor import Proc, Supervisor, find_executable, realtime_permitted
from wdm_ros.time import from_stamp, stamp_to_ns, to_stamp
from wdm_ros.topics import CLOCK, ENCODER, WING_ANGLE, WING_CMD, rig_qos

CONFIG = Path(__file__).resolve().parents[1] / 'config' / 'plant_sim.yaml'
RT_PRIORITY = 20      # SCHED_FIFO priority of the real-time plant (test_real_time_settles_...)
DEG = math.pi / 180.0


def _built() -> bool:
    try:
        find_executable('wdm_plant_sim', 'plant_sim')
    except FileNotFoundError:
        return False
    return True


pytestmark = pytest.mark.skipif(not _built(), reason='plant_sim not built (bash scripts/setup.sh)')


def start_plant(nodes: Supervisor, name: str, expect_exit: bool = True, realtime_priority: Optional[int] = None,
                **params) -> Proc:
    """plant_sim with its config file and ``params`` as ``-p`` overrides.  ``expect_exit``: it ends
    by itself (max_sim_time_s, or a refused configuration), so its exit does not fail another wait;
    ``realtime_priority``: SCHED_FIFO priority of the process (None = normal scheduling)."""
    args = ['--ros-args', '--params-file', str(CONFIG)]
    for key, value in params.items():
        if isinstance(value, bool):
            text = str(value).lower()
        elif isinstance(value, float) and not math.isfinite(value):
            text = '.nan' if math.isnan(value) else ('.inf' if value > 0 else '-.inf')
        else:
            text = repr(value) if isinstance(value, float) else str(value)
        args += ['-p', f'{key}:={text}']
    return nodes.start(name, 'wdm_plant_sim', 'plant_sim', args, expect_exit=expect_exit,
                       realtime_priority=realtime_priority)


def config_values(**params) -> dict:
    """The node's parameters as the config file plus overrides give them (for the core twin)."""
    import yaml
    values = yaml.safe_load(CONFIG.read_text())['plant_sim']['ros__parameters']
    values.update(params)
    return values


@pytest.fixture
def ros_context(nodes):
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=nodes.domain_id)
    yield ctx
    rclpy.shutdown(context=ctx)


class Probe(Node):
    """Test-side node: records encoder/wing/clock messages and publishes wing commands."""

    def __init__(self, context):
        super().__init__('plant_sim_probe', context=context)
        self.encoder, self.wing, self.clock = [], [], []
        self.cmd_pub = self.create_publisher(WingCommand, WING_CMD, rig_qos())
        self.create_subscription(EncoderReading, ENCODER, self.on_encoder, rig_qos())
        self.create_subscription(WingAngle, WING_ANGLE, lambda msg: self.wing.append(msg), rig_qos())
        self.create_subscription(Clock, CLOCK, lambda msg: self.clock.append(msg),
                                 QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE))
        self.on_sample = None

    def on_encoder(self, msg: EncoderReading) -> None:
        self.encoder.append((time.monotonic(), msg))
        if self.on_sample is not None:
            self.on_sample(msg)

    def command(self, phi: float, stamp=None) -> None:
        msg = WingCommand(phi=phi)
        msg.header.stamp = stamp if stamp is not None else self.get_clock().now().to_msg()
        self.cmd_pub.publish(msg)


def spin_for(executor, seconds: float, until=None) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)
        if until is not None and until():
            return


def settled_check(samples, phi: float, p, tm):
    """Every sample's count is the quantized equilibrium of the core (allow a neighbour at a tie)."""
    theta_eq = model.equilibrium_theta(phi, p, tm)
    expected = angle_to_counts(theta_eq + p.angle_offset, 2048)
    frac = (theta_eq + p.angle_offset) / count_size(2048) + 0.5
    allowed = {expected}
    if abs(frac - round(frac)) < 0.05:
        allowed |= {expected - 1, expected + 1}
    counts = {msg.counts for _, msg in samples}
    assert counts <= allowed, (counts, expected, math.degrees(theta_eq))
    for _, msg in samples:
        assert msg.counts_per_rev == 2048
        assert msg.angle == pytest.approx((msg.counts) * count_size(2048), abs=1e-15)
    return theta_eq


def pick_phi(phi_deg: float, p, tm) -> float:
    """A wing angle near phi_deg whose equilibrium lies within 0.15 count of a count centre.

    The settled rig still rings by a few hundredths of a degree; away from a count
    boundary that cannot flip the quantized reading, so the check can be exact.
    """
    for i in range(200):
        phi = (phi_deg + 0.02 * i) * DEG
        x = (model.equilibrium_theta(phi, p, tm) + p.angle_offset) / count_size(2048)
        if abs(x - round(x)) < 0.15:
            return phi
    raise AssertionError('no wing angle found')


def test_real_time_settles_at_core_equilibrium_at_500_hz(nodes, ros_context):
    params = dict(publish_rate_hz=500.0, damping_scale=1.5, theta0_deg=8.0)
    # A real-time simulator on a shared host runs as a rig's real-time process does, at SCHED_FIFO where
    # permitted.  Measured beside five CPU-bound processes: at normal priority its clock fell behind the wall
    # (13.5 s of wall time for 11.6 s of stamps); at SCHED_FIFO it kept real time.  Beside two, both pass.
    proc = start_plant(nodes, 'realtime', expect_exit=False,
                       realtime_priority=RT_PRIORITY if realtime_permitted(RT_PRIORITY) else None, **params)
    probe = Probe(ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(probe)
    cfg = plant_sim_config(config_values(**params))
    p, tm = cfg.plant_model.p, cfg.plant_model.test_model
    try:
        spin_for(executor, 15.0, until=lambda: len(probe.encoder) > 10)
        assert probe.encoder, f'no encoder samples; log:\n{proc.log.read_text()}'
        for phi_deg in (0.0, -4.0):
            phi = pick_phi(phi_deg, p, tm)
            # the servo has the command once /wdm/wing_angle shows it (discovery can lag)
            t_end = time.monotonic() + 10.0
            while time.monotonic() < t_end and not (probe.wing and abs(probe.wing[-1].phi - phi) < 1e-6):
                probe.command(phi)
                spin_for(executor, 0.05)
            assert abs(probe.wing[-1].phi - phi) < 1e-6, 'the plant never applied the command'
            t_end = time.monotonic() + 5.0        # > 4.5 decay times of the slowest mode
            while time.monotonic() < t_end:
                probe.command(phi)
                spin_for(executor, 0.05)
            start = len(probe.encoder)
            t_end = time.monotonic() + 0.6
            while time.monotonic() < t_end:
                probe.command(phi)
                spin_for(executor, 0.05)
            window = probe.encoder[start:]
            assert len(window) > 100
            theta_eq = settled_check(window, phi, p, tm)
            assert probe.wing[-1].phi == pytest.approx(phi, abs=1e-9)
            assert 5.0 < math.degrees(theta_eq) < 25.0
            last_phi = phi
        # the publish rate: 500 Hz in real time (averaged over the whole run after start-up)
        late = [(t, from_stamp(msg.header.stamp)) for t, msg in probe.encoder
                if t > probe.encoder[0][0] + 1.0]
        wall_span, stamp_span = late[-1][0] - late[0][0], late[-1][1] - late[0][1]
        assert (len(late) - 1) / stamp_span == pytest.approx(500.0, rel=0.15)
        assert wall_span == pytest.approx(stamp_span, rel=0.05)       # real time
        assert all(b[1] > a[1] for a, b in zip(late, late[1:]))
        # a NaN command is rejected with a warning and the last valid command held
        start = len(probe.encoder)
        for _ in range(10):
            probe.command(float('nan'))
            spin_for(executor, 0.05)
        settled_check(probe.encoder[start:], last_phi, p, tm)
        assert probe.wing[-1].phi == pytest.approx(last_phi, abs=1e-9)
    finally:
        nodes.stop(proc)
        executor.shutdown()
        probe.destroy_node()
    assert 'rejected non-finite wing command' in proc.log.read_text()


def test_lockstep_clock_and_determinism(nodes, ros_context):
    params = dict(lockstep=True, max_sim_time_s=1.0, test_model='delta_wing', u_inf=18.4,
                  damping_scale=1.5)
    cfg = plant_sim_config(config_values(**params))
    period = cfg.step_period

    def schedule(k: int) -> float:
        if k == 10:
            return float('nan')   # rejected: the plant holds the command of step 9
        return 4.0 * DEG + 6.0 * DEG * math.sin(0.15 * k)

    def one_run(name: str, hold_first: int = 1):
        proc = start_plant(nodes, name, **params)
        probe = Probe(ros_context)
        executor = SingleThreadedExecutor(context=ros_context)
        executor.add_node(probe)
        answered = {}
        copies = {}

        def respond(msg):
            ns = stamp_to_ns(msg.header.stamp)
            k = round(ns * 1e-9 / period)
            answered.setdefault(ns, msg)
            copies[ns] = copies.get(ns, 0) + 1
            if k == 0 and (copies[ns] < hold_first or not any(stamp_to_ns(c.clock) == 0 for c in probe.clock)):
                # let the plant re-publish /clock 0 and sample 0 (every 0.5 s until a command): the probe's
                # /clock subscription can match after its encoder one, and /clock 0 is asserted below
                return
            probe.command(schedule(k), stamp=msg.header.stamp)
        probe.on_sample = respond
        try:
            spin_for(executor, 25.0, until=lambda: proc.poll() is not None)
            spin_for(executor, 0.2)
            assert nodes.wait_exit(proc, timeout=5) == 0, proc.log.read_text()
        finally:
            nodes.stop(proc)
            executor.shutdown()
            probe.destroy_node()
        clock_ns = sorted({stamp_to_ns(c.clock) for c in probe.clock})
        assert 'rejected non-finite wing command' in proc.log.read_text()
        return clock_ns, [answered[ns] for ns in sorted(answered)], copies

    clock_ns, samples, copies = one_run('lockstep1', hold_first=2)
    assert copies[0] >= 2 and all(c == 1 for ns, c in copies.items() if ns != 0)
    n = math.floor(1.0 / period) + 1          # t_k = k T <= max_sim_time_s
    assert len(samples) == n
    assert clock_ns == [stamp_to_ns(to_stamp(k * period)) for k in range(n)]  # one period per command
    # the same steps through the core Plant (the batch runner's stepper): identical samples
    plant = build_plant(cfg)
    held = plant.last_command
    for k, msg in enumerate(samples):
        s = plant.sample()
        assert stamp_to_ns(msg.header.stamp) == stamp_to_ns(to_stamp(k * period))
        assert (msg.counts, msg.angle) == (s.counts, s.theta_measured)
        held = schedule(k) if math.isfinite(schedule(k)) else held
        plant.advance(held, (k + 1) * period)
    assert len({msg.counts for msg in samples}) > 10     # it moved
    # and a second run is identical
    clock_ns2, samples2, _ = one_run('lockstep2')
    assert clock_ns2 == clock_ns
    assert [(m.counts, m.angle) for m in samples2] == [(m.counts, m.angle) for m in samples]


def test_real_time_ends_at_max_sim_time(nodes):
    proc = start_plant(nodes, 'rt_end', max_sim_time_s=0.5)
    rc = nodes.wait_exit(proc, timeout=20)
    assert rc == 0, proc.log.read_text()
    assert 'max_sim_time_s reached' in proc.log.read_text()


@pytest.mark.parametrize('param, value', [
    ('counts_per_rev', 0), ('test_model', 'x29'), ('inertia', -0.1), ('damping_scale', float('nan')),
    ('servo_min_deg', 60.0),
])
def test_invalid_parameters_refuse_to_start(nodes, param, value):
    proc = start_plant(nodes, f'bad_{param}', **{param: value})
    rc = nodes.wait_exit(proc, timeout=20)
    text = proc.log.read_text()
    assert rc == 2, text
    assert param in text and 'refusing to start' in text


@pytest.mark.parametrize('params, expected', [
    ({'plant_params': 'experiment'}, 'damping_scale=1.5 angle_offset=0 deg stall=False'),
    ({'plant_params': 'validation_fig4'}, 'damping_scale=1.5 angle_offset=0.47 deg'),
    ({'plant_params': 'experiment', 'damping_scale': 1.0, 'stall_enabled': True},
     'damping_scale=1 angle_offset=0 deg stall=True'),
])
def test_parameter_set_values_apply_unless_a_parameter_is_set(nodes, params, expected):
    # plant_sim.yaml leaves damping_scale, angle_offset_deg, stall_enabled unset: the set's values apply
    # (issue 13: experiment's 1.5 was replaced by a 1.0 nobody set); a set parameter replaces them.
    proc = start_plant(nodes, 'set_values', max_sim_time_s=0.1, **params)
    rc = nodes.wait_exit(proc, timeout=20)
    text = proc.log.read_text()
    assert rc == 0, text
    assert expected in text, text
