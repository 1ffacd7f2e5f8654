"""The controller's input guard: which encoder samples may enter the estimator (pure Python, no clock).

Every received sample is checked before it can reach the estimator (:meth:`InputGuard.check`):

- the source marks it as taken during a fault (``EncoderReading.fault``: e-stop, encoder fault, link loss);
- the angle is not finite (NaN, inf) or outside the plausible pitch range [theta_min, theta_max];
- it moved faster than ``max_rate`` from the previous plausible sample (a jump);
- (timer trigger) its stamp lies more than ``max_future`` ahead of the controller's clock.

A rejected sample is counted (per reason) and makes the controller hold its safe command
(wdm_core/resume.py) until enough good samples have restarted the estimator.

Freshness (:meth:`InputGuard.freshness`) uses two clocks, so that neither alone can fool it: the
sample's age on the ROS clock (now - stamp) and its age on the host's monotonic clock since it was
received.  The larger counts; a negative stamp age beyond ``max_future`` (a stamp from the future,
or the controller's clock stepped backwards) is invalid.  Angles in rad, rates in rad/s, times in s.
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, Optional

from wdm_core.errors import ConfigError
from wdm_core.schema import Param, check_value

# Hold reasons (the same numbers as the wdm_msgs/ControllerState HOLD_* constants).
HOLD_NONE = 0
HOLD_NO_SAMPLE = 1
HOLD_STALE = 2
HOLD_FUTURE_STAMP = 3
HOLD_REJECTED = 4
HOLD_SOURCE_FAULT = 5
HOLD_STEP_ERROR = 6
HOLD_RECOVERING = 7

HOLD_NAMES = {HOLD_NONE: 'none', HOLD_NO_SAMPLE: 'no encoder sample yet', HOLD_STALE: 'encoder sample stale',
              HOLD_FUTURE_STAMP: 'encoder stamp in the future', HOLD_REJECTED: 'implausible encoder sample',
              HOLD_SOURCE_FAULT: 'source reports a fault', HOLD_STEP_ERROR: 'control step failed',
              HOLD_RECOVERING: 'collecting good samples to resume'}

#: The guard's and the fault/resume protocol's node parameters (ROS names), part of the controller's
#: schema (wdm_core.control.SCHEMA).
PARAMS: tuple[Param, ...] = (
    Param('theta_min_deg', -90.0, 'Plausible pitch range, lower end: a sample below is rejected', unit='deg',
          min=-360.0, max=360.0),
    Param('theta_max_deg', 90.0, 'Plausible pitch range, upper end', unit='deg', min=-360.0, max=360.0),
    Param('max_theta_rate_deg_s', 1000.0, 'A sample moving faster than this from the previous one is rejected as '
          'a jump (the bridge: 1000)', unit='deg/s', min=1.0, max=1e6),
    Param('max_future_s', 0.1, "Trigger timer: a sample stamped further ahead of the controller's clock is "
          'rejected (future stamp or clock stepped back)', unit='s', min=0.0, max=10.0),
    Param('resume_samples', 10, 'After a safe hold: consecutive good samples (which restart the estimator) '
          'before control resumes', min=5, max=100000),
    Param('resume_ramp_s', 1.5, 'On resume: the reference blends from the held angle onto the running maneuver '
          'over this time, adaptation frozen', unit='s', min=0.0, max=60.0),
    Param('fault_rollback_s', 3.0, 'On a fault the estimates return to their value this long before the hold '
          "began (undoes adaptation on samples a fault detector flagged late; 3 s covers the bridge's "
          'frozen-encoder detection, measured 1.7-2.2 s after the freeze)', unit='s', min=0.0, max=60.0),
    Param('brief_gap_s', 0.25, 'A hold with only stale samples (no rejected or fault-marked one) up to this '
          'long is a gap: control carries on at the next fresh sample, no rollback or ramp', unit='s',
          min=0.0, max=60.0),
)
#: ``{name: default}`` of :data:`PARAMS` (a view, not a second declaration).
GUARD_PARAM_DEFAULTS: dict[str, Any] = {p.name: p.default for p in PARAMS}


@dataclass(frozen=True)
class GuardConfig:
    """Input guard settings: angles rad, rate rad/s, times s.

    No defaults here: they are those of :data:`PARAMS`, taken by :func:`guard_config_from_params`.
    """

    theta_min: float         # rad, theta_min_deg
    theta_max: float         # rad, theta_max_deg
    max_rate: float          # rad/s, max_theta_rate_deg_s
    stale_age: float         # s; older (on either clock) = stale; stale_periods / rate_hz
    max_future: float        # s, max_future_s
    min_dt: float            # s; floor of the time between samples in the jump test (half a period)

    def validate(self) -> None:
        """Raise ConfigError naming the first invalid field (ROS parameter names)."""
        for name, value in (('theta_min_deg', self.theta_min), ('theta_max_deg', self.theta_max),
                            ('max_theta_rate_deg_s', self.max_rate), ('stale_periods', self.stale_age),
                            ('max_future_s', self.max_future)):
            if not math.isfinite(value):
                raise ConfigError(name, f'must be finite, got {value!r}')
        if not self.theta_min < self.theta_max:
            raise ConfigError('theta_max_deg', f'must exceed theta_min_deg ({math.degrees(self.theta_min):g} deg), '
                              f'got {math.degrees(self.theta_max):g} deg')
        if self.max_rate <= 0.0 or self.stale_age <= 0.0 or self.max_future < 0.0 or self.min_dt <= 0.0:
            raise ConfigError('max_theta_rate_deg_s', 'max_theta_rate_deg_s, stale age and min_dt must be > 0 and '
                              'max_future_s >= 0')


class InputGuard:
    """Checks encoder samples; counts rejections (``rejected``, ``reasons``)."""

    def __init__(self, cfg: GuardConfig) -> None:
        cfg.validate()
        self.cfg = cfg
        self.rejected = 0
        self.reasons: Counter[str] = Counter()
        self.last_reason = ''
        self._prev: Optional[tuple[float, float, float]] = None   # (theta rad, stamp s, receipt s) plausible

    def check(self, theta: float, stamp: float, receipt: float, now: Optional[float] = None,
              fault: bool = False) -> int:
        """HOLD_NONE if the sample may enter the estimator, else the hold reason (and it is counted).

        theta (rad); stamp (s, ROS clock); receipt (s, host monotonic clock when received); now (s, the
        controller's ROS clock at receipt, or None to skip the future-stamp test: trigger 'sample');
        fault: the source's fault mark.
        """
        cfg = self.cfg
        reason, detail = HOLD_NONE, ''
        theta = float(theta)
        if fault:
            reason, detail = HOLD_SOURCE_FAULT, 'sample marked fault by its source'
        elif not math.isfinite(theta):
            reason, detail = HOLD_REJECTED, f'angle not finite ({theta!r})'
        elif not cfg.theta_min <= theta <= cfg.theta_max:
            reason, detail = HOLD_REJECTED, (f'angle {math.degrees(theta):.4g} deg outside '
                                             f'[{math.degrees(cfg.theta_min):g}, {math.degrees(cfg.theta_max):g}] deg '
                                             '(theta_min_deg, theta_max_deg)')
        elif not math.isfinite(stamp) or (now is not None and stamp - now > cfg.max_future):
            reason, detail = HOLD_FUTURE_STAMP, 'stamp not finite'
            if math.isfinite(stamp) and now is not None:
                detail = f'stamp {stamp - now:.3f} s ahead of the clock (max_future_s {cfg.max_future:g})'
        elif self._prev is not None:
            p_theta, p_stamp, p_receipt = self._prev
            dt = max(receipt - p_receipt, stamp - p_stamp, cfg.min_dt)
            if abs(theta - p_theta) > cfg.max_rate * dt:
                reason, detail = HOLD_REJECTED, (f'jump of {math.degrees(theta - p_theta):.4g} deg '
                                                 f'in {dt * 1e3:.1f} ms '
                                                 f'(max_theta_rate_deg_s {math.degrees(cfg.max_rate):g})')
        if not fault and math.isfinite(theta) and cfg.theta_min <= theta <= cfg.theta_max and math.isfinite(stamp):
            # the reference of the next jump test: a plausible angle, even one rejected as a jump, so that a
            # real shift (a re-zero) is rejected once, not forever; a single glitch costs at most two samples
            self._prev = (theta, stamp, receipt)
        if reason != HOLD_NONE:
            self.rejected += 1
            self.reasons[HOLD_NAMES[reason] if reason != HOLD_REJECTED else detail.split(' ')[0]] += 1
            self.last_reason = detail
        return reason

    def freshness(self, stamp: Optional[float], receipt: Optional[float], now: float,
                  now_mono: float) -> tuple[int, float]:
        """(hold reason or HOLD_NONE, age s) of the newest accepted sample at controller time ``now`` (s, ROS
        clock) and ``now_mono`` (s, monotonic); ``stamp``/``receipt`` None = no sample yet (age inf)."""
        if stamp is None or receipt is None:
            return HOLD_NO_SAMPLE, math.inf
        age_stamp = now - stamp
        age = max(age_stamp, now_mono - receipt)
        if age_stamp < -self.cfg.max_future:
            return HOLD_FUTURE_STAMP, age_stamp
        if age > self.cfg.stale_age:
            return HOLD_STALE, age
        return HOLD_NONE, age


def guard_config(s: Any) -> GuardConfig:
    """GuardConfig of the controller's settings ``s`` (SI fields theta_min, theta_max (rad), max_theta_rate
    (rad/s), max_future_s, stale_periods, period (s)); not yet validated."""
    return GuardConfig(theta_min=s.theta_min, theta_max=s.theta_max, max_rate=s.max_theta_rate,
                       stale_age=float(s.stale_periods) * float(s.period), max_future=s.max_future_s,
                       min_dt=0.5 * float(s.period))


def guard_config_from_params(values: dict[str, Any], period: float, stale_periods: float) -> GuardConfig:
    """GuardConfig from node parameter values (:data:`PARAMS` names; degrees in ``_deg`` keys, converted by
    the schema's rule), control period (s) and stale_periods; ConfigError naming a bad parameter."""
    fields = {p.field: p.to_si(check_value(p, values.get(p.name, p.default))) for p in PARAMS}
    cfg = guard_config(SimpleNamespace(**fields, stale_periods=stale_periods, period=period))
    cfg.validate()
    return cfg


class CommandGate:
    """The safe hold of a command source without an estimator (the open-loop excitation), on the same
    :class:`InputGuard` as the controller: every encoder sample is checked (:meth:`sample`); a rejected or
    fault-marked sample, no fresh sample (timer trigger) or none yet holds the safe command; after a hold the
    source resumes only after ``resume_samples`` consecutive good samples, and then blends from the safe
    command back onto its own over ``ramp_s`` (raised cosine, :meth:`command`).  Times s, angles rad.
    """

    def __init__(self, guard: InputGuard, resume_samples: int, ramp_s: float) -> None:
        if not (isinstance(resume_samples, int) and resume_samples >= 1):
            raise ConfigError('resume_samples', f'must be an integer >= 1, got {resume_samples!r}')
        if not (math.isfinite(ramp_s) and ramp_s >= 0.0):
            raise ConfigError('resume_ramp_s', f'must be a finite number >= 0 s, got {ramp_s!r}')
        self.guard = guard
        self.resume_samples = resume_samples
        self.ramp_s = float(ramp_s)
        self.reason = HOLD_NO_SAMPLE       # the current hold reason (HOLD_NONE = not holding)
        self.detail = ''
        self.good = 0                      # consecutive good samples since the last rejection
        self.holds = 0                     # holds after the first start
        self.started = False               # the source has commanded once (the first start needs no blend)
        self._newest: Optional[tuple[float, float]] = None   # (stamp s, receipt s) of the newest good sample
        self._ramp_t0 = -math.inf          # time the last hold ended (the blend starts), s

    def sample(self, theta: float, stamp: float, receipt: float, now: Optional[float] = None,
               fault: bool = False) -> int:
        """Check one encoder sample (arguments as :meth:`InputGuard.check`); return its HOLD_* code."""
        code = self.guard.check(theta, stamp, receipt, now, fault)
        if code != HOLD_NONE:
            self._hold(code, self.guard.last_reason)
        else:
            self.good += 1
            self._newest = (stamp, receipt)
        return code

    def _hold(self, code: int, detail: str) -> None:
        if self.reason == HOLD_NONE and self.started:
            self.holds += 1
        self.reason, self.detail, self.good = code, detail, 0

    def command(self, t: float, phi: float, safe_phi: float, now: Optional[float] = None,
                now_mono: Optional[float] = None) -> tuple[float, int]:
        """(command rad, HOLD_* code) at source time t (s) for the source's own command phi (rad).

        now (s, ROS clock) and now_mono (s, monotonic) given: the timer trigger, the newest good sample must
        also be fresh (:meth:`InputGuard.freshness`); None: the sample trigger (one command per sample).
        """
        if now is not None and now_mono is not None:
            stamp, receipt = self._newest if self._newest is not None else (None, None)
            code, age = self.guard.freshness(stamp, receipt, now, now_mono)
            if code != HOLD_NONE:
                self._hold(code, f'sample age {age:.3f} s' if math.isfinite(age) else 'no sample')
        if self.reason != HOLD_NONE:
            need = self.resume_samples if self.started else 1
            if self.good < need:
                return safe_phi, self.reason
            self.reason, self.detail = HOLD_NONE, ''
            self._ramp_t0 = t if self.started else -math.inf
        self.started = True
        x = (t - self._ramp_t0) / self.ramp_s if self.ramp_s > 0.0 else 1.0
        if x >= 1.0:
            return phi, HOLD_NONE
        w = 0.5 - 0.5 * math.cos(math.pi * max(x, 0.0))
        return safe_phi + w * (phi - safe_phi), HOLD_NONE
