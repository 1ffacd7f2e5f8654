"""Fault and resume through the whole real-time loop (issue 10): emulated rig (serial board on a pty or a
sysfs tree, the core's plant with the delta wing) -> hw_bridge -> adaptive_controller (delta_adaptive,
timer trigger) -> hw_bridge -> rig.  A fault is injected in the emulator (encoder freeze, corrupt
frames/reads, device disconnect); the bridge latches it and marks its samples; the controller holds safe;
the fault is cleared, ``reset_estop`` called and the controller resumes (estimator restarted, ramp,
then adaptation).  Asserted for each fault:

- the estimates move less than BETA_BOUND (N*m, each beta) from the injection to the end of the resume;
- the tracking RMS over a window of WINDOW_S right after the resume is within 10 % of the RMS over the
  same maneuver phase one cycle (16.7 s) earlier, before the fault (so within one maneuver cycle).

Real time, 50 s to 4 min: these run with WDM_FAULTS_LONG=1 (``scripts/fault_suite.sh``), not in the default
test run, whose fault budget goes to the deterministic test_hw_fault_sequence_sim.py (the same sequences,
the same code, simulated time) and the controller's DDS attacks.  A run disturbed by the machine (emulator
loop gap > 0.1 s, a fault the bridge latched unasked, a hold inside a window) is repeated once and, if
disturbed again, skipped with the reason."""

import math
import os
import subprocess
import time

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy.executors import SingleThreadedExecutor
from std_srvs.srv import Trigger

from wdm_hw_bridge.emulator.harness import (
    child_env,
    executable,
    pick_domain_id,
    read_state,
    request_fault,
    start_emulator,
    stop,
)
from wdm_msgs.msg import ControllerState, ParameterEstimates
from wdm_msgs.srv import SetZero
from wdm_ros import topics

PERIOD = 16.7          # s, one maneuver
WINDOW_S = 8.0         # s, tracking windows compared
# N*m: any beta, injection -> end of the resume (includes rolling back fault_rollback_s of normal learning)
BETA_BOUND = 1.0
RMS_RATIO = 1.10       # post-fault RMS at most 10 % above the pre-fault RMS
FIRST_FAULT_T = 24.7   # s of controller time: mid-maneuver of cycle 1 (tau = 8 s), the arm moving
SPACING = 18.2         # s between faults (a cycle + 1.5 s: each pre-fault window lies after the last resume)
LONG = os.environ.get('WDM_FAULTS_LONG') == '1'

try:
    CONTROLLER = executable('adaptive_controller', 'wdm_controller')
    from wdm_experiments import catalog
    CONFIGS = catalog.experiment_files('delta_adaptive')
except Exception:   # noqa: BLE001 - the controller package is someone else's
    CONTROLLER = None

pytestmark = [pytest.mark.faults, pytest.mark.skipif(CONTROLLER is None, reason='wdm_controller not installed')]


