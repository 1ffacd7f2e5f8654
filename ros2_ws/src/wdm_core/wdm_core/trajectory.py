"""Desired pitch trajectories: a constant initial angle, then a sum of two sinusoids.

The paper's maneuver ("Experimental Results"): a constant initial angle followed by a sum
of two sinusoids, 16.7 s long, repeated while the controller adapts.  The text gives no
amplitudes or frequencies; the presets below are this project's choice (docs/controller.md),
inside the rig's limits (45 deg, 180 deg/s).

One maneuver of length ``period`` (s), local time tau = t mod period:

* ``0 <= tau < hold``: theta_d = theta0 (the constant initial angle);
* ``hold <= tau < period``: theta_d = theta0 + w(s) * (a1 sin(2 pi f1 s + p1) + a2 sin(2 pi f2 s + p2)),
  s = tau - hold, where the window w rises from 0 to 1 over ``blend`` seconds after the hold
  and falls back to 0 over the last ``blend`` seconds, with the quintic smoothstep
  6x^5 - 15x^4 + 10x^3 (w, w', w'' all zero at both ends of each ramp).

So theta_d, theta_d_dot and theta_d_ddot are continuous everywhere, also across maneuver
repetitions (no step in theta_d_ddot), and bounded by |theta_d - theta0| <= a1 + a2.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from wdm_core.errors import ConfigError

MANEUVER_PERIOD = 16.7
RIG_MAX_ANGLE = math.radians(45.0)
RIG_MAX_RATE = math.radians(180.0)


@dataclass(frozen=True)
class TrajectoryParams:
    """One maneuver: angles in rad, frequencies in Hz, times in s, phases in rad."""

    theta0: float
    a1: float
    f1: float
    a2: float
    f2: float
    p1: float = 0.0
    p2: float = 0.0
    hold: float = 2.0
    blend: float = 1.5
    period: float = MANEUVER_PERIOD

    def validate(self) -> None:
        """Raise ConfigError naming the first invalid field."""
        for name in ('theta0', 'a1', 'f1', 'a2', 'f2', 'p1', 'p2', 'hold', 'blend', 'period'):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ConfigError(f'trajectory.{name}', f'must be finite, got {value!r}')
        if self.period <= 0.0:
            raise ConfigError('trajectory.period', f'must be > 0 s, got {self.period}')
        if self.hold < 0.0 or self.blend <= 0.0:
            raise ConfigError('trajectory.blend', 'hold must be >= 0 s and blend > 0 s')
        if self.hold + 2.0 * self.blend > self.period:
            raise ConfigError('trajectory.hold',
                              f'hold + 2*blend = {self.hold + 2 * self.blend:.3f} s exceeds the period {self.period} s')
        for name in ('a1', 'a2', 'f1', 'f2'):
            if getattr(self, name) < 0.0:
                raise ConfigError(f'trajectory.{name}', 'must be >= 0')


#: Presets for the paper's maneuvers (Figs. 11-12, 13, 14); our choice, see docs/controller.md.
PRESETS: dict[str, TrajectoryParams] = {
    # Figs. 11-12: moderate amplitude and rate (range 1..29 deg, peak about 26 deg/s).
    'baseline': TrajectoryParams(theta0=math.radians(15.0), a1=math.radians(10.0), f1=0.2,
                                 a2=math.radians(4.0), f2=0.55),
    # Fig. 13: same amplitudes, about twice the rates (peak about 53 deg/s).
    'high_rate': TrajectoryParams(theta0=math.radians(15.0), a1=math.radians(10.0), f1=0.4,
                                  a2=math.radians(4.0), f2=1.1),
    # Fig. 14: faster than Fig. 12 and larger than Fig. 13 (range 0..38 deg, peak about 65 deg/s); near the
    # rig's reach at 18.4 m/s: holding 38 deg needs phi = -37 deg of the servo's +-45 deg.
    'large_high_rate': TrajectoryParams(theta0=math.radians(19.0), a1=math.radians(15.0), f1=0.4,
                                        a2=math.radians(4.0), f2=1.1),
}


def _smoothstep(x: float) -> tuple[float, float, float]:
    """Quintic smoothstep and its first two derivatives with respect to x (dimensionless)."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0
    x2 = x * x
    x3 = x2 * x
    return (x3 * (10.0 - 15.0 * x + 6.0 * x2),
            30.0 * x2 * (1.0 - x) ** 2,
            60.0 * x * (1.0 - x) * (1.0 - 2.0 * x))


