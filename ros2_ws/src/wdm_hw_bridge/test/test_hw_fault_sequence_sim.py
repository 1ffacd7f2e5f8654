"""The fault sequences of issue 10 without real time: the emulator's rig (the core's plant, delta wing,
tunnel at 18.4 m/s), the bridge's own safety supervisor (wdm_hw_bridge.safety: frozen-encoder, frame-error,
stale checks, latched faults, reset) polled at 200 Hz, and the controller's input guard, fault/resume
protocol and adaptive law (wdm_core) at 61.03 Hz, all with simulated time passed in.  This is the same
code as on the rig minus DDS and the scheduler, so the numbers do not depend on how loaded the machine
is; test_hw_fault_resume.py runs the same sequences through the real processes.

Freeze (counts stop changing until cleared), corrupt (60 % of frames lost to CRC errors until cleared),
disconnect (no frames for 1 s), each cleared 0.5 s after the bridge latched it, then reset_estop.
Asserted: every beta moves less than BETA_BOUND from the injection to the end of the resume, and the
tracking RMS over WINDOW_S after the resume is within 10 % of the RMS over the same phase one cycle earlier."""

import math
import os
import random

import pytest
from wdm_experiments import catalog

from wdm_core import batch
from wdm_core.control import settings_from_params
from wdm_core.input_guard import HOLD_NONE, HOLD_REJECTED, InputGuard, guard_config_from_params
from wdm_core.resume import PHASE_RAMP, PHASE_RUN, FaultResume, resume_config_from_params
from wdm_hw_bridge.config import config_from_params
from wdm_hw_bridge.emulator.rig import Rig, RigOptions
from wdm_hw_bridge.mapping import EncoderMap
from wdm_hw_bridge.safety import Supervisor

pytestmark = pytest.mark.faults

PERIOD = 16.7
WINDOW_S = 8.0
# N*m: any beta, injection -> end of the resume (includes rolling back fault_rollback_s of normal learning)
BETA_BOUND = 1.0
RMS_RATIO = 1.10
FIRST_FAULT_T = 24.7
SPACING = 18.2
POLL = 0.005           # s, the bridge's poll period (200 Hz)


def simulate(faults, seed=1, overrides=None):
    """Run the loop with ``faults`` injected at FIRST_FAULT_T + k SPACING; return (rows, estimates, events)."""
    files = catalog.experiment_files('delta_adaptive')
    values = batch.merged_params(files, 'adaptive_controller', {'trigger': 'timer', **(overrides or {})})
    settings = settings_from_params(values)
    ctl = settings.make_controller()
    period = 1.0 / settings.rate_hz
    guard = InputGuard(guard_config_from_params(values, period, settings.stale_periods))
    proto = FaultResume(ctl, resume_config_from_params(values, period))
    rig = Rig(RigOptions(plant='experiment', test_model='delta_wing', theta0=math.radians(15.0)))
    cfg = config_from_params({'require_zero': False})
    sup = Supervisor(cfg)
    enc = EncoderMap(cfg.counts_per_rev, cfg.encoder_direction,
                     rig.counts() - round(math.radians(15.0) * 2048 / (2 * math.pi)))
    rng = random.Random(seed)
    sup.start(0.0)
    sup.enable_output(0.0)
    schedule = [(FIRST_FAULT_T + k * SPACING, f) for k, f in enumerate(faults)]
    active, clear_at, latched_at, reset_at, events = None, None, None, None, []
    rows, ests = [], []
    sample, reject = None, HOLD_NONE
    phi_out = sup.update(0.0)
    k_ctl, t_end = 0, FIRST_FAULT_T + len(faults) * SPACING + WINDOW_S + 2.0
    for k in range(1, int(t_end / POLL) + 1):
        now = k * POLL
        rig.advance(now, phi_out)
        if schedule and now >= schedule[0][0] and active is None:
            _, active = schedule.pop(0)
            rig.frozen = active == 'freeze'
            events.append({'fault': active, 't_inject': now, 'beta0': list(ctl.beta)})
            clear_at = now + 1.0 if active == 'disconnect' else None
        # the device: one frame per poll unless the fault eats it
        frame = True
        if active == 'corrupt' and rng.random() < 0.6:   # (until cleared)
            frame = False
            sup.frame_errors(now, 1, 'frame errors')
        if active == 'disconnect' and now < clear_at:
            frame = False
        if frame:
            counts = rig.counts()
            healthy = sup.encoder_samples([(now, counts)])[0] and sup.estop_reason is None
            theta = enc.angle(counts)
            code = guard.check(theta, now, now, now, not healthy)
            if code == HOLD_NONE:
                sample = (now, theta)
            else:
                reject = code
        if active not in (None, 'cleared') and sup.fault and latched_at is None:
            latched_at = now
            events[-1]['t_latched'] = now
            if active != 'disconnect':
                clear_at = now + 0.5
        if active is not None and clear_at is not None and now >= clear_at:
            rig.frozen = False                      # the fault ends; the operator resets 0.3 s later
            active, clear_at, reset_at = 'cleared', None, now + 0.3
        if active == 'cleared' and now >= reset_at:
            if sup.reset(now)[0]:
                events[-1]['t_reset'] = now
                active, latched_at = None, None
            else:
                reset_at = now + 0.1
        # the controller, at its own rate
        if now >= k_ctl * period:
            t = k_ctl * period
            k_ctl += 1
            stamp = sample[0] if sample else None
            code, _ = guard.freshness(stamp, stamp, now, now)     # one clock here: stamp = receipt time
            pending, reject = reject, HOLD_NONE
            if pending or code:
                out = proto.hold(t, pending or code)
            else:
                out = proto.step(t, sample[1], sample[0] != getattr(proto, '_used', None))
                proto._used = sample[0]
            if out.result is not None:
                sup.command(now, out.result.phi)
                rows.append((t, out.result.e, out.phase))
            else:
                rows.append((t, math.nan, out.phase))
            ests.append((t, list(ctl.beta)))
            ev = events[-1] if events else None
            if ev and 't_reset' in ev and 't_resume' not in ev and out.result is not None and out.phase == PHASE_RUN:
                ev['t_resume'] = t
                ev['beta1'] = list(ctl.beta)
        phi_out = sup.update(now)
        if abs(rig.theta) > math.radians(90.0):
            raise AssertionError(f'the arm was lost: theta {math.degrees(rig.theta):.1f} deg '
                                 f'at t = {now:.2f} s, {events}')
    return rows, ests, events


