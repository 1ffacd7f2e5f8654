"""Estimator: the paper's filtered backward differences against analytic derivatives."""
import cmath
import math

import pytest

from wdm_core.errors import ConfigError
from wdm_core.estimator import (
    DEFAULT_PERIOD,
    Estimator,
    acceleration_lag,
    acceleration_response,
    filter_coefficient,
    velocity_lag,
    velocity_response,
)

T = DEFAULT_PERIOD


def run_sine(omega: float, amp: float, n: int, phase: float = 0.0):
    est = Estimator(T, 14.3)
    out = []
    for k in range(n):
        out.append(est.update(amp * math.sin(omega * k * T + phase)))
    return out


def test_filter_coefficient_value():
    # f = exp(-2 pi 14.3 / 61.03)
    assert filter_coefficient(T, 14.3) == pytest.approx(math.exp(-2 * math.pi * 14.3 / 61.03), rel=1e-12)
    assert 0.22 < filter_coefficient(T, 14.3) < 0.24


def test_starts_without_transient():
    est = Estimator(T)
    # a rig at rest at 0.3 rad: the rates are zero from the first sample on, not a spike from zeros
    for _ in range(10):
        assert est.update(0.3) == (0.0, 0.0)


def test_ramp_gives_exact_rate_after_history_fills():
    est = Estimator(T)
    rate = 0.7
    for k in range(60):
        thd, thdd = est.update(0.1 + rate * k * T)
    assert thd == pytest.approx(rate, rel=1e-9)
    assert abs(thdd) < 1e-6


@pytest.mark.parametrize('freq_hz', [0.2, 0.55, 1.2, 3.0])
def test_sine_matches_predicted_frequency_response(freq_hz):
    """Steady-state output equals the filter's own frequency response applied to the sinusoid."""
    omega = 2 * math.pi * freq_hz
    amp = 0.2
    n = 400
    out = run_sine(omega, amp, n)
    hv = velocity_response(omega)
    ha = acceleration_response(omega)
    for k in range(300, n):
        z = cmath.exp(1j * omega * k * T)
        assert out[k][0] == pytest.approx(amp * (hv * z).imag, abs=1e-9)
        assert out[k][1] == pytest.approx(amp * (ha * z).imag, abs=1e-7)


@pytest.mark.parametrize('freq_hz', [0.2, 0.55, 1.2])
def test_sine_against_analytic_derivatives_with_predicted_lag(freq_hz):
    """At the maneuver frequencies the estimates are the analytic derivatives delayed by the predicted lag."""
    omega = 2 * math.pi * freq_hz
    amp = 0.2
    n = 600
    out = run_sine(omega, amp, n)
    tv = velocity_lag()
    ta = acceleration_lag()
    assert tv == pytest.approx(2.0 * T + filter_coefficient(T, 14.3) * T / (1 - filter_coefficient(T, 14.3)))
    worst_v = worst_a = 0.0
    worst_v_nolag = 0.0
    for k in range(300, n):
        t = k * T
        thd_true = amp * omega * math.cos(omega * (t - tv))
        thdd_true = -amp * omega ** 2 * math.sin(omega * (t - ta))
        worst_v = max(worst_v, abs(out[k][0] - thd_true))
        worst_a = max(worst_a, abs(out[k][1] - thdd_true))
        worst_v_nolag = max(worst_v_nolag, abs(out[k][0] - amp * omega * math.cos(omega * t)))
    # the lag model is good to a few percent of the signal at these frequencies
    assert worst_v < 0.03 * amp * omega * (1 + (omega * T) ** 2 * 10)
    assert worst_a < 0.06 * amp * omega ** 2 * (1 + (omega * T) ** 2 * 40)
    # and the lag is real: without it the error is clearly larger
    assert worst_v_nolag > 3 * worst_v


def test_lag_values_at_paper_settings():
    assert velocity_lag() == pytest.approx(0.0376, abs=3e-4)
    assert acceleration_lag() == pytest.approx(0.0507, abs=3e-4)
    # the group delay of the exact response at low frequency agrees
    w = 0.5
    assert -cmath.phase(velocity_response(w) / (1j * w)) / w == pytest.approx(velocity_lag(), rel=1e-3)
    assert -cmath.phase(acceleration_response(w) / (-w * w)) / w == pytest.approx(acceleration_lag(), rel=1e-3)


def test_reset_restarts_cleanly():
    est = Estimator(T)
    for k in range(20):
        est.update(0.01 * k)
    est.reset()
    assert not est.started
    assert est.update(1.0) == (0.0, 0.0)


@pytest.mark.parametrize('period,cutoff', [(0.0, 14.3), (-1.0, 14.3), (T, 0.0), (T, 40.0), (float('nan'), 14.3)])
def test_invalid_settings_refused(period, cutoff):
    with pytest.raises(ConfigError):
        Estimator(period, cutoff)
