"""Fault-and-resume protocol of the adaptive controller (pure Python, no clock: times passed in, s).

:class:`FaultResume` wraps a :class:`wdm_core.control.AdaptiveController`:

- ``hold(t, reason)``: the step cannot run (stale or future sample, rejected sample, the source's fault
  mark, a failed step).  The command is the safe phi and adaptation is frozen at once.
- A *brief gap* (only stale samples, for at most ``brief_gap_s``: a stalled process on a loaded host)
  ends at the next fresh sample: control carries on at once; the estimator restarts (its history
  spans the gap) and adaptation waits for ``resume_samples`` fresh samples (no wind-up on bad rates).
- Anything else is a *fault*: the estimates go back to their value ``rollback_s`` of control steps
  before (brief gaps not counted) (undoing what a fault the source detects only after a window,
  e.g. a frozen encoder after ``frozen_window_s``, fed into them) and the estimator is reset.  Every
  hold restarts the count of good samples.
- ``step(t, theta, new_sample)`` while holding: a good sample feeds the restarted estimator; after
  ``resume_samples`` consecutive ones (the estimator's history full, its rates settled) the controller
  resumes with a ramp: the reference blends from the angle it holds at onto the running maneuver over
  ``ramp_s`` with the quintic smoothstep (theta_d, theta_d_dot, theta_d_ddot continuous), adaptation
  still frozen.  When the ramp ends, adaptation is what the operator last set (``set_adapting``).
- A step that raises ArithmeticError/ValueError or gives a non-finite command or estimate is a hold
  (HOLD_STEP_ERROR) and the estimates go back as above; nothing can leave a NaN behind.

The maneuver clock keeps running through a hold (the ramp joins the maneuver where it is by then).
Before the first control step nothing is a fault: the first good sample starts the controller directly.
Angles rad, times s, beta N*m.
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, Optional

from wdm_core.errors import ConfigError
from wdm_core.input_guard import HOLD_NO_SAMPLE, HOLD_NONE, HOLD_RECOVERING, HOLD_STALE, HOLD_STEP_ERROR

PHASE_RUN = 0
PHASE_HOLD = 1
PHASE_RAMP = 2


@dataclass(frozen=True)
class ResumeConfig:
    """resume_samples (count), ramp_s (s), rollback_s (s), period (s, the control period), brief_gap_s (s).

    No defaults here: they are those of wdm_core.input_guard.PARAMS, taken by :func:`resume_config_from_params`.
    """

    resume_samples: int      # resume_samples
    ramp_s: float            # s, resume_ramp_s
    rollback_s: float        # s, fault_rollback_s
    period: float            # s, 1/rate_hz
    brief_gap_s: float       # s, brief_gap_s

    def validate(self) -> None:
        if not (isinstance(self.resume_samples, int) and 5 <= self.resume_samples <= 100000):
            raise ConfigError('resume_samples', f'must be an integer >= 5 (the estimator uses 5 samples), '
                              f'got {self.resume_samples!r}')
        for name in ('ramp_s', 'rollback_s', 'brief_gap_s'):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= 60.0):
                raise ConfigError(name, f'must be in [0, 60] s, got {value!r}')


def _smoothstep(x: float) -> tuple[float, float, float]:
    """6x^5 - 15x^4 + 10x^3 and its first two derivatives in x, clamped to [0, 1] (dimensionless)."""
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0
    return (x ** 3 * (10.0 - 15.0 * x + 6.0 * x * x), 30.0 * x * x * (1.0 - x) ** 2,
            60.0 * x * (1.0 - x) * (1.0 - 2.0 * x))


class RampedTrajectory:
    """A trajectory (``evaluate``/``cycle``) with an optional blend from a held angle onto it."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner
        self.params = getattr(inner, 'params', None)
        self._blend: Optional[tuple[float, float, float]] = None   # (t0 s, t1 s, theta_hold rad)

    def start_ramp(self, t0: float, duration: float, theta_hold: float) -> None:
        """Blend from theta_hold (rad) at t0 (s) onto the trajectory at t0 + duration (s)."""
        self._blend = (t0, t0 + duration, theta_hold) if duration > 0.0 else None

    def cycle(self, t: float) -> int:
        return int(self.inner.cycle(t))

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """theta_d (rad), theta_d_dot (rad/s), theta_d_ddot (rad/s^2) at t (s)."""
        d, d_dot, d_ddot = self.inner.evaluate(t)
        if self._blend is None:
            return d, d_dot, d_ddot
        t0, t1, hold = self._blend
        if t >= t1:
            self._blend = None
            return d, d_dot, d_ddot
        span = t1 - t0
        s, ds, dds = _smoothstep((t - t0) / span)
        ds, dds = ds / span, dds / span ** 2
        diff = d - hold
        return hold + s * diff, ds * diff + s * d_dot, dds * diff + 2.0 * ds * d_dot + s * d_ddot

    def __getattr__(self, name: str) -> Any:     # peaks(), check_rig_limits(), ... of the inner trajectory
        if name == 'inner':
            raise AttributeError(name)
        return getattr(self.inner, name)