def rms(values):
    return math.sqrt(sum(v * v for v in values) / len(values))


@pytest.fixture(scope='module')
def sequence():
    return simulate(['freeze', 'corrupt', 'disconnect'])


@pytest.mark.parametrize('index', [0, 1, 2])
def test_fault_sequence_estimates_bounded_and_tracking_back(sequence, index):
    rows, ests, events = sequence
    ev = events[index]
    assert 't_latched' in ev and 't_reset' in ev and 't_resume' in ev, ev
    moved = max(abs(a - b) for a, b in zip(ev['beta1'], ev['beta0']))
    peak = max(max(abs(a - b) for a, b in zip(beta, ev['beta0']))
               for t, beta in ests if ev['t_inject'] <= t <= ev['t_resume'])
    t_r = ev['t_resume']
    post = [e for t, e, _ in rows if t_r <= t < t_r + WINDOW_S]
    pre0 = t_r - PERIOD
    assert pre0 >= (events[index - 1]['t_resume'] if index else 4.0) and pre0 + WINDOW_S <= ev['t_inject']
    pre = [e for t, e, _ in rows if pre0 <= t < pre0 + WINDOW_S]
    print(f"{ev['fault']}: latched {(ev['t_latched'] - ev['t_inject']) * 1e3:.0f} ms after injection, reset "
          f"{ev['t_reset'] - ev['t_inject']:.2f} s, resumed {(t_r - ev['t_reset']) * 1e3:.0f} ms after reset; "
          f"beta moved {moved:.4f} N*m (peak during the fault {peak:.4f}); rms e pre {math.degrees(rms(pre)):.3f} deg, "
          f"post {math.degrees(rms(post)):.3f} deg, ratio {rms(post) / rms(pre):.3f}")
    assert all(math.isfinite(e) for e in pre + post)        # no hold inside the windows
    assert moved < BETA_BOUND
    assert rms(post) <= RMS_RATIO * rms(pre)


def test_without_the_rollback_a_freeze_winds_the_estimates_up():
    """The bound above is not loose: with fault_rollback_s 0 the undetected freeze's wind-up stays."""
    _, _, events = simulate(['freeze'], overrides={'fault_rollback_s': 0.0})
    ev = events[0]
    moved = max(abs(a - b) for a, b in zip(ev['beta1'], ev['beta0']))
    print(f'freeze without rollback: beta moved {moved:.4f} N*m')
    assert moved > 2 * BETA_BOUND - 0.05   # 2.08 N*m measured


