"""Input guard, fault/resume protocol and the controller's configuration checks (no ROS)."""
import math

import pytest

from wdm_core.control import ControllerConfig, settings_from_params
from wdm_core.errors import ConfigError
from wdm_core.input_guard import (
    HOLD_FUTURE_STAMP,
    HOLD_NO_SAMPLE,
    HOLD_NONE,
    HOLD_RECOVERING,
    HOLD_REJECTED,
    HOLD_SOURCE_FAULT,
    HOLD_STALE,
    HOLD_STEP_ERROR,
    InputGuard,
    guard_config_from_params,
)
from wdm_core.resume import PHASE_HOLD, PHASE_RAMP, PHASE_RUN, FaultResume, resume_config_from_params

pytestmark = pytest.mark.faults
T = 1.0 / 61.03
DEG = math.radians(1.0)


def guard():
    return InputGuard(guard_config_from_params({}, T, 3.0))


@pytest.mark.parametrize('theta', [math.nan, math.inf, -math.inf, 1e300, -1e300, math.radians(95.0)])
def test_guard_rejects_non_finite_and_implausible_angles(theta):
    g = guard()
    assert g.check(0.1, 0.0, 0.0, 0.0) == HOLD_NONE
    assert g.check(theta, T, T, T) == HOLD_REJECTED
    assert g.rejected == 1
    assert g.check(0.1, 2 * T, 2 * T, 2 * T) == HOLD_NONE      # the next good sample passes


def test_guard_rejects_a_jump_and_accepts_a_real_shift_after_one_sample():
    g = guard()
    assert g.check(0.0, 0.0, 0.0, 0.0) == HOLD_NONE
    # 30 deg in one period = 1830 deg/s > 1000 deg/s
    assert g.check(30 * DEG, T, T, T) == HOLD_REJECTED and 'jump' in g.last_reason
    assert g.check(30 * DEG, 2 * T, 2 * T, 2 * T) == HOLD_NONE   # a shift that stays is accepted once
    # after a silence of 1 s a 30 deg change is plausible (30 deg/s)
    assert g.check(0.0, 1.0 + 2 * T, 1.0 + 2 * T, 1.0 + 2 * T) == HOLD_NONE


def test_guard_jump_uses_the_larger_of_stamp_and_receipt_intervals():
    g = guard()
    g.check(0.0, 0.0, 0.0, 0.0)
    # samples received in one burst (receipt 0.1 ms apart) but stamped a period apart: 10 deg/period is fine
    assert g.check(10 * DEG, T, 1e-4, T) == HOLD_NONE
    # a lying stamp cannot shrink the interval below the receipt interval or min_dt: 40 deg -> jump
    assert g.check(50 * DEG, T - 1.0, 2e-4, T) == HOLD_REJECTED


def test_guard_future_stamp_source_fault_and_freshness():
    g = guard()
    assert g.check(0.1, 1000.0, 0.0, now=0.0) == HOLD_FUTURE_STAMP
    assert g.check(0.1, 0.01, 0.0, now=0.0) == HOLD_NONE             # within max_future (clock offset)
    assert g.check(0.1, 0.02, 0.01, now=0.02, fault=True) == HOLD_SOURCE_FAULT
    assert g.rejected == 2 and g.reasons['source reports a fault'] == 1
    assert g.freshness(None, None, 0.0, 0.0) == (HOLD_NO_SAMPLE, math.inf)
    assert g.freshness(1.0, 5.0, 1.01, 5.01)[0] == HOLD_NONE
    # a future stamp: the controller's clock stepped back (or the stamp lies): invalid, not fresh
    code, age = g.freshness(1000.0, 5.0, 1.0, 5.001)
    assert code == HOLD_FUTURE_STAMP and age == pytest.approx(-999.0)
    # fresh stamp, but received long ago on the monotonic clock (a stalled ROS clock): stale
    assert g.freshness(1.0, 5.0, 1.0, 5.5)[0] == HOLD_STALE
    # stamp from the past (the clock stepped forward): stale
    assert g.freshness(1.0, 5.0, 100.0, 5.0)[0] == HOLD_STALE


