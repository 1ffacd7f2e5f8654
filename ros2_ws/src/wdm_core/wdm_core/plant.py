"""Stepping the simulated rig: Eq. (2) with a held wing command, the servo and the encoder.

The one plant stepper shared by the ROS plant simulator (real time and lockstep)
and the headless batch runner, so that both give the same trajectory bit for bit.

Integration: fixed-step classical Runge-Kutta (RK4), at least
``integration_rate_hz`` (default 1 kHz) sub-steps per second; each call to
``advance(phi_cmd, t_end)`` splits [t, t_end] into n = ceil((t_end - t) *
rate) equal sub-steps.  Why fixed-step RK4 and not an adaptive solver:
  - the input is piecewise constant (a command held between samples) and the
    servo is a non-smooth (rate-limited, clipped) system stepped alongside; an
    adaptive solver would have to stop at each command and each servo
    rate-limit corner, while fixed sub-steps end exactly on the command times;
  - it is deterministic by construction: the same commands and end times give
    the same floating-point operations, independent of tolerances, so the
    lockstep ROS run and the batch runner agree to rounding (required: 1e-6 rad);
  - accuracy is ample: the fastest plant mode is about 10 rad/s (1.5 Hz,
    Table 1) and the servo lag 20 ms; with omega h = 0.01 at 1 kHz RK4's
    global error is ~1e-8..1e-6 rad (measured: 1 kHz vs 16 kHz over 3.3 s of a
    +-20 deg command sweep differ by 2e-7 rad, 1e-6 rad with the rate limit
    engaged), far below one encoder count (3.07e-3 rad at 2048 counts/rev); the
    cost is fixed and small (4 model evaluations per sub-step), about 0.5 % of
    real time in Python.
The servo (a rate-saturated first-order lag, ``servo.Servo``) is integrated as a
third state in the same RK4 steps; with time_constant = 0 (ideal servo) its
position is instead stepped and held over each sub-step (first order in h).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wdm_core.encoder import angle_to_counts, count_size, counts_to_angle
from wdm_core.errors import ConfigError
from wdm_core.model import PlantModel, equilibrium_phi, pitch_acceleration
from wdm_core.rk4 import rk4_step
from wdm_core.servo import Servo, ServoParams


@dataclass(frozen=True)
class Realism:
    """Plant realism for testing, all off by default; deterministic under ``seed``.

    turbulence_rms (N*m, >= 0): RMS of a turbulence torque added to Eq. (1), a first-order
    Gauss-Markov (Ornstein-Uhlenbeck) process with corner frequency turbulence_bandwidth_hz (Hz, > 0):
    d' = -w_b d + noise, stepped exactly once per RK4 sub-step (held over the sub-step),
    d_(j+1) = a d_j + rms sqrt(1 - a^2) n_j, a = exp(-w_b h), so its RMS and spectrum do not depend
    on the sub-step h.  encoder_jitter_counts (counts, >= 0): standard deviation of a Gaussian
    jitter added to the angle before quantization, drawn once per sample time.  seed (int >= 0).
    """

    turbulence_rms: float = 0.0
    turbulence_bandwidth_hz: float = 1.0
    encoder_jitter_counts: float = 0.0
    seed: int = 0

    def validate(self) -> Realism:
        """Raise ConfigError naming the plant_sim parameter of the first bad field; return self."""
        for name in ('turbulence_rms', 'turbulence_bandwidth_hz', 'encoder_jitter_counts'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ConfigError(name, f'must be a finite number >= 0, got {value!r}')
        if self.turbulence_bandwidth_hz <= 0.0:
            raise ConfigError('turbulence_bandwidth_hz', f'must be > 0 Hz, got {self.turbulence_bandwidth_hz!r}')
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError('noise_seed', f'must be an integer >= 0, got {self.seed!r}')
        return self


@dataclass(frozen=True)
class PlantSample:
    """One sample of the simulated rig.

    t (s); counts (int, pitch encoder, angle offset applied before
    quantization); theta_measured (rad, counts_to_angle(counts): what the
    encoder reports); phi_measured (rad, the wing's actual incidence, as the
    wing-axle encoder reports it, unquantized); theta_true (rad); theta_dot_true (rad/s).
    """

    t: float
    counts: int
    theta_measured: float
    phi_measured: float
    theta_true: float
    theta_dot_true: float


class Plant:
    """The simulated rig: state [theta, theta_dot], servo, encoder, sim time t.

    plant_model: PlantModel (PlantParams + TestModel); servo_params: ServoParams;
    counts_per_rev: pitch encoder resolution; theta0 (rad), theta_dot0 (rad/s):
    initial state; phi0 (rad): the servo's initial position, by default the
    trim equilibrium_phi(theta0) (so the rig starts at rest) clipped to the
    travel, or 0 when no trim exists (e.g. no wind); integration_rate_hz: the
    minimum RK4 sub-step rate (>= 1000 Hz); t0 (s): initial time.
    """

    def __init__(self, plant_model: PlantModel, servo_params: ServoParams,
                 counts_per_rev: int = 2048, theta0: float = 0.0,
                 integration_rate_hz: float = 1000.0, theta_dot0: float = 0.0,
                 phi0: float | None = None, t0: float = 0.0, realism: Realism = Realism()) -> None:
        plant_model.p.validate()
        self.realism = realism.validate()
        plant_model.test_model.validate()
        for name, value in (('theta0', theta0), ('theta_dot0', theta_dot0), ('t0', t0),
                            ('integration_rate_hz', integration_rate_hz)):
            if not math.isfinite(value):
                raise ConfigError(name, f'must be finite, got {value!r}')
        if abs(theta0) > math.pi:
            raise ConfigError('theta0', 'must be within +-180 deg')
        if integration_rate_hz < 1000.0 or integration_rate_hz > 1e6:
            raise ConfigError('integration_rate_hz', 'must be in [1000, 1e6] Hz (RK4 at 1 kHz or more)')
        counts_to_angle(0, counts_per_rev)  # validates counts_per_rev
        if phi0 is None:
            try:
                phi0 = equilibrium_phi(theta0, plant_model.p, plant_model.test_model)
            except ValueError:
                phi0 = 0.0
        self.model = plant_model
        self.servo = Servo(servo_params, phi0)
        self.counts_per_rev = int(counts_per_rev)
        self.integration_rate_hz = float(integration_rate_hz)
        self.t = float(t0)
        self.theta = float(theta0)
        self.theta_dot = float(theta_dot0)
        self.last_command = self.servo.phi
        turb_seq, jitter_seq = np.random.SeedSequence(realism.seed).spawn(2)
        self._turb_rng = np.random.default_rng(turb_seq)
        self._jitter_rng = np.random.default_rng(jitter_seq)
        self.turbulence = (realism.turbulence_rms * float(self._turb_rng.standard_normal())
                           if realism.turbulence_rms > 0.0 else 0.0)      # N*m, stationary start
        self._jitter = (math.nan, 0.0)           # (sample time, jitter in rad)
        self._inv_j = 1.0 / (plant_model.p.inertia + plant_model.test_model.added_inertia)

    def _accel(self, theta: float, theta_dot: float, phi: float) -> float:
        acc = pitch_acceleration(theta, theta_dot, phi, self.model.p, self.model.test_model)
        if self.turbulence != 0.0:
            acc += self.turbulence * self._inv_j
        return acc

    def _rk4(self, phi_cmd: float, h: float) -> None:
        """One RK4 step (wdm_core.rk4) of [theta, theta_dot, phi] (Eq. (2) and the servo) over h (s)."""
        servo = self.servo
        target = servo.clip(phi_cmd)
        if servo.params.time_constant == 0.0:      # ideal servo: phi moves at once (rate-limited), then held
            phi = servo.ideal_move(target, h)
            self.theta, self.theta_dot = rk4_step(
                lambda _t, x: (x[1], self._accel(x[0], x[1], phi)), self.t, (self.theta, self.theta_dot), h)
            servo.phi = phi
            return
        rate = servo.rate
        th, om, ph = rk4_step(lambda _t, x: (x[1], self._accel(x[0], x[1], x[2]), rate(x[2], target)),
                              self.t, (self.theta, self.theta_dot, servo.phi), h)
        self.theta, self.theta_dot, servo.phi = th, om, servo.clip(ph)

    def advance(self, phi_cmd: float, t_end: float) -> None:
        """Hold the command phi_cmd (rad) through the servo and integrate from t to t_end (s).

        Raises ValueError for a non-finite command or t_end < t.  t_end == t is a no-op.
        """
        if not math.isfinite(phi_cmd):
            raise ValueError(f'wing command must be finite, got {phi_cmd!r}')
        if not math.isfinite(t_end) or t_end < self.t:
            raise ValueError(f't_end = {t_end!r} s is before the plant time {self.t!r} s')
        self.last_command = float(phi_cmd)
        span = t_end - self.t
        if span == 0.0:
            return
        n = max(1, math.ceil(span * self.integration_rate_hz - 1e-9))
        h = span / n
        rms = self.realism.turbulence_rms
        a = math.exp(-2.0 * math.pi * self.realism.turbulence_bandwidth_hz * h) if rms > 0.0 else 0.0
        for _ in range(n):
            self._rk4(phi_cmd, h)
            if rms > 0.0:
                self.turbulence = a * self.turbulence + rms * math.sqrt(1.0 - a * a) * float(
                    self._turb_rng.standard_normal())
        self.t = float(t_end)

    def sample(self) -> PlantSample:
        """The rig's outputs now: encoder counts and angle (offset applied, quantized), phi, true state."""
        jitter = 0.0
        if self.realism.encoder_jitter_counts > 0.0:
            if self._jitter[0] != self.t:      # one draw per sample time: a re-sent sample is the same sample
                self._jitter = (self.t, self.realism.encoder_jitter_counts * count_size(self.counts_per_rev)
                                * float(self._jitter_rng.standard_normal()))
            jitter = self._jitter[1]
        counts = angle_to_counts(self.theta + self.model.p.angle_offset + jitter, self.counts_per_rev)
        return PlantSample(t=self.t, counts=counts,
                           theta_measured=counts_to_angle(counts, self.counts_per_rev),
                           phi_measured=self.servo.phi, theta_true=self.theta,
                           theta_dot_true=self.theta_dot)
