"""The adaptive_controller node's logic between its messages (pure Python, no rclpy, no clock reads).

The node unpacks each event (an encoder sample, a timer tick, the watchdog, the start-up gate opening,
a failed callback) into plain numbers, calls :class:`ControllerLoop`, and packs the returned
:class:`Output` into its messages: the wing command, the controller state, the estimates and the
/wdm/estimates_array row (:func:`array_labels`).  Times: ``*_ns`` integer nanoseconds on the ROS clock,
``mono`` seconds on the host's monotonic clock (both passed in).

trigger 'timer': each tick steps with the newest accepted sample, or holds the safe command while none is
fresh or one was rejected since the last tick; the watchdog holds it when no tick came for a stale age.
trigger 'sample' (lockstep): one step per new sample, at its stamp; a repeated stamp asks the node to
re-send that step's command (:data:`RESEND`).  Every sample passes the input guard
(wdm_core.input_guard) and every step the fault/resume protocol (wdm_core.resume).  Live settings
(wdm_core.control.SCHEMA's live parameters) given to :meth:`ControllerLoop.reconfigure` apply at the
next step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Optional, Sequence, Union

from wdm_core import basis
from wdm_core.control import controller_spr, save_estimates_yaml
from wdm_core.input_guard import HOLD_NAMES, HOLD_NONE, HOLD_STALE, InputGuard, guard_config
from wdm_core.resume import FaultResume, resume_config

#: Labels of /wdm/estimates_array (std_msgs/Float64MultiArray) after the estimates beta_<name>, one per basis
#: function (wdm_core.basis, :func:`array_labels`), in order; all of them in layout.dim[0].label.
#: (t: s since the controller's first step; stamp: header stamp of the step, s, the sort key for tools)
ARRAY_TAIL = ('inertia_ratio', 'inertia', 'adapting', 'in_deadband', 'holding_safe', 'sample_age', 't', 'stamp')


def array_labels(names: Sequence[str]) -> tuple[str, ...]:
    """All labels of /wdm/estimates_array for the basis ``names``: beta_<name> each, then :data:`ARRAY_TAIL`."""
    return basis.labels(names) + ARRAY_TAIL

PHASE_NAMES = ('run', 'hold', 'ramp')
RESEND = 'resend'     # the sample was the last step's: send that command again (the plant may have missed it)
#: Log kinds of Output.logs (the node keeps one call site per kind: rclpy's throttled logs need it)
LOG_PHASE_INFO, LOG_PHASE_WARN, LOG_REJECT = 'phase_info', 'phase_warn', 'reject'


@dataclass
class Output:
    """One step's messages: command phi (rad), xi (N*m, NaN when holding), ControllerState and
    ParameterEstimates fields, the estimates array row, and log lines (kind, text)."""

    stamp_ns: int
    phi: float
    xi: float
    saturated: bool
    state: dict[str, Any]
    estimates: dict[str, Any]
    array: list[float]
    logs: list[tuple[str, str]] = field(default_factory=list)


def stamp_seconds(ns: int) -> float:
    """A stamp's seconds as the tools read it from the message (sec + nanosec * 1e-9)."""
    return ns // 1_000_000_000 + (ns % 1_000_000_000) * 1e-9


