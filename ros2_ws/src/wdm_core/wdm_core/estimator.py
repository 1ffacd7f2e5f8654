"""Velocity and acceleration estimates from sampled pitch angles (the paper's filters).

The paper ("Experimental Setup and Controller Implementation") estimates, at
sampling period T = 1/61.03 s:

    theta_dot_n  = f*theta_dot_(n-1)  + (1-f) * (theta_n - theta_(n-4)) / (4T)
    theta_ddot_n = f*theta_ddot_(n-1) + (1-f) * (theta_dot_n - theta_dot_(n-1)) / T

with f = exp(-2*pi*omega_c*T), omega_c = 14.3 Hz.  Both are linear filters of the
angle samples; their exact frequency responses are given by
:func:`velocity_response` and :func:`acceleration_response`, and the low-frequency
group delays by :func:`velocity_lag` / :func:`acceleration_lag`.

Start-up: the first sample fills the whole angle history and both rates start at
zero, so a rig at rest gives exactly zero rates from the first step (no start-up
transient from a history of zeros).
"""
from __future__ import annotations

import cmath
import math
from collections import deque

from wdm_core.errors import ConfigError

DEFAULT_PERIOD = 1.0 / 61.03
DEFAULT_CUTOFF_HZ = 14.3


def filter_coefficient(period: float, cutoff_hz: float) -> float:
    """f = exp(-2*pi*cutoff_hz*period) (dimensionless); period in s, cutoff_hz in Hz."""
    return math.exp(-2.0 * math.pi * cutoff_hz * period)


def velocity_response(omega: float, period: float = DEFAULT_PERIOD,
                      cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> complex:
    """Frequency response of the velocity estimate to the angle, at omega (rad/s).

    Returns H_v(e^{j omega T}) in 1/s: for theta = sin(omega t) the steady-state estimate
    is Im(H_v * e^{j omega t}).  An ideal differentiator would give j*omega.
    """
    f = filter_coefficient(period, cutoff_hz)
    z1 = cmath.exp(-1j * omega * period)
    return (1.0 - f) / (4.0 * period) * (1.0 - z1 ** 4) / (1.0 - f * z1)


def acceleration_response(omega: float, period: float = DEFAULT_PERIOD,
                          cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> complex:
    """Frequency response of the acceleration estimate to the angle, at omega (rad/s), in 1/s^2.

    An ideal double differentiator would give -omega^2.
    """
    f = filter_coefficient(period, cutoff_hz)
    z1 = cmath.exp(-1j * omega * period)
    return velocity_response(omega, period, cutoff_hz) * (1.0 - f) / period * (1.0 - z1) / (1.0 - f * z1)


def velocity_lag(period: float = DEFAULT_PERIOD, cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> float:
    """Low-frequency delay of the velocity estimate behind the true rate (s).

    The 4-sample backward difference is centred 2 T back; the first-order filter adds
    f T / (1 - f).  At 61.03 Hz and 14.3 Hz: 32.8 ms + 4.9 ms = 37.6 ms.
    """
    f = filter_coefficient(period, cutoff_hz)
    return 2.0 * period + f * period / (1.0 - f)


def acceleration_lag(period: float = DEFAULT_PERIOD, cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> float:
    """Low-frequency delay of the acceleration estimate behind the true acceleration (s).

    Velocity lag + the 1-sample backward difference (T/2) + a second filter f T/(1-f):
    at 61.03 Hz and 14.3 Hz about 50.7 ms.
    """
    f = filter_coefficient(period, cutoff_hz)
    return velocity_lag(period, cutoff_hz) + 0.5 * period + f * period / (1.0 - f)


class Estimator:
    """Filtered backward-difference estimates of theta_dot (rad/s) and theta_ddot (rad/s^2).

    ``Estimator(period, cutoff_hz)``: period in s (> 0), cutoff_hz in Hz (> 0, below the
    Nyquist frequency 1/(2 period)).  Call :meth:`update` once per sample, in order.
    """

    def __init__(self, period: float = DEFAULT_PERIOD, cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> None:
        if not (math.isfinite(period) and period > 0.0):
            raise ConfigError('period', f'must be a positive number of seconds, got {period!r}')
        if not (math.isfinite(cutoff_hz) and 0.0 < cutoff_hz < 0.5 / period):
            raise ConfigError('cutoff_hz',
                              f'must be in (0, {0.5 / period:.3f}) Hz (below Nyquist), got {cutoff_hz!r}')
        self.period = float(period)
        self.cutoff_hz = float(cutoff_hz)
        self.f = filter_coefficient(self.period, self.cutoff_hz)
        self._history: deque[float] = deque(maxlen=5)
        self.theta_dot = 0.0
        self.theta_ddot = 0.0

    def reset(self) -> None:
        """Forget the history; the next sample restarts the estimator (rates zero)."""
        self._history.clear()
        self.theta_dot = 0.0
        self.theta_ddot = 0.0

    @property
    def started(self) -> bool:
        """True once a sample has been seen."""
        return bool(self._history)

    def update(self, theta: float) -> tuple[float, float]:
        """Take the next angle sample theta (rad); return (theta_dot (rad/s), theta_ddot (rad/s^2))."""
        if not self._history:
            self._history.extend([float(theta)] * 5)
            self.theta_dot = 0.0
            self.theta_ddot = 0.0
            return 0.0, 0.0
        self._history.append(float(theta))
        f = self.f
        t = self.period
        theta_dot_prev = self.theta_dot
        self.theta_dot = f * theta_dot_prev + (1.0 - f) * (self._history[-1] - self._history[0]) / (4.0 * t)
        self.theta_ddot = f * self.theta_ddot + (1.0 - f) * (self.theta_dot - theta_dot_prev) / t
        return self.theta_dot, self.theta_ddot
