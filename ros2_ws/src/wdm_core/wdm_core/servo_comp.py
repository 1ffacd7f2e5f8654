"""Servo-lag compensation from the known servo model (beyond the paper), batched over cases.

The servo (wdm_core.servo) is a first-order lag tau with a rate limit r and travel [lo, hi]:
phi' = clip((clip(u, lo, hi) - phi)/tau, -r, r), u held over each control period T.  Without the rate
limit, from phi_0 the position over the period is phi(s) = u + (phi_0 - u) e^(-s/tau), and its mean is

    mean = u - (u - phi_0) a,   a = (tau/T) (1 - e^(-T/tau))       (a = 0.683 for tau = 20 ms, T = 16.4 ms)

The controller wants the wing at phi_des (= xi/M_a2) over the coming period, so it commands

    u = (phi_des - a phi_0) / (1 - a)

(a lead that cancels the lag in the mean), and tracks phi_0 with the same model (exact solution,
rate limit included) from the commands actually sent: no measurement of phi is needed.
``ServoModel.mean_position`` is also what the prediction-error law uses as the applied incidence.
Units: rad, rad/s, s.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

#: The controller's servo-compensation parameters (ROS names), merged into control.PARAM_DEFAULTS.
PARAM_DEFAULTS: dict[str, Any] = {
    'servo_compensation': False,
    'comp_servo_time_constant_s': 0.02,
    'comp_servo_rate_deg_s': 400.0,
}
#: (description, min, max) of each, for the node's declarations.
PARAM_DOCS: dict[str, tuple[str, Any, Any]] = {
    'servo_compensation': ('Servo-lag compensation (beyond the paper): command phi so that the modelled servo\'s '
                           'mean position over the next period is xi/M_a2 (wdm_core/servo_comp.py)', None, None),
    'comp_servo_time_constant_s': ('servo_compensation: the servo lag the controller assumes, s', 1e-4, 1.0),
    'comp_servo_rate_deg_s': ('servo_compensation: the servo rate limit the controller assumes, deg/s', 1.0, 1e4),
}


class ServoModel:
    """The controller's model of the servo for n cases: tau (s), rate (rad/s), lo, hi (rad), period T (s)."""

    def __init__(self, tau: ArrayLike, rate: ArrayLike, lo: ArrayLike, hi: ArrayLike, period: float) -> None:
        self.tau = np.asarray(tau, dtype=float)
        self.rate = np.asarray(rate, dtype=float)
        self.lo = np.asarray(lo, dtype=float)
        self.hi = np.asarray(hi, dtype=float)
        self.period = float(period)
        self.decay = np.exp(-self.period / self.tau)
        self.a = self.tau / self.period * (1.0 - self.decay)
        self.phi = np.zeros_like(self.tau)

    def reset(self, phi: ArrayLike) -> None:
        """The model's servo position (rad)."""
        self.phi = np.array(phi, dtype=float)

    def command(self, phi_des: ArrayLike) -> np.ndarray:
        """The command u (rad) whose mean position over the next period is phi_des (rad), before the travel clip."""
        u: np.ndarray = (np.asarray(phi_des, dtype=float) - self.a * self.phi) / (1.0 - self.a)
        return u

    def mean_and_end(self, u: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(mean position over the period, position at its end), rad, for the held command u (rad)."""
        target = np.minimum(np.maximum(np.asarray(u, dtype=float), self.lo), self.hi)
        d0 = target - self.phi
        sgn = np.sign(d0)
        band = self.rate * self.tau
        t_lin = np.clip((np.abs(d0) - band) / self.rate, 0.0, self.period)   # time at the rate limit
        rest = self.period - t_lin
        phi_lin = self.phi + sgn * self.rate * t_lin
        d1 = target - phi_lin
        dec = np.exp(-rest / self.tau)
        end = target - d1 * dec
        integral = (self.phi * t_lin + sgn * self.rate * t_lin * t_lin / 2.0
                    + target * rest - d1 * self.tau * (1.0 - dec))
        return integral / self.period, end

    def advance(self, u: ArrayLike) -> np.ndarray:
        """Hold the command u (rad) for a period: returns the mean position (rad) and moves the model on."""
        mean, end = self.mean_and_end(u)
        self.phi = end
        return mean


def lag_coefficient(tau: float, period: float) -> float:
    """a = (tau/T)(1 - exp(-T/tau)) of the module docstring (tau, T in s)."""
    return tau / period * (1.0 - math.exp(-period / tau))