def test_guard_config_from_params_names_the_bad_parameter():
    cfg = guard_config_from_params({'theta_max_deg': 60.0}, T, 3.0)
    assert cfg.theta_max == pytest.approx(math.radians(60.0)) and cfg.stale_age == pytest.approx(3 * T)
    with pytest.raises(ConfigError) as info:
        guard_config_from_params({'theta_min_deg': 10.0, 'theta_max_deg': 5.0}, T, 3.0)
    assert info.value.param == 'theta_max_deg'


# ----------------------------------------------------------------------------- the protocol
def controller(**kw):
    s = settings_from_params({'deadband_deg': 0.0, **kw})
    return s.make_controller()


def run(fr, t0, n, theta=lambda t: math.radians(15.0)):
    outs = []
    for k in range(n):
        t = t0 + k * T
        outs.append(fr.step(t, theta(t), True))
    return outs


def test_hold_freezes_adaptation_rolls_back_and_resumes_with_a_ramp():
    ctl = controller()
    fr = FaultResume(ctl, resume_config_from_params(
        {'resume_samples': 10, 'resume_ramp_s': 1.0, 'fault_rollback_s': 0.5}, T))
    outs = run(fr, 0.0, 300, theta=lambda t: math.radians(12.0))     # the arm stuck at 12 deg: it adapts
    assert all(o.result is not None for o in outs) and ctl.adapting
    # a transient the source flags late: 25 more steps (0.41 s) of it wind the estimates further
    outs += run(fr, 300 * T, 25, theta=lambda t: math.radians(14.0))
    assert max(abs(a - b) for a, b in zip(ctl.beta, outs[-26].result.beta)) > 0.01
    out = fr.hold(325 * T, HOLD_SOURCE_FAULT)
    assert out.result is None and out.phase == PHASE_HOLD and not ctl.adapting
    # rolled back to the estimates of 0.5 s (31 steps) before the hold, before the transient
    assert ctl.beta == list(outs[-32].result.beta)
    frozen = list(ctl.beta)
    # good samples: 9 are not enough, the 10th starts the ramp at the current angle
    outs = run(fr, 330 * T, 9, theta=lambda t: math.radians(5.0))
    assert all(o.result is None and o.reason == HOLD_RECOVERING for o in outs)
    out = fr.step(339 * T, math.radians(5.0), True)
    assert out.result is not None and out.phase == PHASE_RAMP
    assert out.result.theta_d == pytest.approx(math.radians(5.0))     # the ramp starts where the arm is
    assert out.result.theta_d_dot == pytest.approx(0.0, abs=1e-9)
    outs = run(fr, 340 * T, int(1.0 / T) - 2, theta=lambda t: math.radians(5.0))
    assert all(o.phase == PHASE_RAMP and not o.result.updated for o in outs)
    assert ctl.beta == frozen                                        # nothing learnt while ramping
    outs = run(fr, 340 * T + 1.0, 5)
    assert outs[-1].phase == PHASE_RUN and ctl.adapting                # then adaptation is back
    ref = ctl.trajectory.inner.evaluate(340 * T + 1.0 + 4 * T)
    assert outs[-1].result.theta_d == pytest.approx(ref[0])          # on the maneuver again


def test_a_bad_sample_during_recovery_restarts_the_count_and_operator_choice_is_kept():
    ctl = controller()
    fr = FaultResume(ctl, resume_config_from_params(
        {'resume_samples': 5, 'resume_ramp_s': 0.0, 'fault_rollback_s': 0.1}, T))
    run(fr, 0.0, 10)
    fr.hold(10 * T, HOLD_SOURCE_FAULT)
    fr.set_adapting(False)                    # the operator switches adaptation off during the hold
    run(fr, 11 * T, 4)
    fr.hold(15 * T, HOLD_REJECTED)
    assert [o.result is None for o in run(fr, 16 * T, 5)] == [True] * 4 + [False]
    run(fr, 21 * T, 3)
    assert fr.phase == PHASE_RUN and not ctl.adapting


