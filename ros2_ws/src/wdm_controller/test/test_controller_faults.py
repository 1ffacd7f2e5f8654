"""Attacks on the adaptive_controller's inputs over DDS (issue 10): the real controller process, timer trigger,
fed at 61 Hz by a thread here that closes the loop ideally (theta = the controller's last theta_d).

Each attack must end in the safe hold (phi = safe_phi_deg), never full travel, the process alive, and the
controller back in control afterwards (through the resume protocol).  The measured outcome of each attack
(rejected count, ms from the attack to the first safe command, commands held, active commands during the
attack) is printed (pytest -s) for the record."""
import math
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip('rclpy')
from wdm_ros.supervisor import Announced  # noqa: E402

CFG = Path(__file__).resolve().parents[1] / 'config' / 'adaptive_controller.yaml'

pytestmark = pytest.mark.faults

T = 1.0 / 61.03
SAFE = math.radians(3.0)          # safe_phi_deg 3: told apart from the controller's own commands
FULL = math.radians(45.0) - 1e-6  # the travel's end
DEG = math.pi / 180.0


class Rig:
    """The test's side: a feeder thread publishing /wdm/encoder (and /clock with sim time), and the
    controller's commands and states with their receipt times (monotonic s).  The controller is a
    process of the supervisor ``nodes``; the feeder starts once its encoder subscription has matched."""

    def __init__(self, nodes, sim_time=False):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rosgraph_msgs.msg import Clock

        from wdm_msgs.msg import ControllerState, EncoderReading, WingCommand
        from wdm_ros import topics
        self.nodes = nodes
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=nodes.domain_id)
        self.node = rclpy.create_node('fault_probe', context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.cmds, self.states = [], []
        self.node.create_subscription(WingCommand, topics.WING_CMD, lambda m: self.cmds.append((time.monotonic(), m)),
                                      topics.rig_qos())
        self.node.create_subscription(ControllerState, topics.CONTROLLER_STATE,
                                      lambda m: self.states.append((time.monotonic(), m)), topics.rig_qos())
        self.pub = self.node.create_publisher(EncoderReading, topics.ENCODER, topics.rig_qos())
        self.clock_pub = self.node.create_publisher(Clock, '/clock', 10)
        self.EncoderReading, self.Clock = EncoderReading, Clock
        self.sim_time = sim_time
        self.t0 = time.monotonic()
        self.theta = 15.0 * DEG
        self.feeding = True          # publish encoder samples
        self.clocking = sim_time     # publish /clock
        self.offset = 0.0            # s added to the stamps
        self.inject = None           # one attack angle for the next sample
        self.injected_at = None
        self._stop = False
        self.thread = threading.Thread(target=self._feed, daemon=True)
        args = (['-p', 'safe_phi_deg:=3.0', '-p', 'trigger:=timer', '-p', 'resume_ramp_s:=0.5']
                + (['-p', 'use_sim_time:=true'] if sim_time else []))
        self.proc = None
        try:
            self.proc = nodes.start(f'controller_sim_time_{sim_time}', 'wdm_controller', 'adaptive_controller',
                                    ['--ros-args', '--params-file', CFG, *args],
                                    ready=Announced({topics.ENCODER: 1}))
        except BaseException:
            self.close()
            raise
        self.thread.start()

    def now(self):
        """Stamp time, s: sim time (from t0) or the ROS system clock."""
        if self.sim_time:
            return 1000.0 + time.monotonic() - self.t0
        return time.time()

    def _feed(self):
        from wdm_ros.time import to_stamp
        deadline = time.monotonic()
        while not self._stop:
            t = self.now()
            try:
                if self.clocking:
                    self.clock_pub.publish(self.Clock(clock=to_stamp(t)))
                if self.feeding:
                    states = self.states
                    if states and math.isfinite(states[-1][1].theta_d):
                        self.theta = states[-1][1].theta_d          # an ideal rig: it follows the reference
                    angle = self.theta
                    if self.inject is not None:
                        angle, self.inject, self.injected_at = self.inject, None, time.monotonic()
                    msg = self.EncoderReading(angle=angle, counts=0, counts_per_rev=2048)
                    msg.header.stamp = to_stamp(t + self.offset)
                    self.pub.publish(msg)
            except Exception:   # noqa: BLE001 - context shut down at the end
                return
            deadline += T
            time.sleep(max(0.0, deadline - time.monotonic()))

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.01)

    def until(self, pred, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.01)
            if pred():
                return True
        return False

    def controlling(self, after):
        """The controller is back in control (phase run, no hold) on a state received after ``after``."""
        return any(t > after and s.hold_reason == 0 and s.resume_phase == 0 and math.isfinite(s.xi)
                   for t, s in self.states[-5:])

    def alive(self):
        return self.proc.alive()

    def close(self):
        """Stop the feeder and the controller; the controller's log."""
        self._stop = True
        if self.thread.is_alive():
            self.thread.join(timeout=2)
        if self.proc is not None:
            self.nodes.stop(self.proc)
        self.ex.remove_node(self.node)
        self.node.destroy_node()
        import rclpy
        rclpy.shutdown(context=self.ctx)
        return '' if self.proc is None else self.proc.log.read_text(errors='replace')


