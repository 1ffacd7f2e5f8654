"""Adaptation laws beyond the paper's: a prediction-error law (recursive least squares on the filtered
plant equation), batched over cases with numpy (one case in the controller, many in wdm_experiments.robustness).

The controller's model of the plant (the paper's modified state equation, SI units):

    J_bar theta_ddot = xi + M_a1k(theta, theta_dot) + M_gk(theta) + beta . F(theta, theta_dot),
    J_bar = Lambda J_nom

is linear in the unknowns p = [beta_1..beta_n (one per basis function of wdm_core.basis), Lambda (-)]:

    y := xi + M_a1k + M_gk = [-F, J_nom theta_ddot] . p

Both sides are passed through H(s) = lambda^2/(s + lambda)^2 (``filter_lambda``, rad/s).  The filtered
acceleration H[s^2 theta] = lambda^2 (theta - 2 lambda w2 - lambda^2 w1), with w1 = theta/(s+lambda)^2 and
w2 = s w1 the filter's own states, needs no differentiation of the encoder angle.  The filter is
discretized exactly, per channel, for the way each input behaves between samples: xi is held over the
sample period T (zero-order hold, as the servo receives it); theta, M_a1k + M_gk and F are continuous
signals, taken as linear between their samples (first-order hold; a zero-order hold here would delay
them by T/2 and bias the filtered acceleration by about lambda^2 T/2 theta_dot).  At step k the filter
is advanced to t_k with xi_(k-1) and the samples k-1 and k, so the regression pairs theta_k with the
xi held before it.

Estimator (per case): the prediction error eps = y_f - phi . p, phi = [-F_f, J_nom a_f], and

    K = P phi / (m2 + phi' P phi),  p <- p + K eps,  P <- (P - K phi' P) / mu,
    mu = 1 - T r (1 - tr(P)/trace_max)_+    (bounded-trace forgetting, r = ``forgetting`` 1/s)

P0 = diag(p0 (N m)^2 for each beta_i, p0_inertia_ratio for Lambda): Lambda starts with a smaller covariance, so
that in the first, unexcited seconds of a cold start (the maneuver's hold) it cannot jump on the little the
filtered acceleration shows.  m2 (``noise``, (N m)^2) weights the samples; with r = 0 this is exactly recursive
least squares (``rls_update`` on a static regression converges to the least-squares solution: tested).  After each
update p is projected onto the box beta_min <= beta <= beta_max, Lambda_min <= Lambda <= Lambda_max
(clipping; the box is convex, and clipping is the Euclidean projection onto it).

Units: theta rad, theta_dot rad/s, moments N m, xi N m, inertia kg m^2, lambda rad/s, forgetting 1/s.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from wdm_core import basis
from wdm_core.errors import ConfigError
from wdm_core.schema import Param

ADAPTATION_LAWS = ('gradient', 'prediction_error')

#: The prediction-error law's node parameters (ROS names, SI units), part of the controller's schema
#: (wdm_core.control.SCHEMA).
PARAMS: tuple[Param, ...] = (
    Param('adaptation_law', 'gradient', "'gradient': the paper's tracking-error law (g1, g2, deadband); "
          "'prediction_error': recursive least squares on the filtered plant equation (pe_* parameters, "
          'docs/controller.md)', choices=ADAPTATION_LAWS),
    Param('pe_filter_lambda', 5.0, 'prediction_error: pole of the filter lambda^2/(s+lambda)^2 applied to both '
          'sides of the plant equation', unit='rad/s', min=0.1, max=100.0),
    Param('pe_forgetting', 0.03, 'prediction_error: forgetting rate r (0 = none); scaled by '
          '(1 - tr(P)/pe_trace_max)', unit='1/s', min=0.0, max=10.0),
    Param('pe_trace_max', 100.0, 'prediction_error: covariance trace bound of the forgetting, (N m)^2 and 1 mixed '
          '(P0 has trace m pe_p0 + pe_p0_inertia_ratio, m basis functions)', min=1e-6, max=1e9),
    Param('pe_p0', 20.0, 'prediction_error: initial covariance of each beta_i, P0 = diag(pe_p0 for each basis '
          'function, pe_p0_inertia_ratio)', unit='(N*m)^2', min=1e-9, max=1e9),
    Param('pe_p0_inertia_ratio', 0.5, 'prediction_error: initial covariance of Lambda (the last diagonal entry of '
          'P0); small: Lambda moves slowly in the unexcited first seconds', min=1e-9, max=1e9),
    Param('pe_noise', 1.0, "prediction_error: sample weight m2 in K = P phi/(m2 + phi'P phi)", unit='(N*m)^2',
          min=1e-9, max=1e9),
    Param('pe_inertia_ratio_min', 0.5, 'prediction_error: projection, lower bound of Lambda', min=1e-3, max=100.0),
    Param('pe_inertia_ratio_max', 2.0, 'prediction_error: projection, upper bound of Lambda', min=1e-3, max=100.0),
    Param('pe_beta_min', None, 'prediction_error: projection, lower bounds of beta, one per basis function, N*m per '
          'unit of F_i (unset = -pe_bound of each function in wdm_core/basis.py)', unit='N*m', kind='float[]'),
    Param('pe_beta_max', None, 'prediction_error: projection, upper bounds of beta, one per basis function (unset = '
          '+pe_bound of each)', unit='N*m', kind='float[]'),
    Param('pe_rms_time_s', 5.0, 'prediction_error: time constant of the running RMS of the prediction error '
          '(published as an excitation/fit measure)', unit='s', min=0.01, max=1e4),
)
#: ``{name: default}`` of :data:`PARAMS` (a view, not a second declaration).
PARAM_DEFAULTS: dict[str, Any] = {p.name: p.default for p in PARAMS}


@dataclass(frozen=True)
class PredictionErrorSettings:
    """Settings of :class:`PredictionErrorLaw` (SI; see the module docstring).

    No field has a default here: the defaults are those of :data:`PARAMS`, and :func:`settings_from_params`
    is the one way from parameter values (unset ones taking those defaults) to this class.
    """

    period: float                      # s, T
    filter_lambda: float               # rad/s, pe_filter_lambda
    forgetting: float                  # 1/s, pe_forgetting
    trace_max: float                   # pe_trace_max
    p0: float                          # (N m)^2, beta block of P0, pe_p0
    p0_inertia_ratio: float            # 1, Lambda entry of P0, pe_p0_inertia_ratio
    noise: float                       # (N m)^2, pe_noise
    inertia_ratio_min: float           # 1, pe_inertia_ratio_min
    inertia_ratio_max: float           # 1, pe_inertia_ratio_max
    beta_min: tuple[float, ...]        # N m per unit of F_i, one per basis function, pe_beta_min
    beta_max: tuple[float, ...]        # N m per unit of F_i, pe_beta_max
    rms_time: float                    # s, pe_rms_time_s

    def validate(self) -> PredictionErrorSettings:
        """Raise ConfigError naming the ROS parameter of the first bad field; return self."""
        for name in ('period', 'filter_lambda', 'trace_max', 'p0', 'p0_inertia_ratio', 'noise', 'rms_time'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ConfigError(_ros(name), f'must be a finite number > 0, got {value!r}')
        if not (math.isfinite(self.forgetting) and self.forgetting >= 0.0):
            raise ConfigError('pe_forgetting', f'must be >= 0 1/s, got {self.forgetting!r}')
        if self.forgetting * self.period >= 0.5:
            raise ConfigError('pe_forgetting', f'r T = {self.forgetting * self.period:g} must stay below 0.5')
        if not (math.isfinite(self.inertia_ratio_min) and math.isfinite(self.inertia_ratio_max)
                and 0.0 < self.inertia_ratio_min < self.inertia_ratio_max):
            raise ConfigError('pe_inertia_ratio_min', 'need 0 < pe_inertia_ratio_min < pe_inertia_ratio_max')
        for name in ('beta_min', 'beta_max'):
            value = getattr(self, name)
            if len(value) != len(self.beta_min) or not value or not all(math.isfinite(b) for b in value):
                raise ConfigError(_ros(name), f'must be finite numbers (N m), one per basis function, as many '
                                  f'as pe_beta_min, got {value!r}')
        if not all(lo < hi for lo, hi in zip(self.beta_min, self.beta_max)):
            raise ConfigError('pe_beta_min',
                              f'each bound must be below pe_beta_max, got {self.beta_min} / {self.beta_max}')
        return self

    @property
    def p0_diag(self) -> np.ndarray:
        """Diagonal of P0: pe_p0 ((N m)^2) for each beta_i (one per basis function), pe_p0_inertia_ratio for Lambda."""
        return np.array([self.p0] * len(self.beta_min) + [self.p0_inertia_ratio])

    @property
    def lower(self) -> np.ndarray:
        """Lower corner of the parameter box [beta_min, Lambda_min]."""
        return np.array([*self.beta_min, self.inertia_ratio_min])

    @property
    def upper(self) -> np.ndarray:
        """Upper corner of the parameter box [beta_max, Lambda_max]."""
        return np.array([*self.beta_max, self.inertia_ratio_max])


def _ros(field: str) -> str:
    return {'period': 'rate_hz', 'rms_time': 'pe_rms_time_s'}.get(field, 'pe_' + field)


def default_box(names: Sequence[str]) -> dict[str, list[float]]:
    """The projection box where pe_beta_min / pe_beta_max are unset: -/+ each basis function's ``pe_bound``
    (wdm_core.basis; N*m per unit of F_i), one entry per function of ``names``."""
    bounds = [basis.BASIS_FUNCTIONS[n].pe_bound for n in basis.check_basis(names)]
    return {'pe_beta_min': [-b for b in bounds], 'pe_beta_max': list(bounds)}


def settings_from_params(values: Mapping[str, Any], period: float,
                         names: Sequence[str] = basis.PAPER_BASIS) -> PredictionErrorSettings:
    """PredictionErrorSettings from parameter values (ROS names of :data:`PARAMS`, SI units; a name left out or
    None takes the default of :data:`PARAMS`, the box :func:`default_box` of ``names``); ``period`` in s.
    Raises ConfigError naming the parameter of the first bad value."""
    v = {**PARAM_DEFAULTS, **{k: x for k, x in values.items() if x is not None}}
    for key, default in default_box(names).items():
        if v[key] is None:
            v[key] = default
        if not isinstance(v[key], (list, tuple)) or len(v[key]) != len(default):
            raise ConfigError(key, f'must be {len(default)} numbers (N m), one per basis function '
                              f'({", ".join(names)}), got {v[key]!r}')
    try:
        s = PredictionErrorSettings(
            period=float(period), filter_lambda=float(v['pe_filter_lambda']), forgetting=float(v['pe_forgetting']),
            trace_max=float(v['pe_trace_max']), p0=float(v['pe_p0']),
            p0_inertia_ratio=float(v['pe_p0_inertia_ratio']), noise=float(v['pe_noise']),
            inertia_ratio_min=float(v['pe_inertia_ratio_min']), inertia_ratio_max=float(v['pe_inertia_ratio_max']),
            beta_min=tuple(float(b) for b in v['pe_beta_min']), beta_max=tuple(float(b) for b in v['pe_beta_max']),
            rms_time=float(v['pe_rms_time_s']))
    except (TypeError, ValueError) as exc:
        raise ConfigError('pe_beta_min', f'a prediction_error parameter has the wrong type: {exc}') from None
    return s.validate()


def check_law(name: Any) -> str:
    """The adaptation law's name, or ConfigError('adaptation_law')."""
    if name not in ADAPTATION_LAWS:
        raise ConfigError('adaptation_law', f'must be one of {list(ADAPTATION_LAWS)}, got {name!r}')
    return str(name)