class ControllerLoop:
    """Controller, input guard and fault/resume protocol for one node (see the module docstring)."""

    def __init__(self, settings: Any, mono: float) -> None:
        self.settings = settings
        self.lockstep = settings.trigger == 'sample'
        self.controller = settings.make_controller()
        self.guard = InputGuard(guard_config(settings))
        self.safety = FaultResume(self.controller, resume_config(settings))
        self.pending: Optional[Any] = None    # validated live settings, applied at the next step
        self.sample: Optional[tuple[int, float, float]] = None   # (stamp ns, theta rad, receipt mono s)
        self.reject = HOLD_NONE      # a sample was rejected since the last timer step (its reason)
        self.last_tick = mono        # monotonic s of the last timer step (the watchdog's reference)
        self.used_ns: Optional[int] = None   # stamp of the sample used by the last step
        self.t_start: Optional[int] = None
        self.holding = False
        self._phase_logged: Optional[tuple[int, int]] = None
        self._logs: list[tuple[str, str]] = []

    # -- configuration
    def reconfigure(self, settings: Any) -> None:
        """Validated live settings, applied at the next step (wdm_core.resume.FaultResume.reconfigure)."""
        self.settings = self.pending = settings

    def spr_message(self) -> tuple[bool, str]:
        """(strictly SPR, log text) of the gains (the one SPR check, wdm_core.control.controller_spr)."""
        report = controller_spr(self.settings)
        return report.strict, f'SPR check: {report.message}'

    def start_summary(self, timing_mode: str) -> str:
        """The node's start-up log line."""
        s, note = self.settings, self.controller.start_note
        return (f'trigger={s.trigger} timing_mode={timing_mode} rate={s.rate_hz} Hz trajectory={s.trajectory} '
                f'g1={s.g1} g2={s.g2} pd_form={s.pd_form} estimates={self.controller.estimates()} '
                f'({note.split(":")[0].split(" (")[0]})')

    # -- events
    def encoder(self, ns: int, angle: float, fault: bool, receipt: float, now: Optional[float],
                gate_open: bool) -> Union[Output, str, None]:
        """A sample stamped ``ns`` with angle (rad), received at ``receipt`` (mono s) at ROS time ``now`` (s;
        None in lockstep), ``gate_open``: the start-up handshake is done.  An Output to publish, RESEND, or None."""
        if self.used_ns is not None and ns <= self.used_ns:
            return RESEND if ns == self.used_ns else None
        code = self.guard.check(angle, ns * 1e-9, receipt, None if self.lockstep else now, fault)
        if code != HOLD_NONE:
            self._logs.append((LOG_REJECT, f'encoder sample rejected: {self.guard.last_reason} '
                                           f'({self.guard.rejected} so far)'))
            if self.lockstep:
                self.used_ns = ns
                return self.hold(ns, 0.0, code, self.guard.last_reason)
            self.reject = code
            return None
        self.sample = (ns, float(angle), receipt)
        if not self.lockstep or (self.used_ns is None and not gate_open):
            return None   # timer: the next tick uses it; lockstep: the first step waits for the handshake
        return self.step(ns, float(angle), age=0.0, new_sample=True)

    def gate_opened(self) -> Optional[Output]:
        """The start-up handshake is done: in lockstep the first step takes the waiting sample."""
        if self.lockstep and self.sample is not None and self.used_ns is None:
            return self.step(self.sample[0], self.sample[1], age=0.0, new_sample=True)
        return None

    def timer(self, now_ns: int, mono: float) -> Output:
        """A timer tick at ROS time ``now_ns`` and monotonic ``mono`` (s)."""
        self.last_tick = mono
        ns, theta, receipt = self.sample if self.sample is not None else (None, math.nan, None)
        code, age = self.guard.freshness(None if ns is None else ns * 1e-9, receipt, now_ns * 1e-9, mono)
        pending, self.reject = self.reject, HOLD_NONE
        if pending != HOLD_NONE or code != HOLD_NONE:
            return self.hold(now_ns, age, pending or code, self.guard.last_reason if pending else '')
        return self.step(now_ns, theta, age, ns != self.used_ns, sample_ns=ns)

    def watchdog(self, now_ns: int, mono: float) -> Optional[Output]:
        """The steady-clock watchdog: the safe command when no tick came for the stale age."""
        quiet = mono - self.last_tick
        if quiet > self.guard.cfg.stale_age:
            return self.hold(now_ns, math.inf, HOLD_STALE,
                             f'no control step for {quiet * 1e3:.0f} ms (ROS clock stalled or stepped?)')
        return None

    # -- steps
    def _apply_pending(self) -> None:
        if self.pending is not None:
            self.safety.reconfigure(self.pending)
            self.pending = None

    def _log_phase(self, reason: int, detail: str) -> None:
        phase = (self.safety.phase, reason)
        if phase == self._phase_logged:
            return
        self._phase_logged = phase
        name = PHASE_NAMES[self.safety.phase]
        if reason == HOLD_NONE:
            frozen = ', adaptation frozen' if name == 'ramp' else ''
            self._logs.append((LOG_PHASE_INFO, f'phase {name}: controlling{frozen}'))
        else:
            self._logs.append((LOG_PHASE_WARN, f'phase {name}: holding phi = {math.degrees(self.settings.safe_phi):.2f}'
                               f' deg, {HOLD_NAMES[reason]}' + (f' ({detail})' if detail else '')))

    def _output(self, stamp_ns: int, phi: float, xi: float, saturated: bool, state: dict[str, Any], t: float,
                adapting: bool, in_deadband: bool, age: float) -> Output:
        est = self.controller.estimates()
        estimates = dict(beta=est['beta'], inertia_ratio=est['inertia_ratio'], inertia=est['inertia'],
                         adapting=adapting, in_deadband=in_deadband, basis_names=list(self.settings.basis),
                         **self.controller.excitation())
        array = [*est['beta'], est['inertia_ratio'], est['inertia'], float(adapting), float(in_deadband),
                 float(self.holding), age, t, stamp_seconds(stamp_ns)]
        logs, self._logs = self._logs, []
        return Output(stamp_ns, phi, xi, saturated, state, estimates, array, logs)

    def step(self, t_ns: int, theta: float, age: float, new_sample: bool, sample_ns: Optional[int] = None) -> Output:
        """A control step at ROS time ``t_ns`` with the angle theta (rad) of a sample ``age`` s old."""
        self.used_ns = t_ns if sample_ns is None else sample_ns
        self._apply_pending()
        if self.t_start is None:
            self.t_start = t_ns
        t = (t_ns - self.t_start) * 1e-9
        out = self.safety.step(t, theta, new_sample)
        if out.result is None:
            return self.hold(t_ns, age, out.reason, out.detail, out)
        res = out.result
        self.holding = False
        self._log_phase(HOLD_NONE, '')
        state = dict(theta_d=res.theta_d, theta_d_dot=res.theta_d_dot, theta_d_ddot=res.theta_d_ddot,
                     theta=res.theta, theta_dot=res.theta_dot, theta_ddot=res.theta_ddot, e=res.e, e_dot=res.e_dot,
                     e1=res.e1, xi=res.xi, phi_cmd=res.phi_cmd, maneuver_cycle=res.cycle, sample_age=age,
                     rejected_samples=self.guard.rejected, hold_reason=HOLD_NONE, resume_phase=out.phase)
        return self._output(t_ns, res.phi, res.m_a2 * res.phi, res.saturated, state, t, res.adapting,
                            res.in_deadband, age)

    def hold(self, now_ns: int, age: float, reason: int, detail: str = '', out: Any = None) -> Output:
        """The safe command at ROS time ``now_ns`` (the protocol holds for ``reason``, a HOLD_* code)."""
        t = math.nan if self.t_start is None else (now_ns - self.t_start) * 1e-9
        self._apply_pending()
        out = out or self.safety.hold(t, reason, detail)
        self.holding = True
        self._log_phase(reason, detail)
        safe = self.settings.safe_phi
        # the maneuver cycle runs on through a hold (wdm_core/resume.py): a hold step is counted in the cycle
        # it falls in (wdm_core.metrics counts safe-hold steps per cycle), 0 before the first control step
        cycle = self.controller.trajectory.cycle(t) if math.isfinite(t) else 0
        state = dict(phi_cmd=safe, xi=math.nan, e=math.nan, e_dot=math.nan, e1=math.nan, sample_age=age,
                     rejected_samples=self.guard.rejected, hold_reason=out.reason, resume_phase=out.phase,
                     maneuver_cycle=cycle)
        return self._output(max(now_ns, 0), safe, math.nan, False, state, math.nan, self.controller.adapting,
                            False, age)

    # -- services
    def save(self, path: str) -> tuple[bool, str, str]:
        """~/save_estimates: (success, path used, message); ``path`` '' = the estimates_file parameter."""
        path = path or self.settings.estimates_file
        if not path:
            return False, path, 'no path given and parameter estimates_file is empty'
        try:
            save_estimates_yaml(path, self.controller.estimates())
        except OSError as exc:
            return False, path, f'cannot write {path}: {exc}'
        return True, path, f'estimates saved to {path}'