@dataclass(frozen=True)
class Outcome:
    """One step of the protocol: ``result`` (a control StepResult) or None = send the safe phi;
    ``reason`` (HOLD_*), ``phase`` (PHASE_*), ``detail`` (text for the log)."""

    result: Any
    reason: int
    phase: int
    detail: str = ''


class FaultResume:
    """The fault/hold/resume state machine around an AdaptiveController (see the module docstring)."""

    def __init__(self, controller: Any, cfg: ResumeConfig) -> None:
        cfg.validate()
        self.controller = controller
        self.cfg = cfg
        if not isinstance(controller.trajectory, RampedTrajectory):
            controller.trajectory = RampedTrajectory(controller.trajectory)
        self.trajectory: RampedTrajectory = controller.trajectory
        self.user_adapting = bool(controller.adapting)
        self.phase = PHASE_RUN
        self.reason = HOLD_NONE
        self.started = False
        self.good = 0
        self.holds = 0
        self.ramp_end = -math.inf
        self.fault = False                 # this hold is a fault (not a brief gap)
        self.faults = 0                    # holds that were faults
        self._hold_t0 = math.nan           # controller time the hold began, s
        self.settling = 0                  # after a brief gap: fresh samples still to see before adapting
        self._history: deque[Any] = deque(maxlen=max(1, int(math.ceil(cfg.rollback_s / cfg.period)) + 1))

    # -- operator
    def set_adapting(self, flag: bool) -> None:
        """Adaptation on/off as the operator wants it; applied at once unless holding or ramping."""
        self.user_adapting = bool(flag)
        if self.phase == PHASE_RUN and self.settling == 0:
            self.controller.adapting = self.user_adapting

    def reconfigure(self, config: Any) -> None:
        """Live settings (wdm_core.control.AdaptiveController.reconfigure) and their ``adapt`` switch."""
        self.controller.reconfigure(config)
        self.set_adapting(config.adapt)

    def reset_estimates(self) -> None:
        """Back to the configured initial estimates; the rollback history restarts from them."""
        self.controller.reset_estimates()
        self._history.clear()

    @property
    def adapting(self) -> bool:
        return bool(self.controller.adapting)

    # -- the protocol
    def hold(self, t: float, reason: int, detail: str = '') -> Outcome:
        """This step holds the safe phi for ``reason`` (HOLD_*) at controller time t (s, NaN before the start)."""
        if self.phase != PHASE_HOLD:
            self.phase = PHASE_HOLD
            self.fault = False
            self._hold_t0 = t
            if self.started:
                self.holds += 1
                self.controller.adapting = False
        if reason not in (HOLD_STALE, HOLD_NO_SAMPLE, HOLD_RECOVERING) or not self.started:
            self._become_fault()
        self._check_gap(t)
        self.good = 0
        self.reason = reason
        return Outcome(None, reason, self.phase, detail)

    def _check_gap(self, t: float) -> None:
        if not self.fault and self.started and t - self._hold_t0 > self.cfg.brief_gap_s:
            self._become_fault()

    def _become_fault(self) -> None:
        """The hold is a fault: roll the estimates back, restart the estimator (once per hold)."""
        if self.fault:
            return
        self.fault = True
        self.controller.estimator.reset()
        if self.started:
            self.faults += 1
            # the oldest of the last rollback_s of control steps (brief gaps keep the history: no step in them)
            if self._history:
                _, beta, ratio = self._history[0]
                self.controller.beta = list(beta)
                self.controller.inertia_ratio = ratio
            self._history.clear()

    def step(self, t: float, theta: float, new_sample: bool) -> Outcome:
        """A control step at t (s) with an accepted sample theta (rad); new_sample: not seen by a step yet."""
        ctl = self.controller
        if self.phase == PHASE_HOLD:
            self._check_gap(t)
            if not self.started:
                self.phase = PHASE_RUN
            elif not self.fault:               # a brief gap: carry on, adapt again once the estimator settled
                self.phase = PHASE_RUN
                ctl.estimator.reset()
                self.settling = self.cfg.resume_samples
            else:
                if new_sample:
                    ctl.estimator.update(theta)
                    self.good += 1
                if self.good < self.cfg.resume_samples:
                    self.reason = HOLD_RECOVERING
                    return Outcome(None, HOLD_RECOVERING, self.phase,
                                   f'{self.good}/{self.cfg.resume_samples} good samples')
                self.phase = PHASE_RAMP
                self.ramp_end = t + self.cfg.ramp_s
                self.trajectory.start_ramp(t, self.cfg.ramp_s, theta)
                new_sample = False                      # already fed to the estimator above
        try:
            res = ctl.step(t, theta, new_sample)
        except (ArithmeticError, ValueError) as exc:
            return self.hold(t, HOLD_STEP_ERROR, f'{type(exc).__name__}: {exc}')
        if not (math.isfinite(res.phi) and all(math.isfinite(b) for b in ctl.beta)
                and math.isfinite(ctl.inertia_ratio)):
            return self.hold(t, HOLD_STEP_ERROR, f'non-finite command or estimate (phi {res.phi!r}, beta {ctl.beta!r})')
        self.started = True
        if self.settling > 0 and self.phase == PHASE_RUN:
            self.settling -= 1 if new_sample else 0
            if self.settling == 0:
                ctl.adapting = self.user_adapting
        if self.phase == PHASE_RAMP and t >= self.ramp_end:
            self.phase = PHASE_RUN
            ctl.adapting = self.user_adapting
        self.reason = HOLD_NONE
        self._history.append((t, tuple(ctl.beta), ctl.inertia_ratio))
        return Outcome(res, HOLD_NONE, self.phase)


def resume_config(s: Any) -> ResumeConfig:
    """ResumeConfig of the controller's settings ``s`` (fields resume_samples, resume_ramp_s, fault_rollback_s,
    brief_gap_s, period (s)); not yet validated."""
    return ResumeConfig(resume_samples=s.resume_samples, ramp_s=s.resume_ramp_s, rollback_s=s.fault_rollback_s,
                        period=float(s.period), brief_gap_s=s.brief_gap_s)


def resume_config_from_params(values: dict[str, Any], period: float) -> ResumeConfig:
    """ResumeConfig from node parameter values (wdm_core.input_guard.PARAMS names), period (s); validated."""
    from wdm_core.input_guard import PARAMS
    from wdm_core.schema import check_value
    fields = {p.field: check_value(p, values.get(p.name, p.default)) for p in PARAMS}
    cfg = resume_config(SimpleNamespace(**fields, period=period))
    cfg.validate()
    return cfg