def back_in_control(rig, t_attack):
    """Receipt time of the first state in control (phase run, no hold) after the last hold since t_attack."""
    holds = [t for t, s in rig.states if t > t_attack and s.hold_reason != 0]
    if not holds:
        return None
    return next((t for t, s in rig.states if t > holds[-1] and s.hold_reason == 0 and s.resume_phase == 0), None)


def commands_since(rig, t0, t1=math.inf):
    return [m.phi for t, m in rig.cmds if t0 <= t < t1]


def outcome(rig, t_attack, t_end, settle=0.05):
    """(ms to the first safe command, safe count, active count after ``settle`` s, full-travel count, finite)."""
    cmds = [(t, m.phi) for t, m in rig.cmds if t_attack <= t < t_end]
    first_safe = next((t for t, phi in cmds if phi == pytest.approx(SAFE)), math.nan)
    safe = sum(1 for _, phi in cmds if phi == pytest.approx(SAFE))
    active = sum(1 for t, phi in cmds if t >= t_attack + settle and phi != pytest.approx(SAFE))
    full = sum(1 for _, phi in cmds if not abs(phi) < FULL)
    return (first_safe - t_attack) * 1e3, safe, active, full


@pytest.fixture()
def rig(nodes):
    made = []

    def make(**kw):
        made.append(Rig(nodes, **kw))
        return made[-1]
    yield make
    for r in made:
        log = r.close()
        print(log[-3000:])


def start_controlling(rig):
    assert rig.until(lambda: rig.controlling(0.0), 30.0), 'the controller never took control'


def test_bad_samples_end_in_the_safe_hold_and_control_resumes(rig):
    """NaN, inf, 1e300, outside the plausible range, a huge jump: each one sample among good ones."""
    r = rig()
    start_controlling(r)
    r.spin(1.0)
    report = []
    for name, value in (('nan', math.nan), ('inf', math.inf), ('1e300', 1e300), ('outside range (120 deg)', 120 * DEG),
                        ('jump (+40 deg in one period)', None)):
        rejected0 = r.states[-1][1].rejected_samples
        r.inject = (r.theta + 40 * DEG) if value is None else value
        assert r.until(lambda rejected0=rejected0: r.injected_at is not None
                       and r.states[-1][1].rejected_samples > rejected0, 5.0), name
        t_attack = r.injected_at
        r.injected_at = None
        assert r.until(lambda t_attack=t_attack: back_in_control(r, t_attack) is not None, 15.0), \
            f'{name}: control did not resume'
        t_back = back_in_control(r, t_attack)
        ms, safe, _, full = outcome(r, t_attack, t_back)
        states = [s for t, s in r.states if t_attack <= t < t_back]
        reasons = sorted({s.hold_reason for s in states})
        rejected = r.states[-1][1].rejected_samples - rejected0
        report.append(f'{name}: rejected {rejected}, first safe command {ms:.0f} ms after the sample, {safe} safe '
                      f'commands, hold reasons {reasons}, back in control after {(t_back - t_attack) * 1e3:.0f} ms, '
                      f'full travel {full}')
        assert r.alive(), name
        assert full == 0, name
        assert 1 <= rejected <= 2, name                     # a jump costs the sample after it too
        assert ms < 200.0, name                             # the next control step (or two under load)
        assert 4 in reasons, name                           # HOLD_REJECTED
        # the resume protocol ran: recovering, then a ramp with adaptation frozen
        assert 7 in reasons and any(s.resume_phase == 2 for t, s in r.states if t > t_attack), name
        r.spin(0.3)
    print('\n'.join(report))
    cmds = commands_since(r, 0.0)
    assert all(math.isfinite(phi) for phi in cmds)


