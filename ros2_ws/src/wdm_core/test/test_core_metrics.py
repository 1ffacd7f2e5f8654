"""wdm_core.metrics: the one definition of per-cycle RMS/max, steady-state RMS and time to steady state."""
import math

import numpy as np
import pytest

from wdm_core import metrics

P, DT = 10.0, 0.1          # maneuver period (s), step interval (s): 100 steps per cycle


def _run(amps_deg, dt=DT, period=P):
    """A sine error of amplitude amps_deg[k] (deg) in cycle k, 5 whole periods per cycle."""
    n = int(round(len(amps_deg) * period / dt))
    t = np.round(np.arange(n) * dt, 9)
    cyc = np.floor(t / period + 1e-9).astype(int)
    e = np.radians(np.asarray(amps_deg)[cyc]) * np.sin(2 * math.pi * 0.5 * t)
    return t, e, cyc


def test_per_cycle_rms_max_and_completeness():
    t, e, cyc = _run([2.0, 1.0, 0.5])
    m = metrics.run_metrics(t[:-30], e[:-30], cyc[:-30], P)       # the last cycle cut short
    assert [c.complete for c in m.cycles] == [True, True, False]
    for c, amp in zip(m.cycles[:2], (2.0, 1.0)):
        assert c.rms_error_deg == pytest.approx(amp / math.sqrt(2), rel=1e-3)
        assert c.max_error_deg == pytest.approx(amp, rel=1e-3)
    assert m.steady_state_rms_deg == pytest.approx((2.0 + 1.0) / 2 / math.sqrt(2), rel=1e-3)   # complete ones


def test_steady_rms_is_the_mean_of_the_last_two_complete_cycles():
    assert metrics.steady_rms([1.0, 0.5, 0.3, 0.2], [True] * 4) == pytest.approx(0.25)
    assert metrics.steady_rms([1.0, 0.5, 0.3, 9.0], [True, True, True, False]) == pytest.approx(0.4)
    assert metrics.steady_rms([0.7], [True]) == pytest.approx(0.7)
    assert math.isnan(metrics.steady_rms([0.7], [False]))


def test_time_to_steady_resolves_inside_a_cycle():
    """Cycles 2.0, 1.0, 0.1, 0.1, 0.1 deg: the bound is 1.15 * 0.0707 + 0.05 = 0.131 deg; a window that
    starts in cycle 1 at fraction x of it has RMS^2 = ((1 - x) 1.0^2 + (x + ...) 0.1^2) / 2 - inside the bound
    once (1 - x) * (1 - 0.01) / 2 <= 0.131^2 - 0.005, i.e. for the last 2.5 % of cycle 1 (0.25 s)."""
    t, e, cyc = _run([2.0, 1.0, 0.1, 0.1, 0.1])
    m = metrics.run_metrics(t, e, cyc, P)
    bound = 1.15 * 0.1 / math.sqrt(2) + 0.05
    x = 1.0 - 2 * (bound ** 2 - 0.1 ** 2 / 2) / (1.0 - 0.01)        # window start, fraction of cycle 1
    assert m.time_to_steady_state_s == pytest.approx(P * (1 + x), abs=2 * DT)
    assert P < m.time_to_steady_state_s < 2 * P                     # finer than the cycle grid
    assert m.steady_state_cycle == 1
    # the cycle-aligned windows are the cycles: a flat run is steady from its first step
    t, e, cyc = _run([0.5] * 4)
    assert metrics.run_metrics(t, e, cyc, P).time_to_steady_state_s == 0.0


def test_growing_error_and_short_runs_are_never_steady():
    t, e, cyc = _run([0.1, 0.1, 0.1, 0.5])             # the last cycle far above the mean of the last two
    m = metrics.run_metrics(t, e, cyc, P)
    assert m.time_to_steady_state_s is None and m.steady_state_cycle is None
    t, e, cyc = _run([0.5])
    m = metrics.run_metrics(t[:50], e[:50], cyc[:50], P)   # half a cycle: no complete window
    assert m.time_to_steady_state_s is None and math.isnan(m.steady_state_rms_deg)


def test_safe_hold_steps_are_not_errors_and_a_held_window_is_not_steady():
    t, e, cyc = _run([1.0, 0.2, 0.2, 0.2])
    e = e.copy()
    e[150:160] = np.nan                                # 10 held steps in cycle 1
    m = metrics.run_metrics(t, e, cyc, P)
    assert m.cycles[1].hold_steps == 10 and m.cycles[1].samples == 90 and m.hold_steps == 10
    assert np.isfinite(m.cycles[1].rms_error_deg)
    e[200:] = np.nan                                   # nothing valid from cycle 2 on
    m = metrics.run_metrics(t, e, cyc, P)
    assert m.time_to_steady_state_s is None


def test_bad_input_is_refused_with_a_reason():
    with pytest.raises(ValueError, match='period'):
        metrics.run_metrics([0.0, 0.1], [0.0, 0.0], [0, 0], 0.0)
    with pytest.raises(ValueError, match='length'):
        metrics.run_metrics([0.0, 0.1], [0.0], [0, 0], P)
    m = metrics.run_metrics([], [], [], P)
    assert m.cycles == [] and m.time_to_steady_state_s is None


def test_window_rms_matches_a_direct_sum():
    rng = np.random.default_rng(1)
    t, _, cyc = _run([1.0] * 3)
    e = rng.normal(size=t.size) * 0.01
    r, inside = metrics.window_rms_deg(t, e, P)
    for i in (0, 37, 100, 150, 200):
        sel = (t >= t[i]) & (t < t[i] + P - 1e-9)
        assert r[i] == pytest.approx(math.degrees(math.sqrt(np.mean(e[sel] ** 2))), rel=1e-12)
    assert inside[200] and not inside[230]