# ----------------------------------------------------------------------------- pure building blocks
def filter_matrices(filter_lambda: float, period: float) -> tuple[np.ndarray, np.ndarray]:
    """(Ad (2x2), Bd (2,)): zero-order-hold discretization of 1/(s + lambda)^2, states [w1, w2 = w1'].

    filter_lambda in rad/s, period in s.  Closed form of expm([[0, 1], [-l^2, -2 l]] T).
    """
    lam, t = float(filter_lambda), float(period)
    e = math.exp(-lam * t)
    ad = np.array([[e * (1.0 + lam * t), e * t],
                   [-lam * lam * t * e, e * (1.0 - lam * t)]])
    # Bd = integral_0^T expm(A s) ds [0, 1]'
    b1 = (1.0 - e * (1.0 + lam * t)) / (lam * lam)
    b2 = t * e
    return ad, np.array([b1, b2])


def foh_matrices(filter_lambda: float, period: float) -> tuple[np.ndarray, np.ndarray]:
    """(G0 (2,), G1 (2,)): first-order-hold input matrices of 1/(s + lambda)^2 over one period T (s).

    For an input rising linearly from u0 to u1 over [0, T]: x(T) = Ad x(0) + G0 u0 + G1 u1 (G0 + G1 = Bd).
    """
    from scipy.linalg import expm
    lam, t = float(filter_lambda), float(period)
    aug = np.zeros((4, 4))
    aug[:2, :2] = [[0.0, 1.0], [-lam * lam, -2.0 * lam]]
    aug[1, 2] = 1.0          # input u
    aug[2, 3] = 1.0          # u' = (u1 - u0)/T, constant
    big = expm(aug * t)
    phi1, phi2 = big[:2, 2], big[:2, 3]
    return phi1 - phi2 / t, phi2 / t