def stamp_s(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def rms(values):
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else math.nan


class Loop:
    def __init__(self, mode, root):
        self.mode, self.root = mode, root
        self.domain = pick_domain_id()
        env = child_env(self.domain)
        self.procs = []
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=self.domain)
        self.node = rclpy.create_node('hw_fault_probe', context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.states, self.ests, self.diag = [], [], {}
        self.node.create_subscription(ControllerState, topics.CONTROLLER_STATE, self.states.append, topics.rig_qos())
        self.node.create_subscription(ParameterEstimates, topics.ESTIMATES, self.ests.append, topics.rig_qos())
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)
        self.emu, self.info = start_emulator(mode, str(root), env, ['--plant', 'experiment', '--test-model',
                                                                    'delta_wing', '--theta0-deg', '15.0'])
        self.procs.append(self.emu)
        dev = (['-p', f'serial_port:={self.info["serial_port"]}'] if mode == 'serial' else
               ['-p', 'backend:=sysfs', '-p', f'sysfs_root:={self.info["sysfs_root"]}',
                '-p', 'max_pitch_rate_deg_s:=3000.0'])
        self.procs.append(subprocess.Popen([executable('hw_bridge'), '--ros-args', *dev, '-p', 'encoder_stale_s:=0.5',
                                            '-p', 'link_timeout_s:=1.0', '-p', 'reconnect_period_s:=0.3'],
                                           env=env, stdout=open(root / 'bridge.log', 'w'), stderr=subprocess.STDOUT))
        self.procs.append(subprocess.Popen([CONTROLLER, '--ros-args', '--params-file', CONFIGS[1], '--params-file',
                                            CONFIGS[2], '-p', 'trigger:=timer', '-p', 'use_sim_time:=false'],
                                           env=env, stdout=open(root / 'controller.log', 'w'),
                                           stderr=subprocess.STDOUT))

    def _on_diag(self, msg):
        for s in msg.status:
            self.diag[s.name] = {kv.key: kv.value for kv in s.values}

    def call(self, srv_type, name, req, timeout=10.0):
        client = self.node.create_client(srv_type, f'/hw_bridge/{name}')
        assert client.wait_for_service(timeout_sec=15.0), name
        fut = client.call_async(req)
        self.ex.spin_until_future_complete(fut, timeout_sec=timeout)
        return fut.result()

    def set_zero(self):
        incl = float(open(self.info['inclinometer']).read())
        return self.call(SetZero, 'set_zero', SetZero.Request(reference_angle=math.radians(incl)))

    def start(self):
        req = ChangeState.Request()
        req.transition.id = Transition.TRANSITION_CONFIGURE
        assert self.call(ChangeState, 'change_state', req).success
        assert self.set_zero().success
        req.transition.id = Transition.TRANSITION_ACTIVATE
        assert self.call(ChangeState, 'change_state', req).success
        end = time.monotonic() + 30.0
        while not self.until(lambda: any(math.isfinite(s.xi) for s in self.states[-3:]), 1.0):
            # a loaded machine can delay the first sample past encoder_stale_s: the bridge latched a stale
            # fault and marks its samples; clear it as the operator would
            assert time.monotonic() < end, 'no control step'
            if self.states and self.states[-1].hold_reason == 5:
                self.call(Trigger, 'reset_estop', Trigger.Request())
        self.t0 = next(stamp_s(s) for s in self.states if math.isfinite(s.xi))

    def t(self):
        """Controller time of the newest state, s."""
        return stamp_s(self.states[-1]) - self.t0 if self.states else -math.inf

    def until(self, pred, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.01)
            if pred():
                return True
        return False

    def close(self):
        for proc in reversed(self.procs):
            stop(proc)
        with open(self.root / 'states.csv', 'w') as fh:       # for the record (and a failure's diagnosis)
            fh.write('t,theta,theta_d,e,phi_cmd,xi,hold_reason,resume_phase,rejected_samples\n')
            t0 = getattr(self, 't0', 0.0)
            for s in self.states:
                fh.write(f'{stamp_s(s) - t0:.4f},{s.theta:.5f},{s.theta_d:.5f},{s.e:.5f},{s.phi_cmd:.5f},{s.xi:.5f},'
                         f'{s.hold_reason},{s.resume_phase},{s.rejected_samples}\n')
        with open(self.root / 'estimates.csv', 'w') as fh:
            fh.write('t,beta0,beta1,beta2,beta3,adapting\n')
            for e in self.ests:
                fh.write(f"{stamp_s(e) - getattr(self, 't0', 0.0):.4f},{','.join(f'{b:.5f}' for b in e.beta)},"
                         f'{int(e.adapting)}\n')
        self.ex.remove_node(self.node)
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)


def fault_and_resume(loop, fault, t_inject):
    """Inject ``fault`` at controller time t_inject, clear, reset, wait for the resume; return a dict."""
    assert loop.until(lambda: loop.t() >= t_inject, PERIOD + 30.0), 'the run stalled'
    # inject while controlling (a starved process may be in a brief hold just now)
    assert loop.until(lambda: loop.states[-1].hold_reason == 0 and loop.states[-1].resume_phase == 0, 5.0), \
        'not in control at the injection time'
    t_inj = loop.t()
    beta0 = list(loop.ests[-1].beta)
    request_fault(loop.info, {'freeze': 'freeze 0', 'corrupt': 'corrupt 0.6', 'disconnect': 'disconnect 1.0'}[fault])
    assert loop.until(lambda: loop.diag.get('hw_bridge: encoder', {}).get('fault') and loop.states[-1].hold_reason != 0,
                      10.0), f'{fault}: the bridge or the controller never saw the fault'
    t_hold = loop.t()
    loop.until(lambda: False, 0.5)
    if fault != 'disconnect':
        request_fault(loop.info, 'clear')
    ok, msg = False, ''
    end = time.monotonic() + 15.0
    while time.monotonic() < end and not ok:
        loop.until(lambda: False, 0.3)
        res = loop.call(Trigger, 'reset_estop', Trigger.Request())
        ok, msg = res.success, res.message
    assert ok, f'{fault}: reset_estop: {msg}'
    if 'not zeroed' in msg:
        assert loop.set_zero().success
    t_reset = loop.t()
    assert loop.until(lambda: loop.states[-1].hold_reason == 0 and loop.states[-1].resume_phase == 0
                      and loop.t() > t_reset, 20.0), f'{fault}: no resume'
    t_res = loop.t()
    during = [e for e in loop.ests if t_inj <= stamp_s(e) - loop.t0 <= t_res]
    moved = max(abs(a - b) for a, b in zip(loop.ests[-1].beta, beta0))
    peak = max(max(abs(a - b) for a, b in zip(e.beta, beta0)) for e in during)
    return {'fault': fault, 't_inject': t_inj, 't_hold': t_hold, 't_reset': t_reset, 't_resume': t_res,
            'beta_moved': moved, 'beta_peak': peak, 'beta0': beta0, 'beta1': list(loop.ests[-1].beta)}