def test_a_brief_stale_gap_carries_on_and_a_long_one_is_a_fault():
    ctl = controller()
    fr = FaultResume(ctl, resume_config_from_params(
        {'resume_samples': 10, 'resume_ramp_s': 1.0, 'fault_rollback_s': 0.5, 'brief_gap_s': 0.25}, T))
    outs = run(fr, 0.0, 300, theta=lambda t: math.radians(12.0))
    beta = list(ctl.beta)
    for k in range(6):                                     # 0.1 s without a fresh sample (a stalled process)
        assert fr.hold((300 + k) * T, HOLD_STALE).result is None and not ctl.adapting
    assert ctl.beta == beta                                # no rollback
    out = fr.step(306 * T, math.radians(12.0), True)
    assert out.result is not None and out.phase == PHASE_RUN and not out.result.updated     # no ramp
    assert fr.faults == 0 and fr.holds == 1
    run(fr, 307 * T, 8)
    assert not ctl.adapting                                # the restarted estimator settles first
    run(fr, 315 * T, 1)
    assert ctl.adapting
    beta = list(ctl.beta)
    for k in range(20):                                    # 0.33 s stale: a fault
        fr.hold((320 + k) * T, HOLD_STALE)
    assert fr.faults == 1 and fr.fault
    # rolled back over the last 0.5 s of control steps: the brief gap did not cut that history short
    assert ctl.beta == list(outs[-32 + 10].result.beta) and ctl.beta != beta
    assert fr.step(331 * T, math.radians(12.0), True).result is None     # recovering, then the ramp


def test_a_step_error_is_a_hold_and_never_leaves_nan_estimates():
    ctl = controller()
    fr = FaultResume(ctl, resume_config_from_params({}, T))
    run(fr, 0.0, 50)
    good = list(ctl.beta)
    ctl.beta = [math.nan] * 4                 # as if an update had gone wrong
    out = fr.step(50 * T, math.radians(15.0), True)
    assert out.result is None and out.reason == HOLD_STEP_ERROR
    assert all(math.isfinite(b) for b in ctl.beta) and ctl.beta == pytest.approx(good, abs=1e-2)


def test_before_the_first_step_nothing_is_a_fault():
    ctl = controller()
    fr = FaultResume(ctl, resume_config_from_params({}, T))
    assert fr.hold(math.nan, HOLD_NO_SAMPLE).result is None
    assert fr.step(0.0, math.radians(15.0), True).phase == PHASE_RUN     # no resume ramp at start-up


# ----------------------------------------------------------------------------- configuration
def test_safe_phi_must_lie_inside_the_travel():
    with pytest.raises(ConfigError) as info:
        settings_from_params({'safe_phi_deg': 80.0})
    assert info.value.param == 'safe_phi_deg' and 'phi_max_deg' in info.value.message
    settings_from_params({'safe_phi_deg': 45.0})


@pytest.mark.parametrize('text', ['beta: [1e300, 0, 0, 0]\ninertia_ratio: 1.0\n',
                                  'beta: [0, 0, 0, 0]\ninertia_ratio: 1e300\n',
                                  'beta: [0, 0, 0, .nan]\ninertia_ratio: 1.0\n',
                                  'beta: [0, 0, 0, 0]\ninertia_ratio: 0.0\n'])
def test_estimates_file_values_are_checked_against_the_parameter_ranges(tmp_path, text):
    path = tmp_path / 'est.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        settings_from_params({'estimates_file': str(path)}).make_controller()
    assert info.value.param == 'estimates_file'


def test_projection_bounds_apply_to_the_estimates_file(tmp_path):
    path = tmp_path / 'est.yaml'
    path.write_text('beta: [6.0, 0, 0, 0]\ninertia_ratio: 1.0\n')
    settings_from_params({'estimates_file': str(path)}).make_controller()          # within +-1000
    with pytest.raises(ConfigError):
        settings_from_params({'estimates_file': str(path), 'projection': True}).make_controller()


@pytest.mark.parametrize('content', [None, 'beta: [0, 0\n', '- just a list\n'])
def test_missing_or_unreadable_estimates_file_is_a_cold_start_or_an_error_when_required(tmp_path, content):
    path = tmp_path / 'est.yaml'
    if content is not None:
        path.write_text(content)
    ctl = settings_from_params({'estimates_file': str(path), 'beta_initial': [0.5, 0, 0, 0]}).make_controller()
    assert ctl.start_note.startswith('cold start:') and str(path) in ctl.start_note
    assert ctl.beta == [0.5, 0.0, 0.0, 0.0]
    with pytest.raises(ConfigError) as info:
        settings_from_params({'estimates_file': str(path), 'estimates_file_required': True}).make_controller()
    assert info.value.param == 'estimates_file'


def test_beta0_range():
    with pytest.raises(ConfigError):
        ControllerConfig(beta_initial=(1e300, 0.0, 0.0, 0.0)).validate()
