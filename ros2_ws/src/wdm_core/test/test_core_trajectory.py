"""Trajectory: hold, two sinusoids, smooth blending, repetition, rig limits."""
import math

import pytest

from wdm_core.errors import ConfigError
from wdm_core.trajectory import MANEUVER_PERIOD, PRESETS, Trajectory, TrajectoryParams


@pytest.mark.parametrize('name', sorted(PRESETS))
def test_presets_inside_rig_limits(name):
    traj = Trajectory.preset(name)
    traj.check_rig_limits()
    lo, hi, rate, _ = traj.peaks()
    assert 0.0 <= lo < hi <= math.radians(45.0)
    assert rate <= math.radians(180.0)


def test_preset_ordering_matches_paper_figures():
    base = Trajectory.preset('baseline').peaks()
    high = Trajectory.preset('high_rate').peaks()
    large = Trajectory.preset('large_high_rate').peaks()
    assert high[2] > 1.5 * base[2]                       # Fig. 13 faster than Fig. 12
    assert large[2] > base[2]                            # Fig. 14 faster than Fig. 12
    assert large[1] - large[0] > high[1] - high[0]       # and larger than Fig. 13


@pytest.mark.parametrize('name', sorted(PRESETS))
def test_derivatives_are_consistent(name):
    traj = Trajectory.preset(name)
    h = 1e-5
    for t in [0.5, 2.3, 3.0, 5.1, 9.9, 15.5, 16.0, 16.69, 16.71, 20.0, 33.1]:
        th_m, thd_m, _ = traj.evaluate(t - h)
        th_p, thd_p, _ = traj.evaluate(t + h)
        _, thd, thdd = traj.evaluate(t)
        assert thd == pytest.approx((th_p - th_m) / (2 * h), abs=1e-6)
        assert thdd == pytest.approx((thd_p - thd_m) / (2 * h), abs=1e-4)


@pytest.mark.parametrize('name', sorted(PRESETS))
def test_no_steps_in_acceleration(name):
    """theta_d_ddot is continuous: sampled at 1 ms, no jump exceeds the jerk bound times the step."""
    traj = Trajectory.preset(name)
    dt = 1e-4
    prev = traj.evaluate(-dt)[2]
    max_jump = 0.0
    for k in range(int(2.2 * MANEUVER_PERIOD / dt)):
        acc = traj.evaluate(k * dt)[2]
        max_jump = max(max_jump, abs(acc - prev))
        prev = acc
    p = traj.params
    w = 2 * math.pi * max(p.f1, p.f2)
    jerk_bound = (p.a1 + p.a2) * (w ** 3 + 60 / p.blend ** 3 + 3 * 6 * w ** 2 / p.blend + 3 * 6 * w / p.blend ** 2)
    assert max_jump <= jerk_bound * dt


def test_hold_then_repeat():
    traj = Trajectory.preset('baseline')
    p = traj.params
    assert traj.evaluate(0.0) == (p.theta0, 0.0, 0.0)
    assert traj.evaluate(p.hold * 0.9) == (p.theta0, 0.0, 0.0)
    assert traj.evaluate(p.hold + 3.0)[0] != p.theta0
    for t in [3.3, 7.7, 12.1]:
        a = traj.evaluate(t)
        b = traj.evaluate(t + 2 * p.period)
        assert a == pytest.approx(b, abs=1e-9)
    assert traj.cycle(0.0) == 0 and traj.cycle(16.69) == 0 and traj.cycle(16.71) == 1 and traj.cycle(50.2) == 3
    # the maneuver ends where it started, at rest
    end = traj.evaluate(p.period - 1e-9)
    assert end[0] == pytest.approx(p.theta0, abs=1e-12) and abs(end[1]) < 1e-9


def test_bounded_by_amplitudes():
    traj = Trajectory.preset('large_high_rate')
    p = traj.params
    lo, hi, _, _ = traj.peaks()
    assert hi - p.theta0 <= p.a1 + p.a2 + 1e-12
    assert p.theta0 - lo <= p.a1 + p.a2 + 1e-12


def test_limits_refused():
    fast = Trajectory(TrajectoryParams(theta0=0.3, a1=0.3, f1=2.0, a2=0.0, f2=0.0))
    with pytest.raises(ConfigError):
        fast.check_rig_limits()
    with pytest.raises(ConfigError):
        Trajectory(TrajectoryParams(theta0=0.3, a1=0.1, f1=0.2, a2=0.0, f2=0.0, hold=15.0))
    with pytest.raises(ConfigError):
        Trajectory.preset('nope')