def windows_rms(loop, r, t_prev_resume):
    """(pre RMS, post RMS) of e (rad) over WINDOW_S after the resume and the same phase one cycle earlier."""
    loop.until(lambda: loop.t() >= r['t_resume'] + WINDOW_S, WINDOW_S + 10.0)
    steps = [(stamp_s(s) - loop.t0, s) for s in loop.states if math.isfinite(s.xi)]
    post = [s.e for t, s in steps if r['t_resume'] <= t < r['t_resume'] + WINDOW_S]
    pre0 = r['t_resume'] - PERIOD
    assert pre0 >= t_prev_resume and pre0 + WINDOW_S <= r['t_inject'], r   # the pre window is clean
    pre = [s.e for t, s in steps if pre0 <= t < pre0 + WINDOW_S]
    held = sum(1 for t, s in ((stamp_s(s) - loop.t0, s) for s in loop.states)
               if s.hold_reason != 0 and (pre0 <= t < pre0 + WINDOW_S or r['t_resume'] <= t < r['t_resume'] + WINDOW_S))
    return rms(pre), rms(post), len(pre), len(post), held


def run_sequence(mode, root, faults):
    """(results, emulator state, the first failed assertion or None, faults the bridge latched unasked)."""
    loop = Loop(mode, root)
    results, error = [], None
    try:
        loop.start()
        t_prev = 4.0                        # after the start's transient
        for k, fault in enumerate(faults):
            r = fault_and_resume(loop, fault, FIRST_FAULT_T + k * SPACING)
            r['pre_rms'], r['post_rms'], r['n_pre'], r['n_post'], r['held_in_windows'] = windows_rms(loop, r, t_prev)
            t_prev = r['t_resume']
            results.append(r)
            check(mode, [r])
    except AssertionError as exc:
        error = exc
    finally:
        emu_state = read_state(loop.info)
        loop.close()
    log = (root / 'bridge.log').read_text()
    return results, emu_state, error, log.count('encoder fault, servo safe') - len(results) - (error is not None)


def report(mode, results):
    for r in results:
        print(f"{mode} {r['fault']}: injected t={r['t_inject']:.2f} s, "
              f"held after {(r['t_hold'] - r['t_inject']) * 1e3:.0f} ms, "
              f"resumed {(r['t_resume'] - r['t_reset']) * 1e3:.0f} ms after reset_estop; beta moved "
              f"{r['beta_moved']:.4f} N*m (peak {r['beta_peak']:.4f}); rms e pre {math.degrees(r['pre_rms']):.3f} deg "
              f"({r['n_pre']} steps), post {math.degrees(r['post_rms']):.3f} deg ({r['n_post']} steps), "
              f"ratio {r['post_rms'] / r['pre_rms']:.3f}, holds in the windows {r['held_in_windows']}")


def check(mode, results):
    for r in results:
        assert r['beta_moved'] < BETA_BOUND, (mode, r)
        assert r['n_post'] > 0.75 * WINDOW_S * 61.03 and r['n_pre'] > 0.75 * WINDOW_S * 61.03, (mode, r)
        assert r['post_rms'] <= RMS_RATIO * r['pre_rms'], (mode, r)


def run_checked(tmp_path, mode, faults):
    for attempt in 'ab':
        (tmp_path / attempt).mkdir()
        results, emu, error, unasked = run_sequence(mode, tmp_path / attempt, faults)
        report(mode, results)
        gap = emu.get('loop_gap_max_s', 0.0)
        disturbed = gap > 0.1 or unasked > 0 or any(r['held_in_windows'] for r in results)
        if error is None or not disturbed or attempt == 'b':
            break
        # real time on a shared 2-core machine: a starved process breaks the loop (an emulator stall moves
        # the arm with the last pulse; the bridge latches jump or stale faults); such a run says nothing
        print(f'{mode}: run disturbed (emulator gap {gap:.3f} s, {unasked} fault(s) latched unasked, unplanned '
              f"holds {[r['held_in_windows'] for r in results]}; {error}): running again")
    print(f'{mode}: emulator gap {gap:.3f} s, {unasked} fault(s) latched unasked')
    if disturbed:
        pytest.skip(f'{mode}: both runs disturbed by the machine (emulator loop gap {gap:.3f} s, {unasked} '
                    f'fault(s) the bridge latched unasked): they say nothing about the resume; '
                    'test_hw_fault_sequence_sim.py checks the same sequences in simulated time')
    if error is not None:
        raise error
    check(mode, results)


@pytest.mark.skipif(not LONG, reason='real-time fault test (~50 s): WDM_FAULTS_LONG=1, scripts/fault_suite.sh')
def test_freeze_reset_resume_serial(tmp_path):
    """The shortest case: encoder freeze on the serial board, reset, resume."""
    run_checked(tmp_path, 'serial', ['freeze'])


@pytest.mark.skipif(not LONG, reason='long fault sequence (~90 s): WDM_FAULTS_LONG=1, scripts/fault_suite.sh')
@pytest.mark.parametrize('mode', ['serial', 'sysfs'])
def test_fault_sequence_freeze_corrupt_disconnect(tmp_path, mode):
    run_checked(tmp_path, mode, ['freeze', 'corrupt', 'disconnect'])
