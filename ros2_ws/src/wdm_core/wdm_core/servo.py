"""Hobby-servo model of the wing incidence actuator: travel limits, rate limit, first-order lag."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Mapping

from wdm_core.errors import ConfigError
from wdm_core.rk4 import rk4_step
from wdm_core.schema import Param, check_value

#: The servo's parameters (ROS names; the plant_sim node's, wdm_core.sim_config.SCHEMA): one declaration each,
#: the defaults a model-airplane servo behind a pulse modulator, about 0.15 s per 60 deg (400 deg/s), +-45 deg
#: travel, 20 ms lag.
PARAMS: tuple[Param, ...] = (
    Param('servo_rate_limit_deg_s', 400.0, 'servo rate limit', unit='deg/s', min=1.0, max=10000.0),
    Param('servo_min_deg', -45.0, 'servo travel, lower limit', unit='deg', min=-90.0, max=90.0),
    Param('servo_max_deg', 45.0, 'servo travel, upper limit', unit='deg', min=-90.0, max=90.0),
    Param('servo_time_constant_s', 0.02, 'servo first-order lag (0 = none)', unit='s', min=0.0, max=1.0),
)
#: ServoParams field -> its parameter in :data:`PARAMS` (the names its ConfigErrors carry).
_ROS_NAMES = {'rate_limit': 'servo_rate_limit_deg_s', 'min_angle': 'servo_min_deg', 'max_angle': 'servo_max_deg',
              'time_constant': 'servo_time_constant_s'}


@dataclass(frozen=True)
class ServoParams:
    """Servo parameters (SI); see ``Servo`` for the dynamics.

    rate_limit (rad/s, > 0): the largest |dphi/dt|; min_angle, max_angle (rad):
    travel; time_constant (s, >= 0): first-order lag of the position loop (0 =
    none).  No defaults here: they are those of :data:`PARAMS`, taken by :func:`servo_params`.
    """

    rate_limit: float
    min_angle: float
    max_angle: float
    time_constant: float

    def validate(self) -> ServoParams:
        """Raise ConfigError naming the ROS parameter (:data:`PARAMS`) of the first bad field; return self."""
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ConfigError(_ROS_NAMES[f.name], f'must be a finite number, got {value!r}')
        if self.rate_limit <= 0.0:
            raise ConfigError(_ROS_NAMES['rate_limit'], f'must be > 0 (rad/s), got {self.rate_limit!r}')
        if self.time_constant < 0.0:
            raise ConfigError(_ROS_NAMES['time_constant'], f'must be >= 0 (s), got {self.time_constant!r}')
        if not self.min_angle < self.max_angle:
            raise ConfigError(_ROS_NAMES['min_angle'], 'must be below servo_max_deg')
        if max(abs(self.min_angle), abs(self.max_angle)) > math.pi / 2:
            raise ConfigError(_ROS_NAMES['max_angle'], 'travel must stay within +-90 deg')
        return self


def servo_params(values: Mapping[str, Any] | None = None) -> ServoParams:
    """ServoParams (SI) from parameter values by their ROS names in :data:`PARAMS` (deg, deg/s, s at the
    edge; a name left out takes its default), validated; ConfigError naming the parameter."""
    values = values or {}
    si = {p.field: p.to_si(check_value(p, values.get(p.name, p.default))) for p in PARAMS}
    return ServoParams(rate_limit=si['servo_rate_limit'], min_angle=si['servo_min'], max_angle=si['servo_max'],
                       time_constant=si['servo_time_constant_s']).validate()


class Servo:
    """The servo's state (actual wing incidence phi, rad).

    With time_constant > 0 the servo is the continuous system
        dphi/dt = clip((clip(phi_cmd, travel) - phi) / time_constant, -rate_limit, rate_limit),
    a first-order lag whose speed saturates at the rate limit; it cannot leave
    the travel because its target is clipped to it.  ``step`` integrates it with
    one classical RK4 step (``stages`` gives the four stage values so the plant
    can integrate it together with Eq. (2)).  With time_constant == 0 (an ideal
    position servo) phi jumps toward the command by at most rate_limit*dt per
    step and is held over the step.  Deterministic: the same commands and dts
    give the same phi.
    """

    def __init__(self, params: ServoParams, phi0: float = 0.0) -> None:
        self.params = params.validate()
        if not math.isfinite(phi0):
            raise ConfigError('servo.phi0', f'must be finite, got {phi0!r}')
        self.phi = min(max(float(phi0), params.min_angle), params.max_angle)

    def clip(self, phi_cmd: float) -> float:
        """phi_cmd (rad) clipped to the travel (rad)."""
        return min(max(phi_cmd, self.params.min_angle), self.params.max_angle)

    def rate(self, phi: float, target: float) -> float:
        """dphi/dt (rad/s) at phi (rad) toward the clipped target (rad); time_constant > 0."""
        p = self.params
        return min(max((target - phi) / p.time_constant, -p.rate_limit), p.rate_limit)

    def ideal_move(self, target: float, dt: float) -> float:
        """time_constant = 0: phi (rad) after dt (s) moving toward the clipped target (rad) at the rate limit."""
        max_move = self.params.rate_limit * dt
        return self.clip(self.phi + min(max(target - self.phi, -max_move), max_move))

    def step(self, phi_cmd: float, dt: float) -> float:
        """Advance by dt (s) toward phi_cmd (rad); return the actual phi (rad) at the end of the step.

        The lag is integrated with one RK4 step (wdm_core.rk4), the result clipped to the travel.
        """
        target = self.clip(phi_cmd)
        if self.params.time_constant == 0.0:
            self.phi = self.ideal_move(target, dt)
        else:
            self.phi = self.clip(rk4_step(lambda _t, x: (self.rate(x[0], target),), 0.0, (self.phi,), dt)[0])
        return self.phi
