"""One classical Runge-Kutta (RK4) step: the integrator of the plant (wdm_core.plant), the servo
(wdm_core.servo) and the model validation (wdm_bags validate_model).  Pure Python, no clock.

For dx/dt = deriv(t, x) and a step h (s):

    k1 = deriv(t, x)
    k2 = deriv(t + h/2, x + h/2 k1)
    k3 = deriv(t + h/2, x + h/2 k2)
    k4 = deriv(t + h, x + h k3)
    x(t + h) = x + h/6 (k1 + 2 k2 + 2 k3 + k4)

The robustness kernel (wdm_core/vec_kernel.py) writes the same step out on flat floats for numba;
test_kernel_agrees_with_the_batch_runner (wdm_experiments/test/test_robustness.py) holds it to the plant's.
"""
from __future__ import annotations

from typing import Callable, Sequence

Deriv = Callable[[float, Sequence[float]], Sequence[float]]


def rk4_step(deriv: Deriv, t: float, x: Sequence[float], h: float) -> list[float]:
    """The state at t + h (x's units) from x at t (s) after one RK4 step of h (s); deriv(t, x) returns dx/dt
    (x's units per second), called four times, at t, t + h/2 (twice) and t + h."""
    half = 0.5 * h
    k1 = deriv(t, x)
    k2 = deriv(t + half, [xi + half * ki for xi, ki in zip(x, k1)])
    k3 = deriv(t + half, [xi + half * ki for xi, ki in zip(x, k2)])
    k4 = deriv(t + h, [xi + h * ki for xi, ki in zip(x, k3)])
    sixth = h / 6.0
    return [xi + sixth * (a + 2.0 * b + 2.0 * c + d) for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]