def rls_update(p: np.ndarray, cov: np.ndarray, phi: np.ndarray, y: np.ndarray, noise: float,
               mu: np.ndarray | float = 1.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One recursive-least-squares step for each case: (p, P, eps) after the sample (phi, y).

    p (n, m) estimates, cov (n, m, m) covariances P, phi (n, m) regressors, y (n,) measurements,
    noise m2 > 0 the sample weight, mu (n,) or scalar in (0, 1] the forgetting factor (1 = none).
    Returns the new p, the new P (symmetrized) and the a-priori prediction error eps = y - phi . p (n,).
    """
    p_phi = np.einsum('nij,nj->ni', cov, phi)
    den = noise + np.einsum('ni,ni->n', phi, p_phi)
    gain = p_phi / den[:, None]
    eps = y - np.einsum('ni,ni->n', phi, p)
    p_new = p + gain * eps[:, None]
    cov_new = cov - gain[:, :, None] * p_phi[:, None, :]
    cov_new = 0.5 * (cov_new + np.swapaxes(cov_new, 1, 2))
    mu_arr = np.asarray(mu, dtype=float)
    cov_new = cov_new / (mu_arr[:, None, None] if mu_arr.ndim else mu_arr)
    return p_new, cov_new, eps


def project_box(p: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Euclidean projection of each row of p (n, m) onto the box lower <= p <= upper (m,)."""
    out: np.ndarray = np.minimum(np.maximum(p, lower), upper)
    return out


def forgetting_factor(cov: np.ndarray, rate: float, period: float, trace_max: float) -> np.ndarray:
    """mu (n,) = 1 - T r (1 - tr(P)/trace_max)_+ : forgetting only while the trace is below its bound."""
    tr = np.einsum('nii->n', cov)
    mu: np.ndarray = 1.0 - period * rate * np.clip(1.0 - tr / trace_max, 0.0, 1.0)
    return mu


# ----------------------------------------------------------------------------- the law
class PredictionErrorLaw:
    """The prediction-error law for n cases at once (n = 1 in the controller).

    ``beta0`` (n, m) (one column per basis function, N m per unit of F_i; m = the settings' box) and
    ``ratio0`` (n,) the initial estimates; ``j_nom`` (n,) or scalar kg m^2.
    Call :meth:`step` once per control step, after the command of that step is known.
    """

    def __init__(self, settings: PredictionErrorSettings, beta0: ArrayLike, ratio0: ArrayLike,
                 j_nom: ArrayLike) -> None:
        self.s = settings.validate()
        beta0 = np.atleast_2d(np.asarray(beta0, dtype=float))
        self.n = beta0.shape[0]
        self.j_nom = np.broadcast_to(np.asarray(j_nom, dtype=float), (self.n,)).copy()
        self.ad, self.bd = filter_matrices(settings.filter_lambda, settings.period)
        self.g0, self.g1 = foh_matrices(settings.filter_lambda, settings.period)
        self.lower, self.upper = settings.lower, settings.upper
        self.rms_alpha = 1.0 - math.exp(-settings.period / settings.rms_time)
        self.n_beta = len(settings.beta_min)
        self.n_par = self.n_beta + 1
        self.reset(beta0, np.broadcast_to(np.asarray(ratio0, dtype=float), (self.n,)))
        self.n_ch = self.n_beta + 3
        self.filter_state = np.zeros((self.n, self.n_ch, 2))   # channels: xi, known, F_1..F_m, theta; states w1, w2
        self.u_prev = np.zeros((self.n, self.n_ch))
        self.started = False

    def reset(self, beta: ArrayLike, ratio: ArrayLike) -> None:
        """Estimates to (beta (n, m) N m per unit of F_i, Lambda (n,)), covariance to P0 (the filter keeps its
        states)."""
        p = np.column_stack([np.atleast_2d(beta), np.asarray(ratio, dtype=float)])
        if p.shape[1] != self.n_par:
            raise ConfigError('beta_initial', f'needs {self.n_beta} values (one per basis function), got '
                              f'{p.shape[1] - 1}')
        self.p = project_box(p, self.lower, self.upper)
        self.cov = np.broadcast_to(np.diag(self.s.p0_diag), (self.n, self.n_par, self.n_par)).copy()
        self.eps_ms = np.zeros(self.n)
        self.eps = np.zeros(self.n)

    def restart_filter(self) -> None:
        """Forget the filter's history (after a gap in the samples); the next step re-initializes it."""
        self.started = False

    @property
    def beta(self) -> np.ndarray:
        """(n, m) beta estimates, N m per unit of F_i."""
        return self.p[:, :self.n_beta]

    @property
    def inertia_ratio(self) -> np.ndarray:
        """(n,) Lambda estimates."""
        return self.p[:, self.n_beta]

    def excitation(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(RMS of the prediction error (N m), trace of P, smallest eigenvalue of P), each (n,)."""
        return np.sqrt(self.eps_ms), np.einsum('nii->n', self.cov), np.linalg.eigvalsh(self.cov)[:, 0]

    def step(self, theta: np.ndarray, known: np.ndarray, xi_applied: np.ndarray, f: np.ndarray,
             adapt: np.ndarray | bool = True) -> None:
        """Take step k's signals: theta (n,) rad, known = M_a1k + M_gk (n,) N m, the applied (clipped)
        xi (n,) N m, the basis F (n, m).

        The filter is first advanced from t_(k-1) to t_k (xi_(k-1) held: zero-order hold; theta, known and
        F, continuous signals, interpolated linearly between their samples: first-order hold), then the
        estimates are updated from the filtered equation at t_k where ``adapt``.
        """
        lam = self.s.filter_lambda
        u = np.column_stack([xi_applied, known, f, theta])
        if not self.started:
            # as if every input had been constant forever: w1 = u / lambda^2, w2 = 0 (no start-up transient)
            self.filter_state = np.zeros((self.n, self.n_ch, 2))
            self.filter_state[:, :, 0] = u / (lam * lam)
            self.started = True
            self.u_prev = u
            return
        x = self.filter_state @ self.ad.T
        u0 = self.u_prev
        x[:, 0, :] += u0[:, 0, None] * self.bd                                    # xi: held
        x[:, 1:, :] += u0[:, 1:, None] * self.g0 + u[:, 1:, None] * self.g1       # the rest: linear
        self.filter_state = x
        self.u_prev = u
        l2 = lam * lam
        y_f = l2 * (x[:, 0, 0] + x[:, 1, 0])
        f_f = l2 * x[:, 2:2 + self.n_beta, 0]
        a_f = l2 * (theta - 2.0 * lam * x[:, -1, 1] - l2 * x[:, -1, 0])
        phi = np.column_stack([-f_f, self.j_nom * a_f])
        mu = forgetting_factor(self.cov, self.s.forgetting, self.s.period, self.s.trace_max)
        p_new, cov_new, eps = rls_update(self.p, self.cov, phi, y_f, self.s.noise, mu)
        mask = np.broadcast_to(np.asarray(adapt, dtype=bool), (self.n,))
        self.p = np.where(mask[:, None], project_box(p_new, self.lower, self.upper), self.p)
        self.cov = np.where(mask[:, None, None], cov_new, self.cov)
        self.eps = eps
        self.eps_ms = self.eps_ms + self.rms_alpha * (eps * eps - self.eps_ms)
