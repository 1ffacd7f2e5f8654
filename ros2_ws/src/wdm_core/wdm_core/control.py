"""The paper's adaptive feedback-linearizing controller ("Control and Adaptation Laws").

Plant, in the paper's modified state equation (SI units):

    J theta_ddot = xi + M_a1(theta, theta_dot) + M_g(theta) + M_m(theta, theta_dot),   xi = M_a2 phi

Control law (``pd_form='inertia_scaled'``, the Eq. (3) form; see docs/controller.md (a)):

    xi = J_bar (theta_d_ddot + kd e_dot + kp e) - M_a1k - M_gk - beta_bar . F
    F  = the basis functions of wdm_core.basis (parameter ``basis``); the paper's four by default:
         [cos(theta + psi), -theta cos(theta), -(theta_dot/U) cos(theta), theta |theta| cos(theta)]
    phi = xi / M_a2, clipped to the servo travel

with e = theta_d - theta (rad), J_bar = inertia_ratio * J_nom, the known terms M_a1k, M_a2, M_gk
from Table 2 (``wdm_core.model.known_aero_moment_split`` / ``gravity_moment``).  ``pd_form='literal'``
is the law as printed in the text, xi = J_bar theta_d_ddot + kp e + kd e_dot - ...

Adaptation, forward Euler at T, only while |e| >= deadband, enabled and the step not saturated:

    e1 = e_dot + ke e
    beta_bar      += T * (-g1 F e1_a)
    inertia_ratio += T * ( g2 (1/J_bar) theta_ddot e1_a)

e1_a is e1 in the units chosen by ``adaptation_units`` ('rad': rad/s, 'deg': deg/s; reading (b)).
The signs are those a Lyapunov argument gives for e = theta_d - theta (the printed signs,
+g1 F e1 and -g2 theta_ddot e1 / J_bar, belong to the convention e = theta - theta_d of Sastry and
Bodson; with e = theta_d - theta they drive the estimates away: docs/controller.md).
``update_sign='paper'`` reproduces the printed signs for that comparison.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Mapping, Optional, Sequence

import numpy as np

from wdm_core import adaptation, basis, input_guard, model, resume, servo_comp
from wdm_core.basis import PAPER_BASIS
from wdm_core.errors import ConfigError
from wdm_core.estimator import DEFAULT_CUTOFF_HZ, Estimator
from wdm_core.params import PlantParams
from wdm_core.schema import Param, Schema
from wdm_core.trajectory import PRESETS, Trajectory

#: Declared ranges of the estimates (the node's parameters inertia_ratio0 and beta_bound use the same):
#: a warm-start file or beta_initial outside them is refused.
INERTIA_RATIO_RANGE = (1e-3, 100.0)
BETA_LIMIT = 1e3   # N*m (per unit of F_i), |beta_i| <= BETA_LIMIT
#: Parameters that were renamed: a parameter file still setting the old name is refused with this sentence.
RENAMED_PARAMS: dict[str, str] = {
    'beta0': "was renamed 'beta_initial' (the initial beta estimates, one per function of the parameter 'basis', "
             "so that beta0 is never both the vector and the paper's first component); rename it in the "
             "parameter file",
}


# ----------------------------------------------------------------------------- SPR check
@dataclass(frozen=True)
class SprReport:
    """Result of the positive-realness test of G(s) = (s + ke)/(s^2 + kd s + kp) (gains in 1/s, 1/s^2, 1/s).

    ``strict``: Ioannou-Tao SPR (Hurwitz, Re G(jw) > 0, lim w^2 Re G(jw) = kd - ke > 0).
    ``accepted``: the Lyapunov argument holds: Hurwitz, ke > 0 and kd >= ke.  At kd == ke, G is
    positive real but not strictly; the KYP matrices P = [[ke kd + kp, ke], [ke, 1]] > 0,
    Q = diag(2 ke kp, 2 (kd - ke)) >= 0 still give V_dot = -2 ke kp e^2 <= 0 with (A, Q) observable,
    so e -> 0 (Barbalat); accepted with a warning.
    """

    kp: float
    kd: float
    ke: float
    strict: bool
    accepted: bool
    margin: float
    message: str


def spr_report(kp: float, kd: float, ke: float) -> SprReport:
    """Check (s + ke)/(s^2 + kd s + kp); kp in 1/s^2, kd and ke in 1/s (error-dynamics gains)."""
    values = {'kp': kp, 'kd': kd, 'ke': ke}
    for name, value in values.items():
        if not math.isfinite(value) or value <= 0.0:
            return SprReport(kp, kd, ke, False, False, math.nan,
                             f'{name} = {value!r} must be > 0 '
                             '(s^2 + kd s + kp Hurwitz, zero -ke in the left half plane)')
    margin = kd - ke
    if margin < 0.0:
        return SprReport(kp, kd, ke, False, False, margin,
                         f'kd = {kd:g} < ke = {ke:g}: Re G(jw) = (ke kp + (kd - ke) w^2)/|den|^2 turns negative '
                         f'above w = {math.sqrt(ke * kp / -margin):.3g} rad/s, G is not positive real; choose kd >= ke')
    if margin == 0.0:
        return SprReport(kp, kd, ke, False, True, margin,
                         f'kd = ke = {ke:g}: positive real but not strictly (w^2 Re G(jw) -> kd - ke = 0); '
                         'accepted: V_dot = -2 ke kp e^2 <= 0 still gives e -> 0')
    return SprReport(kp, kd, ke, True, True, margin, f'SPR, margin kd - ke = {margin:g}')


def require_spr(kp: float, kd: float, ke: float, param: str = 'kd') -> SprReport:
    """Raise ConfigError(param) when the gains are refused (see :class:`SprReport`), else return the report."""
    report = spr_report(kp, kd, ke)
    if not report.accepted:
        bad = param
        for name, value in (('kp', kp), ('kd', kd), ('ke', ke)):
            if not math.isfinite(value) or value <= 0.0:
                bad = name
                break
        raise ConfigError(bad, 'SPR condition violated: ' + report.message)
    return report




# ----------------------------------------------------------------------------- the law
@dataclass(frozen=True)
class StepResult:
    """One control step: angles rad, rates rad/s, accelerations rad/s^2, moments N*m, time s."""

    t: float
    theta: float
    theta_dot: float
    theta_ddot: float
    theta_d: float
    theta_d_dot: float
    theta_d_ddot: float
    e: float
    e_dot: float
    e1: float
    xi: float
    phi_cmd: float          # before saturation
    phi: float              # sent to the servo (saturated)
    saturated: bool
    m_a2: float             # N*m/rad
    beta: tuple[float, ...]     # after this step's update, one per basis function (N*m per unit of F_i)
    inertia_ratio: float
    inertia: float          # kg*m^2
    adapting: bool
    in_deadband: bool
    updated: bool
    cycle: int


def control_law(theta: float, theta_dot: float, theta_d: float, theta_d_dot: float, theta_d_ddot: float,
                beta: Sequence[float], inertia: float, kp: float, kd: float, known: PlantParams,
                pd_form: str = 'inertia_scaled',
                fns: Sequence[basis.BasisFn] = basis.functions(basis.PAPER_BASIS),
                ) -> tuple[float, float, tuple[float, ...]]:
    """xi (N*m), M_a2 (N*m/rad) and F for the state (rad, rad/s), reference (rad, rad/s, rad/s^2),
    estimates beta (N*m per unit of F_i) and inertia J_bar (kg*m^2), with the known terms ``known``
    (Table 2) and the basis functions ``fns`` (wdm_core.basis; the paper's four by default)."""
    e = theta_d - theta
    e_dot = theta_d_dot - theta_dot
    m_a1k, m_a2 = model.known_aero_moment_split(theta, theta_dot, known)
    m_gk = model.gravity_moment(theta, known)
    f = basis.evaluate(fns, theta, theta_dot, known.psi, known.u_inf)
    if pd_form == 'inertia_scaled':
        xi = inertia * (theta_d_ddot + kd * e_dot + kp * e)
    else:
        xi = inertia * theta_d_ddot + kp * e + kd * e_dot
    xi -= m_a1k + m_gk + sum(b * fi for b, fi in zip(beta, f))
    return xi, m_a2, f


class AdaptiveController:
    """The adaptive controller: estimator + trajectory + control law + update laws.

    ``step(t, theta)`` takes the encoder angle (rad) at time t (s), one call per sample period.
    """

    def __init__(self, config: Any, known_terms: PlantParams,
                 trajectory: Optional[Trajectory] = None) -> None:
        config.validate()
        self.config = config
        self.known = known_terms
        self.j_nom = config.j_nom if config.j_nom > 0.0 else known_terms.inertia
        if not self.j_nom > 0.0:
            raise ConfigError('j_nom', f'nominal inertia must be > 0 kg*m^2, got {self.j_nom}')
        self.trajectory = trajectory if trajectory is not None else Trajectory.preset('baseline')
        self.estimator = Estimator(config.period, config.cutoff_hz)
        self.adapting = config.adapt
        self.basis_fns = basis.functions(config.basis)
        self.beta: list[float] = list(config.beta_initial)
        self.inertia_ratio = config.inertia_ratio0
        self.law: Optional[adaptation.PredictionErrorLaw] = None
        self.servo_model: Optional[servo_comp.ServoModel] = None
        self._servo_model_set = False
        if config.servo_compensation:
            self.servo_model = servo_comp.ServoModel([config.comp_servo_time_constant_s], [config.comp_servo_rate],
                                                     [config.phi_min], [config.phi_max], config.period)
        self.start_note = ''   # how the estimates started (ControllerConfig.make_controller)
        self._last_t = math.nan
        self._next_trajectory: Optional[Trajectory] = None   # a live preset change, due at the next maneuver
        self._cycle = -1                                      # maneuver index of the last step
        if config.adaptation_law == 'prediction_error':
            if config.pe is None:
                raise ConfigError('adaptation_law', "'prediction_error' needs its pe_* settings (ControllerConfig.pe)")
            self.law = adaptation.PredictionErrorLaw(config.pe, [self.beta], [self.inertia_ratio], self.j_nom)
            self._sync_from_law()

    # -- live settings
    def reconfigure(self, config: Any) -> None:
        """New settings (validated; only the schema's live parameters differ): the gains and the deadband
        apply from the next step, a new trajectory preset at the next maneuver start.  ``adapt`` is not
        applied here (the fault/resume protocol owns the switch: ``wdm_core.resume.FaultResume.reconfigure``)."""
        config.validate()
        if config.trajectory != self.config.trajectory:
            self._next_trajectory = Trajectory.preset(config.trajectory)
        self.config = config

    def _maybe_switch_trajectory(self, t: float) -> None:
        cycle = self.trajectory.cycle(t)
        if self._next_trajectory is not None and cycle > self._cycle:
            new, self._next_trajectory = self._next_trajectory, None
            if hasattr(self.trajectory, 'inner'):      # wdm_core.resume.RampedTrajectory keeps its blend
                self.trajectory.inner, self.trajectory.params = new, new.params
            else:
                self.trajectory = new
        self._cycle = cycle

    # -- estimates
    def reset_estimates(self) -> None:
        """Back to the configured initial estimates (beta_initial, inertia_ratio0)."""
        self.beta = list(self.config.beta_initial)
        self.inertia_ratio = self.config.inertia_ratio0
        self._reset_law()

    def _reset_law(self) -> None:
        if self.law is not None:
            self.law.reset([self.beta], [self.inertia_ratio])
            self._sync_from_law()

    def _sync_from_law(self) -> None:
        assert self.law is not None   # called only with a law from wdm_core.adaptation
        self.beta = [float(b) for b in self.law.beta[0]]
        self.inertia_ratio = float(self.law.inertia_ratio[0])

    def estimates(self) -> dict[str, Any]:
        """Current estimates: beta (list, one per basis function, N*m per unit of F_i), basis (their names),
        inertia_ratio, inertia (kg*m^2), j_nom (kg*m^2)."""
        return {'beta': [float(b) for b in self.beta], 'basis': list(self.config.basis),
                'inertia_ratio': float(self.inertia_ratio),
                'inertia': float(self.inertia_ratio * self.j_nom), 'j_nom': float(self.j_nom)}

    def excitation(self) -> dict[str, float]:
        """The prediction-error law's prediction_error_rms (N*m), covariance_trace, covariance_min_eig.

        NaN for each when the law is not prediction_error.
        """
        if self.law is None:
            return {'prediction_error_rms': math.nan, 'covariance_trace': math.nan, 'covariance_min_eig': math.nan}
        rms, trace, min_eig = (float(x[0]) for x in self.law.excitation())
        return {'prediction_error_rms': rms, 'covariance_trace': trace, 'covariance_min_eig': min_eig}

    def load_estimates(self, data: dict[str, Any], source: str = 'estimates') -> None:
        """Set the estimates from a dict as written by :meth:`estimates` (warm start); ConfigError(source) if bad."""
        try:
            beta = [float(b) for b in data['beta']]
            ratio = float(data['inertia_ratio'])
        except (KeyError, TypeError, ValueError) as exc:
            raise ConfigError(source, f'needs beta (one number per basis function) and inertia_ratio: {exc}') from None
        recorded = data.get('basis', [])
        try:   # a file from before the estimates named their basis: the paper's four
            names = basis.names_of_recording(recorded if isinstance(recorded, (list, tuple)) else [recorded], len(beta))
        except ValueError as exc:
            raise ConfigError(source, str(exc)) from None
        if names != tuple(self.config.basis):
            raise ConfigError(source, f'holds estimates for the basis {list(names)}, but the controller uses '
                              f'{list(self.config.basis)} (parameter basis)')
        check_estimates(self.config, beta, ratio, source)
        self.beta = beta
        self.inertia_ratio = ratio
        self._reset_law()

    # -- the step
    def step(self, t: float, theta: float, new_sample: bool = True) -> StepResult:
        """One control step at time t (s) with the measured angle theta (rad).

        ``new_sample=False`` (a timer step that found no newer encoder sample) keeps the estimator's
        rates instead of feeding it a repeated angle.
        """
        self._maybe_switch_trajectory(t)
        cfg = self.config
        if new_sample or not self.estimator.started:
            theta_dot, theta_ddot = self.estimator.update(theta)
        else:
            theta_dot, theta_ddot = self.estimator.theta_dot, self.estimator.theta_ddot
        theta_d, theta_d_dot, theta_d_ddot = self.trajectory.evaluate(t)
        e = theta_d - theta
        e_dot = theta_d_dot - theta_dot
        e1 = e_dot + cfg.ke * e
        inertia = self.inertia_ratio * self.j_nom
        xi, m_a2, f = control_law(theta, theta_dot, theta_d, theta_d_dot, theta_d_ddot, self.beta, inertia,
                                  cfg.kp, cfg.kd, self.known, cfg.pd_form, self.basis_fns)
        if abs(m_a2) > 1e-9:
            phi_cmd = xi / m_a2
        else:   # no authority: push towards the requested moment's side
            phi_cmd = math.copysign(math.inf, xi * m_a2) if xi != 0.0 else 0.0
        if self.servo_model is not None:
            if not self._servo_model_set:   # the rig starts at rest: the servo is where the first command puts it
                self.servo_model.reset([min(max(phi_cmd if math.isfinite(phi_cmd) else 0.0, cfg.phi_min), cfg.phi_max)])
                self._servo_model_set = True
            phi_cmd = float(self.servo_model.command([phi_cmd])[0])
        phi = min(max(phi_cmd, cfg.phi_min), cfg.phi_max)
        saturated = phi != phi_cmd
        applied = phi if self.servo_model is None else float(self.servo_model.advance([phi])[0])
        in_deadband = abs(e) < cfg.deadband
        update = self.adapting and not in_deadband and not (saturated and cfg.saturation_policy == 'skip')
        if self.law is not None:
            update = self._law_step(t, theta, theta_dot, applied * m_a2, f)
        elif update:
            self._update(f, e1, theta_ddot if cfg.inertia_regressor == 'measured' else theta_d_ddot, inertia)
        return StepResult(t, theta, theta_dot, theta_ddot, theta_d, theta_d_dot, theta_d_ddot, e, e_dot, e1,
                          xi, phi_cmd, phi, saturated, m_a2, tuple(self.beta), self.inertia_ratio,
                          self.inertia_ratio * self.j_nom, self.adapting, in_deadband, update,
                          self.trajectory.cycle(t))

    def _law_step(self, t: float, theta: float, theta_dot: float, xi_applied: float,
                  f: tuple[float, ...]) -> bool:
        """Step of a law from wdm_core.adaptation (xi_applied: M_a2 times the clipped phi, N*m); True if it updated."""
        assert self.law is not None   # called only with a law from wdm_core.adaptation
        if not (t - self._last_t <= 1.5 * self.config.period):
            self.law.restart_filter()     # first step, or a gap in the samples: no stale filter history
        self._last_t = t
        m_a1k, _ = model.known_aero_moment_split(theta, theta_dot, self.known)
        known = m_a1k + model.gravity_moment(theta, self.known)
        started = self.law.started
        self.law.step(np.array([theta]), np.array([known]), np.array([xi_applied]), np.array([f]), self.adapting)
        self._sync_from_law()
        return bool(self.adapting and started)

    def _update(self, f: tuple[float, ...], e1: float, theta_ddot: float, inertia: float) -> None:
        """Forward-Euler step of the update laws (see the module docstring)."""
        cfg = self.config
        e1a = math.degrees(e1) if cfg.adaptation_units == 'deg' else e1
        sign = 1.0 if cfg.update_sign == 'lyapunov' else -1.0
        t = cfg.period
        self.beta = [b - sign * t * cfg.g1 * w * fi * e1a for b, w, fi in zip(self.beta, cfg.gain_weights, f)]
        self.inertia_ratio += sign * t * cfg.g2 * theta_ddot * e1a / inertia
        if cfg.projection:
            self.beta = [min(max(b, -cfg.beta_bound), cfg.beta_bound) for b in self.beta]
            self.inertia_ratio = min(max(self.inertia_ratio, cfg.inertia_ratio_min), cfg.inertia_ratio_max)
        elif self.inertia_ratio < 1e-3:
            # J_bar must stay positive for the law to make sense; the minimal guard without projection.
            self.inertia_ratio = 1e-3


def check_estimates(config: Any, beta: list[float], ratio: float, source: str = 'estimates') -> None:
    """ConfigError(source) unless beta (one value per basis function, N*m per unit of F_i) and the inertia
    ratio lie in the parameters' ranges: |beta_i| <= BETA_LIMIT, ratio in INERTIA_RATIO_RANGE, and with
    projection on, inside its bounds too."""
    lo, hi = INERTIA_RATIO_RANGE
    n = len(config.basis)
    if len(beta) != n or not all(math.isfinite(b) and abs(b) <= BETA_LIMIT for b in beta):
        raise ConfigError(source, f'beta must be {n} finite numbers (one per basis function) within '
                          f'+-{BETA_LIMIT:g} N*m (the range of beta_initial), got {beta}')
    if not (math.isfinite(ratio) and lo <= ratio <= hi):
        raise ConfigError(source,
                          f'inertia_ratio must be in [{lo:g}, {hi:g}] (the range of inertia_ratio0), got {ratio}')
    if config.projection and (any(abs(b) > config.beta_bound for b in beta)
                              or not config.inertia_ratio_min <= ratio <= config.inertia_ratio_max):
        raise ConfigError(source, f'with projection on, |beta_i| <= beta_bound ({config.beta_bound:g} N*m) and '
                          f'inertia_ratio in [{config.inertia_ratio_min:g}, {config.inertia_ratio_max:g}], '
                          f'got {beta}, {ratio}')


def with_overrides(config: Any, **changes: Any) -> Any:
    """A copy of config with fields changed (SI units)."""
    return replace(config, **changes)



# ----------------------------------------------------------------------------- the node's parameters
#: The adaptive_controller node's parameters: one declaration each (wdm_core.schema).  The node declares
#: exactly these (descriptors, read-only unless live) and the batch runner reads the same YAML files
#: through :func:`settings_from_params`, so both run the same configuration.  ``live`` ones take effect at
#: the next control step after validation (the trajectory preset at the next maneuver start).
PARAMS: tuple[Param, ...] = (
    Param('trigger', 'timer', "'timer': 61.03 Hz timer using the newest encoder sample (real time); "
          "'sample': one step per received encoder sample at its stamp (lockstep, use_sim_time true)",
          choices=('timer', 'sample')),
    Param('timing_mode', 'executor', "Timer trigger only: 'executor' = an rclpy timer on the executor; 'thread' = "
          'a dedicated thread sleeping to absolute deadlines that steps and publishes (as ros2_control\'s '
          'controller manager; docs/benchmarks.md compares both); the batch runner ignores it',
          choices=('executor', 'thread')),
    Param('thread_priority', 0, "timing_mode 'thread': SCHED_FIFO priority of the control thread, 1..99 (0 = "
          'normal scheduling; needs CAP_SYS_NICE or an rtprio limit, else the start-up log says so)', min=0, max=99),
    Param('rate_hz', 61.03, 'Control rate (the paper: 61.03); also the period T of the estimator and the Euler '
          'updates', unit='Hz', min=1.0, max=2000.0),
    Param('known_terms', 'table2', "Known-terms parameter file (name in wdm_core/data or a path); 'table2' = the "
          "paper's Table 2"),
    Param('trajectory', 'baseline', 'Maneuver preset; a change applies at the next maneuver start',
          choices=tuple(PRESETS), live=True),
    Param('kp', 180.0, "Proportional gain of the error dynamics, 1/s^2 (times J_bar in pd_form 'inertia_scaled'; "
          'N*m/rad in literal)', unit='1/s^2', min=0.0, max=1e5, live=True),
    Param('kd', 8.0, "Derivative gain, 1/s (inertia_scaled) or N*m*s/rad (literal)", unit='1/s', min=0.0, max=1e4,
          live=True),
    Param('ke', 8.0, 'Error filter parameter of e1 = e_dot + ke e (SPR needs kd >= ke; in literal kd/J_nom >= ke)',
          unit='1/s', min=0.0, max=1e4, live=True),
    Param('g1', 0.08, 'Adaptation gain of beta (0 = no beta adaptation)', min=0.0, max=1e3, live=True),
    Param('g2', 0.0, 'Adaptation gain of the inertia ratio (0 = inertia known)', min=0.0, max=1e3, live=True),
    Param('deadband_deg', 1.4, 'No update while |e| is below this', unit='deg', min=0.0, max=45.0, live=True),
    Param('cutoff_hz', DEFAULT_CUTOFF_HZ, 'Estimator filter cutoff omega_c', unit='Hz', min=0.01, max=1000.0),
    Param('j_nom', 0.0, 'Nominal inertia J_nom (0 = from known_terms)', unit='kg*m^2', min=0.0, max=100.0),
    Param('pd_form', 'inertia_scaled', "'inertia_scaled': xi = J_bar (theta_d_ddot + kd e_dot + kp e) - ... "
          "(Eq. 3); 'literal': xi = J_bar theta_d_ddot + kp e + kd e_dot - ... (as printed)",
          choices=('inertia_scaled', 'literal')),
    Param('adaptation_units', 'deg', "Units of e1 in the update laws: 'rad' or 'deg' (reading (b))",
          choices=('rad', 'deg')),
    Param('update_sign', 'lyapunov', "'lyapunov' (stable for e = theta_d - theta) or 'paper' (the printed signs; "
          'diverges, kept for comparison)', choices=('lyapunov', 'paper')),
    Param('saturation_policy', 'skip', "'skip': no update on a step whose phi was clipped; 'update': update anyway",
          choices=('skip', 'update')),
    Param('inertia_regressor', 'measured', "Regressor of the inertia-ratio update: 'measured' (theta_ddot "
          "estimate, the paper) or 'desired' (theta_d_ddot)", choices=('measured', 'desired')),
    Param('phi_min_deg', -45.0, 'Lower servo travel limit for the command', unit='deg', min=-90.0, max=90.0),
    Param('phi_max_deg', 45.0, 'Upper servo travel limit for the command', unit='deg', min=-90.0, max=90.0),
    Param('adapt', True, 'Adaptation enabled (service ~/set_adaptation sets this parameter too)', live=True),
    Param('basis', list(PAPER_BASIS), 'Basis functions F of the unknown moment beta . F, by name from the table '
          "BASIS_FUNCTIONS in wdm_core/basis.py; default the paper's four", kind='str[]'),
    Param('beta_initial', None, 'Initial beta estimates (cold start), one per basis function, N*m per unit of F_i; '
          'unset = 0 each (was beta0)', unit='N*m', min=-BETA_LIMIT, max=BETA_LIMIT, kind='float[]'),
    Param('gain_weights', None, 'Multipliers of g1, one per basis function (> 0); unset = 1 each', min=0.0,
          kind='float[]'),
    Param('inertia_ratio0', 1.0, 'Initial inertia ratio Lambda = J_bar/J_nom', min=INERTIA_RATIO_RANGE[0],
          max=INERTIA_RATIO_RANGE[1]),
    Param('projection', False, 'Parameter projection (beyond the paper): clip Lambda and beta'),
    Param('inertia_ratio_min', 0.3, 'Projection: lower bound of Lambda', min=1e-3, max=100.0),
    Param('inertia_ratio_max', 3.0, 'Projection: upper bound of Lambda', min=1e-3, max=100.0),
    Param('beta_bound', 5.0, 'Projection: |beta_i| bound', unit='N*m', min=1e-6, max=BETA_LIMIT),
    Param('estimates_file', '', 'Warm start: load estimates from this YAML at start (values outside the ranges of '
          'beta_initial/inertia_ratio0, or for another basis, refuse start-up; a missing or unreadable file is a '
          'warning and a cold start); default path of ~/save_estimates'),
    Param('estimates_file_required', False, 'A missing or unreadable estimates_file refuses start-up (exit 2) '
          'instead of a cold start'),
    Param('safe_phi_deg', 0.0, 'Wing command held while no encoder sample is fresh, a sample is rejected or the '
          'source reports a fault; inside [phi_min_deg, phi_max_deg]', unit='deg', min=-90.0, max=90.0),
    Param('stale_periods', 3.0, 'A sample older than this many periods is stale (timer trigger): hold '
          'safe_phi_deg', min=0.5, max=1000.0),
    Param('ready_wait_for', '', "trigger 'sample' (lockstep): comma-separated node names (e.g. plant_sim,"
          'wdm_bag_recorder) whose /wdm/ready announcement the first step waits for, every output '
          'topic matched in both directions (wdm_ros.readiness); empty = at once'),
    *input_guard.PARAMS,      # input guard and fault/resume protocol (wdm_core/input_guard.py, wdm_core/resume.py)
    *adaptation.PARAMS,       # the adaptation laws beyond the paper's (docs/controller.md)
    *servo_comp.PARAMS,
)


def literal_j_nom(s: Any) -> float:
    """J_nom (kg*m^2) of settings ``s``: ``j_nom``, or with 0 the known-terms file's inertia (Table 2: 0.109)."""
    if s.j_nom > 0.0:
        return float(s.j_nom)
    from wdm_core.params import load_plant_params
    try:
        return float(load_plant_params(s.known_terms).inertia)
    except ConfigError as exc:
        raise ConfigError('known_terms', f'{s.known_terms!r}: {exc.message}') from None


def controller_spr(s: Any) -> SprReport:
    """The SPR test of settings ``s`` (the one check, start-up and live): the error-dynamics gains are kp, kd
    ('inertia_scaled') or kp/J_nom, kd/J_nom ('literal': J_nom s^2 + kd s + kp)."""
    kp, kd = s.kp, s.kd
    if s.pd_form == 'literal':
        j = literal_j_nom(s)
        kp, kd = kp / j, kd / j
    return spr_report(kp, kd, s.ke)


def _check_settings(s: Any) -> None:
    """The controller's cross-field checks (ConfigError naming the ROS parameter)."""
    if not s.phi_min < s.phi_max:
        raise ConfigError('phi_max_deg', f'must exceed phi_min_deg ({math.degrees(s.phi_min):g} deg), '
                          f'got {math.degrees(s.phi_max):g} deg')
    if not s.phi_min <= s.safe_phi <= s.phi_max:
        raise ConfigError('safe_phi_deg', f'{math.degrees(s.safe_phi):g} deg lies outside the travel [phi_min_deg, '
                          f'phi_max_deg] = [{math.degrees(s.phi_min):g}, {math.degrees(s.phi_max):g}] deg; '
                          'choose a value inside')
    names = basis.check_basis(s.basis)
    per = f'{len(names)} (one per basis function: {", ".join(names)})'
    for name in ('beta_initial', 'gain_weights', 'pe_beta_min', 'pe_beta_max'):
        if len(getattr(s, name)) != len(names):
            raise ConfigError(name, f'must be {per} values, got {list(getattr(s, name))!r}')
    if not all(w > 0.0 for w in s.gain_weights):
        raise ConfigError('gain_weights', f'must be {per} positive numbers, got {list(s.gain_weights)!r}')
    if not s.inertia_ratio_min < s.inertia_ratio_max:
        raise ConfigError('inertia_ratio_min', 'need 0 < inertia_ratio_min < inertia_ratio_max')
    s.pe.validate()                             # (checked whichever law runs, so a switch cannot fail later)
    report = controller_spr(s)
    if not report.accepted:
        bad = next((n for n in ('kp', 'kd', 'ke') if not getattr(s, n) > 0.0), 'kd')
        raise ConfigError(bad, 'SPR condition violated: ' + report.message)
    Estimator(s.period, s.cutoff_hz)            # cutoff vs Nyquist (ConfigError('cutoff_hz'))
    input_guard.guard_config(s).validate()      # plausible range, rates
    resume.resume_config(s).validate()


def _make_controller(self: Any) -> AdaptiveController:
    """A fresh AdaptiveController (known terms loaded, trajectory preset built, warm start applied)."""
    from wdm_core.params import load_plant_params
    try:
        known = load_plant_params(self.known_terms)
    except ConfigError as exc:
        raise ConfigError('known_terms', f'{self.known_terms!r}: {exc.message}') from None
    controller = AdaptiveController(self, known, Trajectory.preset(self.trajectory))
    controller.start_note = 'cold start (no estimates_file set)'
    if self.estimates_file:
        try:
            data = load_estimates_yaml(self.estimates_file)
        except ConfigError as exc:
            if self.estimates_file_required:
                raise ConfigError('estimates_file', exc.message + ' (estimates_file_required is true)') from None
            controller.start_note = (f'cold start: estimates_file unusable ({exc.message}); using beta_initial and '
                                     'inertia_ratio0 (set estimates_file_required: true to refuse instead)')
        else:
            controller.load_estimates(data, 'estimates_file')
            controller.start_note = f'warm start from {self.estimates_file}'
    return controller


def _pe(self: Any) -> adaptation.PredictionErrorSettings:
    """The prediction-error law's settings (period = 1/rate_hz s), from this configuration's pe_* values."""
    return adaptation.settings_from_params({p.name: getattr(self, p.name) for p in adaptation.PARAMS
                                            if p.name != 'adaptation_law'}, self.period, self.basis)


def per_basis_defaults(names: Sequence[str]) -> dict[str, list[float]]:
    """Defaults of the parameters with one value per basis function (names from wdm_core.basis): beta_initial
    0 (N*m per unit of F_i), gain_weights 1, the prediction-error box pe_beta_min/max
    (wdm_core.adaptation.default_box)."""
    n = len(basis.check_basis(names))
    return {'beta_initial': [0.0] * n, 'gain_weights': [1.0] * n, **adaptation.default_box(names)}


def _derive_per_basis(values: dict[str, Any]) -> None:
    """Schema ``derive``: the per-basis-function lists left unset take :func:`per_basis_defaults` of the
    chosen ``basis`` (in place; ROS units)."""
    for name, default in per_basis_defaults(values['basis']).items():
        if values.get(name) is None:
            values[name] = default


SCHEMA = Schema('adaptive_controller', PARAMS, checks=(_check_settings,), settings_name='ControllerConfig',
                derive=_derive_per_basis,
                namespace={'period': property(lambda self: 1.0 / self.rate_hz, doc='Control period T = 1/rate_hz, s.'),
                           'pe': property(_pe), 'make_controller': _make_controller})
#: The controller's settings (generated from :data:`SCHEMA`; SI units: ``deadband``, ``phi_min``, ``phi_max``,
#: ``safe_phi``, ``theta_min``, ... in rad, ``max_theta_rate``, ``comp_servo_rate`` in rad/s; ``period`` and
#: ``pe`` derived).  ``ControllerConfig(kp=...)`` changes fields from the defaults; ``validate()`` checks all.
ControllerConfig = SCHEMA.settings_type
ControllerSettings = ControllerConfig      # the node's settings and the law's are one object
#: ``{name: default}`` of the node's parameters (ROS names and units; a view of :data:`SCHEMA`).
PARAM_DEFAULTS: dict[str, Any] = SCHEMA.defaults()


def settings_from_params(values: Mapping[str, Any]) -> Any:
    """The validated ControllerConfig for parameter values (ROS names, degrees in ``_deg`` keys).

    Missing keys take their defaults; unknown keys, wrong types, out-of-range values and failed
    cross-field checks (the SPR condition included) raise ConfigError naming the ROS parameter; a renamed
    parameter (:data:`RENAMED_PARAMS`) is refused with a sentence naming the new name.
    """
    renamed = sorted(set(values) & set(RENAMED_PARAMS))
    if renamed:
        raise ConfigError(renamed[0], RENAMED_PARAMS[renamed[0]])
    return SCHEMA.build(values)


def load_params_yaml(path: str, node_name: str = 'adaptive_controller') -> dict[str, Any]:
    """The ``<node_name>: ros__parameters:`` block of a ROS params file (also ``/**``), as a dict."""
    import yaml
    try:
        with open(path, encoding='utf-8') as fh:
            raw = yaml.safe_load(fh) or {}
    except OSError as exc:
        raise ConfigError('params_file', f'cannot read {path!r}: {exc}') from None
    out: dict[str, Any] = {}
    for key in ('/**', node_name, '/' + node_name):
        block = raw.get(key) if isinstance(raw, dict) else None
        if isinstance(block, dict) and isinstance(block.get('ros__parameters'), dict):
            out.update(block['ros__parameters'])
    return out


def save_estimates_yaml(path: str, estimates: dict[str, Any], t: float = math.nan) -> None:
    """Write estimates (as from AdaptiveController.estimates()) to a YAML file; t (s) is the step time."""
    import os

    import yaml
    data = {'beta': [float(b) for b in estimates['beta']],
            'basis': [str(n) for n in estimates.get('basis', basis.PAPER_BASIS)],
            'inertia_ratio': float(estimates['inertia_ratio']),
            'inertia': float(estimates['inertia']), 'j_nom': float(estimates['j_nom'])}
    if math.isfinite(t):
        data['t'] = float(t)
    directory = os.path.dirname(os.path.abspath(path))
    os.makedirs(directory, exist_ok=True)
    tmp = path + '.tmp'
    with open(tmp, 'w', encoding='utf-8') as fh:
        fh.write('# Adaptive controller estimates (beta in N*m per unit of its basis function, named in basis; '
                 'inertia in kg*m^2); load with estimates_file\n')
        yaml.safe_dump(data, fh, sort_keys=False)
    os.replace(tmp, path)


def load_estimates_yaml(path: str) -> dict[str, Any]:
    """Read an estimates file written by :func:`save_estimates_yaml`; ConfigError('estimates_file') if bad."""
    import yaml
    try:
        with open(path, encoding='utf-8') as fh:
            data = yaml.safe_load(fh)
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError('estimates_file', f'cannot read {path!r}: {exc}') from None
    if not isinstance(data, dict):
        raise ConfigError('estimates_file', f'{path!r} is not a mapping with beta and inertia_ratio')
    return data