class Trajectory:
    """Repeating maneuver; ``evaluate(t)`` -> (theta_d (rad), theta_d_dot (rad/s), theta_d_ddot (rad/s^2))."""

    def __init__(self, params: TrajectoryParams) -> None:
        params.validate()
        self.params = params

    @classmethod
    def preset(cls, name: str, **overrides: float) -> Trajectory:
        """A preset by name ('baseline', 'high_rate', 'large_high_rate'), fields overridable (SI units)."""
        if name not in PRESETS:
            raise ConfigError('trajectory', f"unknown preset {name!r}; choose one of {sorted(PRESETS)}")
        return cls(replace(PRESETS[name], **overrides))

    def cycle(self, t: float) -> int:
        """Index of the maneuver repetition at time t (s), 0 = first (t < 0 counts as 0)."""
        return max(0, int(math.floor(t / self.params.period)))

    def _window(self, s: float) -> tuple[float, float, float]:
        """Window w(s) and derivatives (1, 1/s, 1/s^2) at time s (s) since the end of the hold."""
        p = self.params
        span = p.period - p.hold
        if s < p.blend:
            w, dw, ddw = _smoothstep(s / p.blend)
            return w, dw / p.blend, ddw / p.blend ** 2
        if s > span - p.blend:
            w, dw, ddw = _smoothstep((span - s) / p.blend)
            return w, -dw / p.blend, ddw / p.blend ** 2
        return 1.0, 0.0, 0.0

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """theta_d (rad), theta_d_dot (rad/s), theta_d_ddot (rad/s^2) at time t (s)."""
        p = self.params
        tau = t - p.period * self.cycle(t)
        s = tau - p.hold
        if s <= 0.0:
            return p.theta0, 0.0, 0.0
        w, dw, ddw = self._window(s)
        w1 = 2.0 * math.pi * p.f1
        w2 = 2.0 * math.pi * p.f2
        sin1, cos1 = math.sin(w1 * s + p.p1), math.cos(w1 * s + p.p1)
        sin2, cos2 = math.sin(w2 * s + p.p2), math.cos(w2 * s + p.p2)
        g = p.a1 * sin1 + p.a2 * sin2
        dg = p.a1 * w1 * cos1 + p.a2 * w2 * cos2
        ddg = -p.a1 * w1 * w1 * sin1 - p.a2 * w2 * w2 * sin2
        return (p.theta0 + w * g,
                dw * g + w * dg,
                ddw * g + 2.0 * dw * dg + w * ddg)

    def peaks(self, step: float = 1e-3) -> tuple[float, float, float, float]:
        """Extremes over one maneuver.

        (min theta_d (rad), max theta_d (rad), max |theta_d_dot| (rad/s), max |theta_d_ddot| (rad/s^2)).
        """
        lo, hi, rate, acc = math.inf, -math.inf, 0.0, 0.0
        n = int(self.params.period / step) + 1
        for k in range(n):
            th, thd, thdd = self.evaluate(k * step)
            lo, hi = min(lo, th), max(hi, th)
            rate, acc = max(rate, abs(thd)), max(acc, abs(thdd))
        return lo, hi, rate, acc

    def check_rig_limits(self, max_angle: float = RIG_MAX_ANGLE, max_rate: float = RIG_MAX_RATE) -> None:
        """Raise ConfigError if theta_d leaves [-max_angle, max_angle] (rad) or |theta_d_dot| > max_rate (rad/s)."""
        lo, hi, rate, _ = self.peaks()
        if max(abs(lo), abs(hi)) > max_angle:
            raise ConfigError('trajectory', f'reaches {math.degrees(max(abs(lo), abs(hi))):.1f} deg, '
                              f'beyond the rig limit {math.degrees(max_angle):.1f} deg')
        if rate > max_rate:
            raise ConfigError('trajectory', f'reaches {math.degrees(rate):.1f} deg/s, '
                              f'beyond the rig limit {math.degrees(max_rate):.1f} deg/s')