@pytest.mark.skipif(os.environ.get('WDM_FAULTS_LONG') != '1',
                    reason='~10 s: WDM_FAULTS_LONG=1 (scripts/fault_suite.sh); '
                    "the protocol part is in wdm_core's test_core_faults.py")
def test_an_arm_thrown_out_of_the_plausible_range_holds_safe_and_resumes_once_back():
    """Issue 10, the arm lost at load 15-22: thrown past the plausible range (theta_max_deg 90) the emulated
    arm does not come back under the safe phi (it settles at 312 deg, a second rest of the model), so the
    controller must hold safe for as long as every sample is out of range (never adapting on them); when the
    arm is back inside the range (put back by hand), the normal resume runs: resume_samples good samples,
    the ramp, adaptation, and tracking as good as before (the same maneuver phase one cycle earlier)."""
    files = catalog.experiment_files('delta_adaptive')
    values = batch.merged_params(files, 'adaptive_controller', {'trigger': 'timer'})
    settings = settings_from_params(values)
    ctl = settings.make_controller()
    period = 1.0 / settings.rate_hz
    guard = InputGuard(guard_config_from_params(values, period, settings.stale_periods))
    proto = FaultResume(ctl, resume_config_from_params(values, period))
    rig = Rig(RigOptions(plant='experiment', test_model='delta_wing', theta0=math.radians(15.0)))
    enc = EncoderMap(2048, 1, rig.counts() - round(math.radians(15.0) * 2048 / (2 * math.pi)))
    rows, phi, k = [], settings.safe_phi, 0
    t_lost = 21.5            # s: the pre window (one cycle before the resume) lies before it

    def run_until(t_end):
        nonlocal phi, k
        while k * period < t_end:
            t = k * period
            rig.advance(t, phi)
            theta = enc.angle(rig.counts())
            code = guard.check(theta, t, t, t)
            out = proto.hold(t, code) if code != HOLD_NONE else proto.step(t, theta, True)
            phi = out.result.phi if out.result is not None else settings.safe_phi
            rows.append((t, theta, out.result.e if out.result is not None else math.nan, out.phase, out.reason,
                         list(ctl.beta)))
            k += 1

    run_until(t_lost)
    beta_before = list(ctl.beta)
    rig.plant.theta, rig.plant.theta_dot = math.radians(120.0), 0.0      # thrown over
    run_until(t_lost + 4.0)
    lost = [r for r in rows if t_lost <= r[0] < t_lost + 4.0]
    assert math.degrees(lost[-1][1]) > 300.0                              # it stays lost under the safe phi
    assert all(r[2] != r[2] for r in lost[1:]) and lost[-1][4] == HOLD_REJECTED   # held safe throughout
    assert max(abs(a - b) for a, b in zip(lost[-1][5], beta_before)) < 0.5     # no adaptation on them
    rig.plant.theta, rig.plant.theta_dot = math.radians(15.0), 0.0       # put back by hand
    run_until(t_lost + 4.0 + 2.0 + WINDOW_S)
    back = [r for r in rows if r[0] >= t_lost + 4.0]
    first = next(i for i, r in enumerate(back) if r[2] == r[2])
    assert first <= values['resume_samples'] + 1 and back[first][3] == PHASE_RAMP
    t_res = next(r[0] for r in back[first:] if r[3] == PHASE_RUN)
    assert t_res - back[first][0] == pytest.approx(values['resume_ramp_s'], abs=2 * period)
    post = [r[2] for r in rows if t_res <= r[0] < t_res + WINDOW_S]
    pre = [r[2] for r in rows if t_res - PERIOD <= r[0] < t_res - PERIOD + WINDOW_S]
    assert t_res - PERIOD >= 4.0 and t_res - PERIOD + WINDOW_S <= t_lost
    print(f'arm out of range for 4 s, held safe {len(lost)} steps; back: control after {first} steps, '
          f'rms e pre {math.degrees(rms(pre)):.3f} deg, post {math.degrees(rms(post)):.3f} deg')
    assert all(math.isfinite(e) for e in pre + post)
    assert rms(post) <= RMS_RATIO * rms(pre)
