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
the same code, simulated time) and the controller's DDS attacks.

Under load by design: the emulator is the rig's hardware and runs ahead of the host (SCHED_FIFO 20: a board
or a kernel driver samples whatever the host does); the bridge and the controller run as a rig computer
shared with other work must run them (SCHED_FIFO 15 and 10), the recorder (5), the operator sequencing the
faults (this test process, 5); the load processes and the rest of the machine at normal priority.  The test
decides by the clock and judges by the stamps, so its own
delay in receiving the states changes nothing; brief stale holds of the loaded machine (no rollback, the
protocol's brief gaps) stay in both windows alike and are counted in the report.  Without SCHED_FIFO the
cases are skipped with that reason (a 61 Hz loop at normal priority on a loaded host holds safe by design).
The processes are started and stopped by a supervisor (wdm_ros.supervisor, its ``realtime_priority``) with
the ``nodes`` fixture's environment, its logs in memory beside the emulated devices.
"""

import math
import os
import shutil
import tempfile
import time
from pathlib import Path

import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from hw_harness import read_state, request_fault, start_emulator
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState
from rclpy.executors import SingleThreadedExecutor
from std_srvs.srv import Trigger

from wdm_core.input_guard import HOLD_SOURCE_FAULT
from wdm_msgs.msg import ControllerState, ParameterEstimates
from wdm_msgs.srv import SetZero
from wdm_ros import topics
from wdm_ros.supervisor import Announced, InGraph, Supervisor, find_executable, realtime_permitted

PERIOD = 16.7          # s, one maneuver
WINDOW_S = 8.0         # s, tracking windows compared
# N*m: any beta, injection -> end of the resume (includes rolling back fault_rollback_s of normal learning)
BETA_BOUND = 1.0
RMS_RATIO = 1.10       # post-fault RMS at most 10 % above the pre-fault RMS
FIRST_FAULT_T = 24.7   # s of controller time: mid-maneuver of cycle 1 (tau = 8 s), the arm moving
SPACING = 18.2         # s between faults (a cycle + 1.5 s: each pre-fault window lies after the last resume)
LONG = os.environ.get('WDM_FAULTS_LONG') == '1'

try:
    CONTROLLER = find_executable('wdm_controller', 'adaptive_controller')
    from wdm_experiments import catalog
    CONFIGS = catalog.experiment_files('delta_adaptive')
except Exception:   # noqa: BLE001 - the controller package is someone else's
    CONTROLLER = None

pytestmark = [pytest.mark.faults, pytest.mark.skipif(CONTROLLER is None, reason='wdm_controller not installed'),
              pytest.mark.skipif(not realtime_permitted(), reason='needs SCHED_FIFO (root or an rtprio limit of 20): '
                                 'at normal priority on a loaded host the 61 Hz loop holds safe on stale samples by '
                                 'design, so there is no tracking to compare')]


def stamp_s(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def rms(values):
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else math.nan


class Loop:
    def __init__(self, nodes, mode, root):
        self.mode, self.root = mode, root
        # the emulated devices, the logs and the record in memory (a real sysfs tree and a pty are): a disk
        # shared with builds stalls renames and writes for up to a second at its journal commits, which would
        # stop the emulated hardware; copied to ``root`` in close()
        self.dir = Path(tempfile.mkdtemp(prefix='wdm_fault_', dir='/dev/shm' if os.path.isdir('/dev/shm') else None))
        self.sup = Supervisor(self.dir, nodes.env)      # the test's domain; <name>.log in memory too
        self.domain = self.sup.domain_id
        # the operator (this process) sequences the faults from what it receives: ahead of the load too, or
        # it sees the fault only seconds late (judged from the recorder's file anyway); back to normal in close
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(5))
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=self.domain)
        self.node = rclpy.create_node('hw_fault_probe', context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.states, self.ests, self.diag = [], [], {}
        self.node.create_subscription(ControllerState, topics.CONTROLLER_STATE, self.states.append, topics.rig_qos())
        self.node.create_subscription(ParameterEstimates, topics.ESTIMATES, self.ests.append, topics.rig_qos())
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)
        try:
            self._start_rig(mode)
        except BaseException:             # nothing left running (or at SCHED_FIFO) for the next test
            self.sup.close()
            self.ex.remove_node(self.node)
            self.node.destroy_node()
            rclpy.shutdown(context=self.ctx)
            os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
            raise

    def _start_rig(self, mode):
        """Emulator, bridge, controller, recorder, in this order, each waited for (``self.sup``)."""
        # the emulated hardware ahead of the host's processes (a real board or kernel driver samples whatever
        # the host's load), then the rig's real-time processes (SCHED_FIFO, as on a rig computer shared with
        # other work); the test process, the load and the rest of the host at normal priority
        self.emu, self.info = start_emulator(self.sup, mode, self.dir, ['--plant', 'experiment', '--test-model',
                                                                        'delta_wing', '--theta0-deg', '15.0',
                                                                        '--priority', 'high'], timeout=90.0)
        dev = (['-p', f'serial_port:={self.info["serial_port"]}'] if mode == 'serial' else
               ['-p', 'backend:=sysfs', '-p', f'sysfs_root:={self.info["sysfs_root"]}',
                '-p', 'max_pitch_rate_deg_s:=3000.0'])
        self.bridge = self.sup.start('bridge', 'wdm_hw_bridge', 'hw_bridge',
                                     ['--ros-args', *dev, '-p', 'encoder_stale_s:=0.5', '-p', 'link_timeout_s:=1.0',
                                      '-p', 'reconnect_period_s:=0.3'],
                                     ready=InGraph('hw_bridge'), timeout=90.0, realtime_priority=15)
        self.controller = self.sup.start('controller', 'wdm_controller', 'adaptive_controller',
                                         ['--ros-args', '--params-file', CONFIGS[1], '--params-file', CONFIGS[2],
                                          '-p', 'trigger:=timer', '-p', 'use_sim_time:=false'],
                                         ready=Announced(), timeout=90.0, realtime_priority=10)
        # the record the test judges by: the rig's own recorder, ahead of the host like the rest of the rig
        # (this test process only sequences the faults from what it receives, late or not)
        self.recorder = self.sup.start('recorder', 'wdm_bags', 'record', ['-o', self.dir / 'rec' / 'bag', '--all'],
                                       ready=Announced(), timeout=90.0, realtime_priority=5)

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
        end = time.monotonic() + 15.0
        while not self.set_zero().success:      # until the bridge has its first fresh sample
            assert time.monotonic() < end, 'set_zero: no fresh encoder sample'
            self.until(lambda: False, 0.1)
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
        """Controller time of the newest state received, s."""
        return stamp_s(self.states[-1]) - self.t0 if self.states else -math.inf

    def now(self):
        """Controller time now (s): the stamps are the system clock's (use_sim_time false)."""
        return time.time() - self.t0

    def until(self, pred, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.01)
            if pred():
                return True
        return False

    def close(self):
        for proc in [self.controller, self.recorder, self.bridge, self.emu]:
            self.sup.stop(proc)
        self.sup.close()
        shutil.copytree(self.dir, self.root, symlinks=True, dirs_exist_ok=True)
        shutil.rmtree(self.dir, ignore_errors=True)
        with open(self.root / 'states.csv', 'w') as fh:       # for the record (and a failure's diagnosis)
            fh.write('t,theta,theta_d,e,phi_cmd,xi,hold_reason,resume_phase,rejected_samples,sample_age\n')
            t0 = getattr(self, 't0', 0.0)
            for s in self.states:
                fh.write(f'{stamp_s(s) - t0:.4f},{s.theta:.5f},{s.theta_d:.5f},{s.e:.5f},{s.phi_cmd:.5f},{s.xi:.5f},'
                         f'{s.hold_reason},{s.resume_phase},{s.rejected_samples},{s.sample_age:.4f}\n')
        with open(self.root / 'estimates.csv', 'w') as fh:
            fh.write('t,beta0,beta1,beta2,beta3,adapting\n')
            for e in self.ests:
                fh.write(f"{stamp_s(e) - getattr(self, 't0', 0.0):.4f},{','.join(f'{b:.5f}' for b in e.beta)},"
                         f'{int(e.adapting)}\n')
        self.ex.remove_node(self.node)
        self.node.destroy_node()
        rclpy.shutdown(context=self.ctx)
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def fault_and_resume(loop, fault, t_inject):
    """Inject ``fault`` at controller time t_inject, clear, reset, wait for the resume and one window more;
    return the operator's times (system clock s, the stamps' clock: use_sim_time false).

    The test process runs at normal priority and may receive the states late or lose some: it decides by
    the clock and only sequences; the judgement is made afterwards from the recorder's file (``judge``)."""
    assert loop.until(lambda: loop.now() >= t_inject, PERIOD + 30.0), 'the run stalled'
    # inject while controlling (a brief stale hold of the loaded machine may be running just now)
    assert loop.until(lambda: loop.states[-1].hold_reason == 0 and loop.states[-1].resume_phase == 0, 5.0), \
        'not in control at the injection time'
    t_inj = time.time()
    request_fault(loop.info, {'freeze': 'freeze 0', 'corrupt': 'corrupt 0.6', 'disconnect': 'disconnect 1.0'}[fault])
    assert loop.until(lambda: any(s.hold_reason == HOLD_SOURCE_FAULT and stamp_s(s) > t_inj
                                  for s in loop.states[-30:]), 15.0), \
        f'{fault}: the bridge or the controller never saw the fault'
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
    t_reset = time.time()
    assert loop.until(lambda: any(stamp_s(s) > t_reset and s.hold_reason == 0 and s.resume_phase == 0
                                  for s in loop.states[-5:]), 20.0), f'{fault}: no resume'
    t_res = next(stamp_s(s) for s in loop.states if stamp_s(s) > t_reset and s.hold_reason == 0
                 and s.resume_phase == 0)
    loop.until(lambda: time.time() > t_reset + WINDOW_S + 4.0, WINDOW_S + 10.0)   # the post window, recorded
    return {'fault': fault, 't_inject': t_inj, 't_reset': t_reset, 't_resume': t_res - loop.t0}


def read_record(root):
    """The recorder's rows: ([(stamp s, row)] of controller_state, [(stamp s, row)] of estimates), read from its
    bag as wdm_bags export writes them."""
    from wdm_bags.export import read_tables
    tables = read_tables(root / 'rec' / 'bag')

    def rows(name):
        head, body = tables[name]
        return [(int(r[0]) * 1e-9, {k: float(v) for k, v in zip(head, r)}) for r in body]
    return rows('controller_state'), rows('estimates')


def judge(states, ests, ev, t_prev, t0):
    """The outcome of one fault from the record (times in the result: controller time, s since t0)."""
    t_inj, t_reset = ev['t_inject'], ev['t_reset']
    t_res = next(t for t, r in states if t > t_reset and r['hold_reason'] == 0 and r['resume_phase'] == 0)
    # safe from the start of the hold that lasts until the resume (a disconnect: stale first, then marked)
    i = next(k for k, (t, r) in enumerate(states) if t > t_inj and r['hold_reason'] == HOLD_SOURCE_FAULT)
    while i > 0 and states[i - 1][0] > t_inj and states[i - 1][1]['hold_reason'] != 0:
        i -= 1
    t_hold = states[i][0]
    betas = [(t, [v for k, v in r.items() if k.startswith('beta')], r['adapting']) for t, r in ests]
    beta0 = next(b for t, b, _ in reversed(betas) if t <= t_inj)
    beta1 = next(b for t, b, _ in betas if t >= t_res)
    peak = max(max(abs(a - b) for a, b in zip(b, beta0)) for t, b, _ in betas if t_inj <= t <= t_res)
    steps = [(t, r['e']) for t, r in states if math.isfinite(r['xi'])]
    post = [e for t, e in steps if t_res <= t < t_res + WINDOW_S]
    pre0 = t_res - PERIOD
    assert pre0 >= t_prev and pre0 + WINDOW_S <= t_inj, (ev, t_res)    # the pre window is clean
    pre = [e for t, e in steps if pre0 <= t < pre0 + WINDOW_S]
    held = sum(1 for t, r in states if r['hold_reason'] != 0
               and (pre0 <= t < pre0 + WINDOW_S or t_res <= t < t_res + WINDOW_S))
    return {'fault': ev['fault'], 't_inject': t_inj - t0, 't_hold': t_hold - t0, 't_reset': t_reset - t0,
            't_resume': t_res - t0, 'beta_moved': max(abs(a - b) for a, b in zip(beta1, beta0)), 'beta_peak': peak,
            'beta0': beta0, 'beta1': beta1,
            'adapting_in_hold': sum(1 for t, _, a in betas if t_hold <= t < t_res and a),
            'pre_rms': rms(pre), 'post_rms': rms(post), 'n_pre': len(pre), 'n_post': len(post),
            'held_in_windows': held, '_t_res_abs': t_res}


def run_sequence(nodes, mode, root, faults):
    """(results, emulator state, the first failed assertion or None, faults the bridge latched unasked)."""
    loop = Loop(nodes, mode, root)
    events, results, error = [], [], None
    try:
        loop.start()
        for k, fault in enumerate(faults):
            # the next pre window (one cycle before its resume) must start after this resume: inject at least
            # a cycle after it (a late resume, e.g. a reset_estop retried, shifts the schedule, not the windows)
            t_at = FIRST_FAULT_T + k * SPACING if not events else max(FIRST_FAULT_T + k * SPACING,
                                                                      events[-1]['t_resume'] + PERIOD + 0.5)
            events.append(fault_and_resume(loop, fault, t_at))
    except AssertionError as exc:
        error = exc
    finally:
        emu_state = dict(read_state(loop.info), priority=loop.info.get('priority'))
        loop.close()
    if error is None:
        states, ests = read_record(root)
        t0 = next(t for t, r in states if math.isfinite(r['xi']))
        t_prev = t0 + 4.0                    # after the start's transient
        for ev in events:
            r = judge(states, ests, ev, t_prev, t0)
            t_prev = r['_t_res_abs']
            results.append(r)
    log = (root / 'bridge.log').read_text()
    return results, emu_state, error, log.count('encoder fault, servo safe') - len(events) - (error is not None)


def report(mode, results):
    for r in results:
        print(f"\n{mode} {r['fault']}: injected t={r['t_inject']:.2f} s, "
              f"fault to safe {(r['t_hold'] - r['t_inject']) * 1e3:.0f} ms, "
              f"resumed {(r['t_resume'] - r['t_reset']) * 1e3:.0f} ms after reset_estop; beta moved "
              f"{r['beta_moved']:.4f} N*m (peak {r['beta_peak']:.4f}); "
              f"adapting steps in the hold {r['adapting_in_hold']}; "
              f"rms e pre {math.degrees(r['pre_rms']):.3f} deg ({r['n_pre']} steps), "
              f"post {math.degrees(r['post_rms']):.3f} deg ({r['n_post']} steps), "
              f"ratio {r['post_rms'] / r['pre_rms']:.3f}, brief holds in the windows {r['held_in_windows']}",
              flush=True)


def check(mode, results):
    for r in results:
        assert r['beta_moved'] < BETA_BOUND, (mode, r)
        assert r['adapting_in_hold'] == 0, (mode, r)
        assert r['n_post'] > 0.75 * WINDOW_S * 61.03 and r['n_pre'] > 0.75 * WINDOW_S * 61.03, (mode, r)
        assert r['post_rms'] <= RMS_RATIO * r['pre_rms'], (mode, r)


def run_checked(nodes, tmp_path, mode, faults):
    results, emu, error, unasked = run_sequence(nodes, mode, tmp_path, faults)
    report(mode, results)
    print(f"{mode}: emulator ({emu.get('priority', '?')}) loop gap max {emu.get('loop_gap_max_s', math.nan):.3f} s, "
          f'{unasked} fault(s) latched unasked')
    if error is not None:
        raise error
    assert len(results) == len(faults)
    check(mode, results)


@pytest.mark.skipif(not LONG, reason='real-time fault test (~50 s): WDM_FAULTS_LONG=1, scripts/fault_suite.sh')
def test_freeze_reset_resume_serial(tmp_path, nodes):
    """The shortest case: encoder freeze on the serial board, reset, resume."""
    run_checked(nodes, tmp_path, 'serial', ['freeze'])


@pytest.mark.skipif(not LONG, reason='long fault sequence (~90 s): WDM_FAULTS_LONG=1, scripts/fault_suite.sh')
@pytest.mark.parametrize('mode', ['serial', 'sysfs'])
def test_fault_sequence_freeze_corrupt_disconnect(tmp_path, nodes, mode):
    run_checked(nodes, tmp_path, mode, ['freeze', 'corrupt', 'disconnect'])
