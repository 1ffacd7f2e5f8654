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
from typing import Any, Optional, Sequence

import numpy as np

from wdm_core import adaptation, basis, model, servo_comp
from wdm_core.basis import PAPER_BASIS
from wdm_core.errors import ConfigError
from wdm_core.estimator import DEFAULT_CUTOFF_HZ, DEFAULT_PERIOD, Estimator
from wdm_core.input_guard import GUARD_PARAM_DEFAULTS
from wdm_core.params import PlantParams
from wdm_core.trajectory import Trajectory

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


# ----------------------------------------------------------------------------- configuration
@dataclass(frozen=True)
class ControllerConfig:
    """Controller settings (SI units; gains as the paper's numbers, read as documented in docs/controller.md)."""

    kp: float = 180.0                      # 1/s^2 (error dynamics; times J_bar in 'inertia_scaled')
    kd: float = 8.0                        # 1/s
    ke: float = 8.0                        # 1/s
    g1: float = 0.08                       # beta rate per (F * e1_a), N*m/s per adaptation-unit
    g2: float = 0.0                        # inertia-ratio rate per (theta_ddot e1_a / J_bar)
    deadband: float = math.radians(1.4)    # rad; no update while |e| < deadband
    period: float = DEFAULT_PERIOD         # s
    cutoff_hz: float = DEFAULT_CUTOFF_HZ   # Hz, estimator filters
    j_nom: float = 0.0                     # kg*m^2; 0 = known_terms.inertia (Table 2: 0.109)
    pd_form: str = 'inertia_scaled'        # 'inertia_scaled' (Eq. 3) | 'literal'
    adaptation_units: str = 'deg'          # 'deg' | 'rad': units of e1 in the update laws (reading (b))
    update_sign: str = 'lyapunov'          # 'lyapunov' | 'paper' (the printed signs)
    saturation_policy: str = 'skip'        # 'skip': no update on a clipped step | 'update'
    inertia_regressor: str = 'measured'    # 'measured': theta_ddot estimate (paper) | 'desired': theta_d_ddot
    phi_min: float = math.radians(-45.0)   # rad, servo travel
    phi_max: float = math.radians(45.0)    # rad
    adapt: bool = True
    basis: tuple[str, ...] = PAPER_BASIS                # names of the basis functions (wdm_core.basis)
    beta_initial: tuple[float, ...] = (0.0,) * len(PAPER_BASIS)   # N*m per unit of F_i, one per function
    gain_weights: tuple[float, ...] = (1.0,) * len(PAPER_BASIS)   # per-basis multipliers of g1
    inertia_ratio0: float = 1.0
    projection: bool = False
    inertia_ratio_min: float = 0.3
    inertia_ratio_max: float = 3.0
    beta_bound: float = 5.0                # N*m, |beta_i| <= beta_bound when projection is on
    adaptation_law: str = 'gradient'       # 'gradient' (the paper's, above) | 'prediction_error' (wdm_core.adaptation)
    pe: Optional[adaptation.PredictionErrorSettings] = None   # settings of 'prediction_error'
    servo_compensation: bool = False       # wdm_core.servo_comp: command for where the servo will be
    comp_servo_time_constant: float = 0.02             # s, the servo model of the compensation
    comp_servo_rate: float = math.radians(400.0)       # rad/s

    def validate(self) -> None:
        """Raise ConfigError naming the first invalid field (including the SPR condition)."""
        for name in ('kp', 'kd', 'ke', 'g1', 'g2', 'deadband', 'period', 'cutoff_hz', 'j_nom', 'phi_min',
                     'phi_max', 'inertia_ratio0', 'inertia_ratio_min', 'inertia_ratio_max', 'beta_bound'):
            if not math.isfinite(getattr(self, name)):
                raise ConfigError(name, f'must be finite, got {getattr(self, name)!r}')
        for name in ('g1', 'g2', 'deadband', 'j_nom'):
            if getattr(self, name) < 0.0:
                raise ConfigError(name, f'must be >= 0, got {getattr(self, name)}')
        if self.period <= 0.0:
            raise ConfigError('period', f'must be > 0 s, got {self.period}')
        if self.pd_form not in ('inertia_scaled', 'literal'):
            raise ConfigError('pd_form', f"must be 'inertia_scaled' or 'literal', got {self.pd_form!r}")
        if self.adaptation_units not in ('rad', 'deg'):
            raise ConfigError('adaptation_units', f"must be 'rad' or 'deg', got {self.adaptation_units!r}")
        if self.update_sign not in ('lyapunov', 'paper'):
            raise ConfigError('update_sign', f"must be 'lyapunov' or 'paper', got {self.update_sign!r}")
        if self.inertia_regressor not in ('measured', 'desired'):
            raise ConfigError('inertia_regressor', f"must be 'measured' or 'desired', got {self.inertia_regressor!r}")
        if self.saturation_policy not in ('skip', 'update'):
            raise ConfigError('saturation_policy', f"must be 'skip' or 'update', got {self.saturation_policy!r}")
        if not self.phi_min < self.phi_max:
            raise ConfigError('phi_max', f'must exceed phi_min ({self.phi_min} rad), got {self.phi_max}')
        names = basis.check_basis(self.basis)
        per = f'{len(names)} (one per basis function: {", ".join(names)})'
        if len(self.beta_initial) != len(names) or not all(math.isfinite(b) and abs(b) <= BETA_LIMIT
                                                           for b in self.beta_initial):
            raise ConfigError('beta_initial', f'must be {per} finite numbers (N*m) within +-{BETA_LIMIT:g}, '
                              f'got {list(self.beta_initial)!r}')
        if len(self.gain_weights) != len(names) or not all(math.isfinite(w) and w > 0 for w in self.gain_weights):
            raise ConfigError('gain_weights', f'must be {per} positive numbers, got {list(self.gain_weights)!r}')
        if self.pe is not None:
            for name in ('beta_min', 'beta_max'):
                if len(getattr(self.pe, name)) != len(names):
                    raise ConfigError('pe_' + name,
                                      f'must be {per} numbers (N*m), got {list(getattr(self.pe, name))!r}')
        if self.inertia_ratio0 <= 0.0:
            raise ConfigError('inertia_ratio0', f'must be > 0, got {self.inertia_ratio0}')
        if not 0.0 < self.inertia_ratio_min < self.inertia_ratio_max:
            raise ConfigError('inertia_ratio_min', 'need 0 < inertia_ratio_min < inertia_ratio_max')
        if self.beta_bound <= 0.0:
            raise ConfigError('beta_bound', f'must be > 0 N*m, got {self.beta_bound}')
        adaptation.check_law(self.adaptation_law)
        if not (math.isfinite(self.comp_servo_time_constant) and self.comp_servo_time_constant > 0.0):
            raise ConfigError('comp_servo_time_constant_s', f'must be > 0 s, got {self.comp_servo_time_constant!r}')
        if not (math.isfinite(self.comp_servo_rate) and self.comp_servo_rate > 0.0):
            raise ConfigError('comp_servo_rate_deg_s', f'must be > 0 deg/s, got {self.comp_servo_rate!r}')
        if self.adaptation_law == 'prediction_error':
            if self.pe is None:
                raise ConfigError('adaptation_law', "'prediction_error' needs its pe_* settings")
            self.pe.validate()
        kp, kd = self.kp, self.kd
        if self.pd_form == 'literal':
            # Error dynamics J s^2 + kd s + kp: the SPR test applies to kd/J, kp/J.
            j = self.j_nom if self.j_nom > 0.0 else 1.0
            kp, kd = kp / j, kd / j
        require_spr(kp, kd, self.ke)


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

    def __init__(self, config: ControllerConfig, known_terms: PlantParams,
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
            self.servo_model = servo_comp.ServoModel([config.comp_servo_time_constant], [config.comp_servo_rate],
                                                     [config.phi_min], [config.phi_max], config.period)
        self._last_t = math.nan
        self.start_note = ''   # how the estimates started (ControllerSettings.make_controller)
        if config.adaptation_law == 'prediction_error':
            if config.pe is None:
                raise ConfigError('adaptation_law', "'prediction_error' needs its pe_* settings (ControllerConfig.pe)")
            self.law = adaptation.PredictionErrorLaw(config.pe, [self.beta], [self.inertia_ratio], self.j_nom)
            self._sync_from_law()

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


def check_estimates(config: ControllerConfig, beta: list[float], ratio: float, source: str = 'estimates') -> None:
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


def with_overrides(config: ControllerConfig, **changes: Any) -> ControllerConfig:
    """A copy of config with fields changed (SI units)."""
    return replace(config, **changes)



# ----------------------------------------------------------------------------- settings from parameters
#: Defaults of the controller node's parameters (ROS names; ``_deg`` keys in degrees).  The node declares
#: exactly these (wdm_controller.params) and the batch runner reads the same YAML files through
#: :func:`settings_from_params`, so both run the same configuration.
PARAM_DEFAULTS: dict[str, Any] = {
    'trigger': 'timer',
    'timing_mode': 'executor',   # node only (wdm_controller.deadline_loop); the batch runner ignores it
    'thread_priority': 0,        # node only: SCHED_FIFO priority of the timing_mode 'thread' loop (0 = off)
    'ready_wait_for': '',        # node only: lockstep, the first step waits for these nodes' handshake
    'rate_hz': 61.03,
    'known_terms': 'table2',
    'trajectory': 'baseline',
    'kp': 180.0,
    'kd': 8.0,
    'ke': 8.0,
    'g1': 0.08,
    'g2': 0.0,
    'deadband_deg': 1.4,
    'cutoff_hz': DEFAULT_CUTOFF_HZ,
    'j_nom': 0.0,
    'pd_form': 'inertia_scaled',
    'adaptation_units': 'deg',
    'update_sign': 'lyapunov',
    'saturation_policy': 'skip',
    'inertia_regressor': 'measured',
    'phi_min_deg': -45.0,
    'phi_max_deg': 45.0,
    'adapt': True,
    'basis': list(basis.PAPER_BASIS),
    'beta_initial': None,    # None = per_basis_defaults: 0 for each basis function (cold start)
    'gain_weights': None,    # None = per_basis_defaults: 1 for each basis function
    'inertia_ratio0': 1.0,
    'projection': False,
    'inertia_ratio_min': 0.3,
    'inertia_ratio_max': 3.0,
    'beta_bound': 5.0,
    'estimates_file': '',
    'safe_phi_deg': 0.0,
    'stale_periods': 3.0,
    **adaptation.PARAM_DEFAULTS,
    **servo_comp.PARAM_DEFAULTS,
    'estimates_file_required': False,   # a missing/unreadable estimates_file: False = warn, cold start; True = refuse
    **GUARD_PARAM_DEFAULTS,             # node only: input guard and fault/resume protocol (wdm_core.input_guard)
}


@dataclass(frozen=True)
class ControllerSettings:
    """Everything the controller node needs, in SI units (built by :func:`settings_from_params`)."""

    config: ControllerConfig
    known_terms: str          # name or path of the known-terms file (Table 2)
    trajectory: str           # preset name
    trigger: str              # 'timer' | 'sample'
    rate_hz: float            # Hz
    estimates_file: str       # '' = none; warm start from it when it exists
    safe_phi: float           # rad, held while the encoder is stale
    stale_periods: float      # periods after which a sample counts as stale
    estimates_file_required: bool = False   # missing/unreadable estimates_file refuses start-up

    def make_controller(self) -> AdaptiveController:
        """A fresh AdaptiveController (known terms loaded, trajectory preset built, warm start applied)."""
        from wdm_core.params import load_plant_params
        try:
            known = load_plant_params(self.known_terms)
        except ConfigError as exc:
            raise ConfigError('known_terms', f'{self.known_terms!r}: {exc.message}') from None
        controller = AdaptiveController(self.config, known, Trajectory.preset(self.trajectory))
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


def settings_from_params(values: dict[str, Any]) -> ControllerSettings:
    """Convert parameter values (ROS names, degrees in ``_deg`` keys) to validated settings.

    Missing keys take :data:`PARAM_DEFAULTS` (the per-basis ones, None, :func:`per_basis_defaults` for
    the chosen basis); unknown or renamed (:data:`RENAMED_PARAMS`) keys raise ConfigError.
    """
    renamed = sorted(set(values) & set(RENAMED_PARAMS))
    if renamed:
        raise ConfigError(renamed[0], RENAMED_PARAMS[renamed[0]])
    unknown = sorted(set(values) - set(PARAM_DEFAULTS) - {'use_sim_time'})
    if unknown:
        raise ConfigError(unknown[0], f'unknown parameter; known: {sorted(PARAM_DEFAULTS)}')
    v = {**PARAM_DEFAULTS, **{k: val for k, val in values.items() if k != 'use_sim_time'}}
    names = basis.check_basis(v['basis'])
    v.update({k: d for k, d in per_basis_defaults(names).items() if v.get(k) is None})
    if v['trigger'] not in ('timer', 'sample'):
        raise ConfigError('trigger', f"must be 'timer' or 'sample', got {v['trigger']!r}")
    for name in ('rate_hz', 'stale_periods'):
        if not (isinstance(v[name], (int, float)) and math.isfinite(v[name]) and v[name] > 0):
            raise ConfigError(name, f'must be a positive number, got {v[name]!r}')
    if not math.isfinite(v['safe_phi_deg']):
        raise ConfigError('safe_phi_deg', 'must be finite')
    try:
        beta_initial = tuple(float(b) for b in v['beta_initial'])
    except (TypeError, ValueError):
        raise ConfigError('beta_initial', f"must be {len(names)} numbers (N*m), one per basis function "
                          f"({', '.join(names)}), got {v['beta_initial']!r}") from None
    try:
        gain_weights = tuple(float(w) for w in v['gain_weights'])
    except (TypeError, ValueError):
        raise ConfigError('gain_weights', f"must be {len(names)} numbers, one per basis function "
                          f"({', '.join(names)}), got {v['gain_weights']!r}") from None
    law = adaptation.check_law(v['adaptation_law'])
    pe = adaptation.settings_from_params(v, 1.0 / float(v['rate_hz']), names)
    try:
        config = ControllerConfig(
            kp=float(v['kp']), kd=float(v['kd']), ke=float(v['ke']), g1=float(v['g1']), g2=float(v['g2']),
            deadband=math.radians(float(v['deadband_deg'])), period=1.0 / float(v['rate_hz']),
            cutoff_hz=float(v['cutoff_hz']), j_nom=float(v['j_nom']), pd_form=str(v['pd_form']),
            adaptation_units=str(v['adaptation_units']), update_sign=str(v['update_sign']),
            saturation_policy=str(v['saturation_policy']), inertia_regressor=str(v['inertia_regressor']),
            phi_min=math.radians(float(v['phi_min_deg'])), phi_max=math.radians(float(v['phi_max_deg'])),
            adapt=bool(v['adapt']), basis=names, beta_initial=beta_initial, gain_weights=gain_weights,
            inertia_ratio0=float(v['inertia_ratio0']), projection=bool(v['projection']),
            inertia_ratio_min=float(v['inertia_ratio_min']), inertia_ratio_max=float(v['inertia_ratio_max']),
            beta_bound=float(v['beta_bound']), adaptation_law=law, pe=pe,
            servo_compensation=bool(v['servo_compensation']),
            comp_servo_time_constant=float(v['comp_servo_time_constant_s']),
            comp_servo_rate=math.radians(float(v['comp_servo_rate_deg_s'])))
    except (TypeError, ValueError) as exc:
        raise ConfigError('parameters', f'a value has the wrong type: {exc}') from None
    try:
        config.validate()
    except ConfigError as exc:
        # name the ROS parameter, not the dataclass field
        ros_name = {'deadband': 'deadband_deg', 'phi_min': 'phi_min_deg', 'phi_max': 'phi_max_deg',
                    'period': 'rate_hz'}.get(exc.param, exc.param)
        raise ConfigError(ros_name, exc.message) from None
    if not float(v['phi_min_deg']) <= float(v['safe_phi_deg']) <= float(v['phi_max_deg']):
        raise ConfigError('safe_phi_deg', f"{v['safe_phi_deg']:g} deg lies outside the travel [phi_min_deg, "
                          f"phi_max_deg] = [{v['phi_min_deg']:g}, {v['phi_max_deg']:g}] deg; choose a value inside")
    Estimator(config.period, config.cutoff_hz)  # cutoff vs Nyquist
    Trajectory.preset(str(v['trajectory']))  # an unknown preset raises ConfigError('trajectory', ...)
    return ControllerSettings(config=config, known_terms=str(v['known_terms']), trajectory=str(v['trajectory']),
                              trigger=str(v['trigger']), rate_hz=float(v['rate_hz']),
                              estimates_file=str(v['estimates_file']),
                              safe_phi=math.radians(float(v['safe_phi_deg'])),
                              stale_periods=float(v['stale_periods']),
                              estimates_file_required=bool(v['estimates_file_required']))


def per_basis_defaults(names: Sequence[str]) -> dict[str, list[float]]:
    """Defaults of the parameters with one value per basis function (names from wdm_core.basis): beta_initial
    0 (N*m per unit of F_i), gain_weights 1, the prediction-error box pe_beta_min/max -/+ each function's
    ``pe_bound`` (N*m per unit of F_i)."""
    rows = [basis.BASIS_FUNCTIONS[n] for n in basis.check_basis(names)]
    return {'beta_initial': [0.0] * len(rows), 'gain_weights': [1.0] * len(rows),
            'pe_beta_min': [-r.pe_bound for r in rows], 'pe_beta_max': [r.pe_bound for r in rows]}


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