def test_future_and_past_stamps_end_in_the_safe_hold(rig):
    """Stamps 1000 s ahead then silence (issue: 271 of 271 commands active), stamps 1000 s in the past
    (a system clock stepped forward) - the same as the controller's clock stepping back or forward."""
    r = rig()
    start_controlling(r)
    r.spin(0.5)
    report = []
    # 0.5 s of samples stamped 1000 s ahead, then the encoder stops for 1.5 s
    t_attack = time.monotonic()
    r.offset = 1000.0
    r.spin(0.5)
    r.feeding = False
    r.spin(1.5)
    t_end = time.monotonic()
    ms, safe, active, full = outcome(r, t_attack, t_end)
    report.append(f'future stamps then silence: first safe {ms:.0f} ms, {safe} safe, {active} active after 50 ms, '
                  f'full travel {full}, rejected {r.states[-1][1].rejected_samples}')
    assert active == 0 and full == 0 and ms < 200.0 and safe > 0.5 * 2.0 / T
    r.offset, r.feeding = 0.0, True
    assert r.until(lambda: r.controlling(t_end), 15.0)
    # 1 s of samples stamped 1000 s in the past
    r.spin(0.5)
    t_attack = time.monotonic()
    r.offset = -1000.0
    r.spin(1.0)
    t_end = time.monotonic()
    ms, safe, active, full = outcome(r, t_attack, t_end)
    reasons = sorted({s.hold_reason for t, s in r.states if t_attack + 0.05 <= t < t_end})
    report.append(f'past stamps: first safe {ms:.0f} ms, {safe} safe, {active} active after 50 ms, full travel {full}, '
                  f'hold reasons {reasons}')
    assert active == 0 and full == 0 and ms < 200.0 and reasons == [2]      # HOLD_STALE
    r.offset = 0.0
    assert r.until(lambda: r.controlling(t_end), 15.0)
    assert r.alive()
    print('\n'.join(report))


def test_stalled_sim_clock_ends_in_the_safe_hold(rig):
    """use_sim_time with the timer trigger: /clock stops while samples keep coming (stamped on the sim's own
    time): the ROS timer stops; the steady-clock watchdog sends the safe hold."""
    r = rig(sim_time=True)
    start_controlling(r)
    r.spin(0.5)
    t_attack = time.monotonic()
    r.clocking = False
    r.spin(1.5)
    t_end = time.monotonic()
    ms, safe, active, full = outcome(r, t_attack, t_end, settle=0.12)
    reasons = sorted({s.hold_reason for t, s in r.states if t_attack + 0.12 <= t < t_end})
    print(f'stalled sim clock: first safe {ms:.0f} ms, {safe} safe, {active} active after 120 ms, full travel {full}, '
          f'hold reasons {reasons}')
    assert active == 0 and full == 0 and ms < 250.0 and safe > 0.5 * 1.3 / T
    assert set(reasons) <= {2, 3}               # stale (watchdog) / future stamp (samples ahead of the stalled clock)
    r.clocking = True
    assert r.until(lambda: r.controlling(t_end), 15.0)
    assert r.alive()
