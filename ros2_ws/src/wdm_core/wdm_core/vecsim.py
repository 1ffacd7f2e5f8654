"""Many cases of the batch runner's loop at once: packing CaseSpecs for the compiled kernel (wdm_core.vec_kernel).

A case is a plant (validated plant_sim configuration, its model possibly replaced by a robustness variant), the
controller's settings and a law (the controller's adaptation laws, or ``oracle``: it cancels the true plant,
simulation only).  ``simulate`` runs every case through ``vec_kernel.run_case``, the batch runner's loop
(plant.Plant + control.AdaptiveController) on flat floats, compiled with numba when installed; the test
``wdm_experiments/test/test_robustness.py`` checks a case of each law against ``batch.run`` to 1e-9 rad at every step.
Units: SI inside (rad, rad/s, N m, kg m^2, s); the statistics are returned in degrees.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Optional, Sequence

import numpy as np

from wdm_core import adaptation, vec_kernel
from wdm_core.control import ControllerSettings, settings_from_params
from wdm_core.encoder import count_size
from wdm_core.errors import ConfigError
from wdm_core.metrics import run_metrics
from wdm_core.model import PlantModel
from wdm_core.params import load_plant_params
from wdm_core.sim_config import PlantSimConfig, plant_sim_config
from wdm_core.trajectory import PRESETS

#: Laws the vectorized loop knows: the controller's adaptation laws and the oracle.
LAWS = ('gradient', 'prediction_error', 'oracle')


@dataclass
class CaseSpec:
    """One case: the plant (validated config, possibly modified model), the controller's settings, the law."""

    name: str
    plant: PlantSimConfig
    controller: ControllerSettings
    law: str                       # one of LAWS
    servo_compensation: bool = False


def case_from_values(name: str, plant_values: dict[str, Any], controller_values: dict[str, Any],
                     law: Optional[str] = None, plant_model: Optional[PlantModel] = None) -> CaseSpec:
    """A CaseSpec from parameter dicts (ROS names, as batch.run takes them); ``plant_model`` replaces the
    configured model (robustness variants); ``law`` 'oracle' or None (= the controller's adaptation_law)."""
    cfg = plant_sim_config({**plant_values, 'lockstep': True})
    if plant_model is not None:
        cfg = _replace(cfg, plant_model=plant_model)
    settings = settings_from_params(controller_values)
    law = law or settings.config.adaptation_law
    if law not in LAWS:
        raise ConfigError('law', f'must be one of {list(LAWS)}, got {law!r}')
    return CaseSpec(name, cfg, settings, law, settings.config.servo_compensation)


def _replace(cfg: PlantSimConfig, **changes: Any) -> PlantSimConfig:
    from dataclasses import replace
    return replace(cfg, **changes)


@dataclass
class VecResult:
    """Per case (rows) and cycle (columns): RMS and max |e| against the encoder (deg), RMS against the true
    angle (deg), estimates at each cycle's end; ``finite``: the case stayed finite throughout."""

    names: list[str]
    rms_deg: np.ndarray          # (n, cycles)
    max_deg: np.ndarray
    rms_true_deg: np.ndarray
    beta: np.ndarray             # (n, cycles, m) N m per unit of F_i, one column per basis function
    inertia_ratio: np.ndarray    # (n, cycles)
    finite: np.ndarray           # (n,) bool
    period: float                # s, maneuver period
    steps: int
    basis: tuple[str, ...]       # the basis functions' names (wdm_core.basis), one per beta column
    steady_rms_deg: np.ndarray = field(default_factory=lambda: np.zeros(0))   # (n,) wdm_core.metrics
    time_to_steady_s: np.ndarray = field(default_factory=lambda: np.zeros(0))  # (n,) NaN = never
    theta: Optional[np.ndarray] = None   # (steps, n) encoder angle (rad), if kept
    phi: Optional[np.ndarray] = None     # (steps, n) command sent (rad), if kept
    extra: dict[str, Any] = field(default_factory=dict)


def _case_row(case: CaseSpec, seed: int) -> np.ndarray:
    """The kernel's per-case parameter row (vec_kernel index names)."""
    from wdm_core.plant import Plant
    K = vec_kernel  # noqa: N806 (the kernel's index table, used as a namespace of constants)
    pm, cfg, sv = case.plant.plant_model, case.controller.config, case.plant.servo
    m = len(cfg.basis)
    row = np.zeros(K.NC + 2 * m)     # then beta_initial and gain_weights, one per basis function
    p, tm = pm.p, pm.test_model
    if p.stall_enabled or p.arm_normal_cda != 0.0:
        raise ConfigError('plant_params', 'the robustness kernel models linear lift and no arm term only')
    if (cfg.pd_form != 'inertia_scaled' or cfg.update_sign != 'lyapunov' or cfg.adaptation_units != 'deg'
            or cfg.projection or cfg.inertia_regressor != 'measured'):
        raise ConfigError('cases', 'the robustness kernel runs the default pd_form, update_sign, adaptation_units, '
                          'inertia_regressor and no projection only')
    if sv.time_constant <= 0.0:
        raise ConfigError('servo_time_constant_s', 'the robustness kernel needs a servo lag > 0')
    tp = PRESETS[case.controller.trajectory]
    if tp.p1 != 0.0 or tp.p2 != 0.0:
        raise ConfigError('trajectory', 'phases must be 0 in the robustness kernel')
    p0 = Plant(pm, sv, case.plant.counts_per_rev, case.plant.theta0)
    values = {
        K.PSI: p.psi, K.GAMMA: p.gamma, K.MGC: p.mass * p.gravity * p.c, K.ARM: p.arm_length,
        K.QS: p.q_inf * p.wing_area, K.U: p.u_inf, K.LS: p.lift_slope, K.DS: p.damping_scale,
        K.D2: p.drag_coeffs[0], K.D1: p.drag_coeffs[1], K.D0: p.drag_coeffs[2], K.OFFSET: p.angle_offset,
        K.J: p.inertia + tm.added_inertia, K.M_ON: float(tm.area != 0.0 or tm.damping != 0.0), K.M_X: tm.x_cp,
        K.M_QA: p.q_inf * tm.area, K.M_INC: tm.incidence, K.M_KP: tm.cn_linear, K.M_KV: tm.cn_quadratic,
        K.M_DAMP: tm.damping, K.M_MGD: tm.mass * p.gravity * tm.cg_distance, K.M_CG: tm.cg_angle,
        K.TAU: sv.time_constant, K.RATE: sv.rate_limit, K.S_LO: sv.min_angle, K.S_HI: sv.max_angle,
        K.THETA0: p0.theta, K.PHI0: p0.servo.phi, K.TURB_RMS: case.plant.realism.turbulence_rms,
        K.TURB_BW: case.plant.realism.turbulence_bandwidth_hz, K.JITTER: case.plant.realism.encoder_jitter_counts,
        K.KP: cfg.kp, K.KD: cfg.kd, K.KE: cfg.ke, K.G1: cfg.g1, K.G2: cfg.g2, K.DEADBAND: cfg.deadband,
        K.PHI_MIN: cfg.phi_min, K.PHI_MAX: cfg.phi_max, K.ADAPT: float(cfg.adapt),
        K.SKIP_SAT: float(cfg.saturation_policy == 'skip'),
        K.J_NOM: cfg.j_nom if cfg.j_nom > 0.0 else load_plant_params(case.controller.known_terms).inertia,
        K.RATIO0: cfg.inertia_ratio0,
        K.LAW: {'gradient': K.LAW_GRADIENT, 'prediction_error': K.LAW_PE, 'oracle': K.LAW_ORACLE}[case.law],
        K.COMP: float(case.servo_compensation), K.C_TAU: cfg.comp_servo_time_constant, K.C_RATE: cfg.comp_servo_rate,
        K.T_TH0: tp.theta0, K.T_A1: tp.a1, K.T_F1: tp.f1, K.T_A2: tp.a2,
        K.T_F2: tp.f2, K.SEED: float(seed)}
    for i, v in values.items():
        row[i] = v
    row[K.NC:K.NC + m] = cfg.beta_initial
    row[K.NC + m:] = cfg.gain_weights
    return row


def simulate(cases: Sequence[CaseSpec], cycles: float, integration_rate_hz: Optional[float] = None,
             keep_traces: bool = False, seed: int = 0) -> VecResult:
    """Run every case for ``cycles`` maneuvers (the lockstep loop of batch.run) in the compiled kernel.

    All cases must share the step period, the maneuver timing (period, hold, blend), the known terms,
    the estimator and the pe_* settings (they may differ in plant, maneuver, gains, law, compensation).
    integration_rate_hz (Hz): RK4 sub-step rate (None = the cases' configured rate, 1 kHz by default).
    Turbulence and jitter come from numpy's generator seeded per case with seed + its index
    (statistically as in the core Plant, not the same draws).
    """
    K = vec_kernel  # noqa: N806 (the kernel's index table, used as a namespace of constants)
    n = len(cases)
    c0 = cases[0]
    ctl0 = c0.controller
    tp0 = PRESETS[ctl0.trajectory]
    pe0 = ctl0.config.pe
    if pe0 is None:
        raise ConfigError('cases', f'case {c0.name!r} has no pe_* settings (ControllerConfig.pe)')
    for c in cases:
        tp = PRESETS[c.controller.trajectory]
        if (c.plant.step_period != c0.plant.step_period or c.controller.known_terms != ctl0.known_terms
                or (tp.period, tp.hold, tp.blend) != (tp0.period, tp0.hold, tp0.blend)
                or c.controller.config.period != ctl0.config.period
                or c.controller.config.cutoff_hz != ctl0.config.cutoff_hz or c.controller.config.pe != pe0
                or c.plant.counts_per_rev != c0.plant.counts_per_rev
                or c.controller.config.basis != ctl0.config.basis):
            raise ConfigError('cases', f'case {c.name!r} differs in step period, timing, known terms, estimator, '
                              'basis or pe_* settings')
    from wdm_core.estimator import Estimator
    est = Estimator(ctl0.config.period, ctl0.config.cutoff_hz)
    known = load_plant_params(ctl0.known_terms)
    duration = cycles * tp0.period
    kk = np.zeros(K.NK)
    for i, v in {K.K_STEP: c0.plant.step_period, K.K_EST_F: est.f, K.K_EST_T: est.period, K.K_TPER: tp0.period,
                 K.K_HOLD: tp0.hold, K.K_BLEND: tp0.blend, K.K_PSI: known.psi, K.K_GAMMA: known.gamma,
                 K.K_ARM: known.arm_length, K.K_LA: known.lift_slope * known.q_inf * known.wing_area,
                 K.K_QS: known.q_inf * known.wing_area, K.K_U: known.u_inf, K.K_DS: known.damping_scale,
                 K.K_D2: known.drag_coeffs[0], K.K_D1: known.drag_coeffs[1], K.K_D0: known.drag_coeffs[2],
                 K.K_MGC: known.mass * known.gravity * known.c, K.K_CS: count_size(c0.plant.counts_per_rev),
                 K.K_RATE: integration_rate_hz if integration_rate_hz is not None else c0.plant.integration_rate_hz,
                 K.K_DUR: duration, K.K_CTL_T: ctl0.config.period, K.K_LAM: pe0.filter_lambda,
                 K.K_NOISE: pe0.noise, K.K_FORGET: pe0.forgetting, K.K_TRMAX: pe0.trace_max, K.K_P0: pe0.p0,
                 K.K_P0L: pe0.p0_inertia_ratio,
                 K.K_RMS_A: 1.0 - math.exp(-pe0.period / pe0.rms_time)}.items():
        kk[i] = v
    ad, bd = adaptation.filter_matrices(pe0.filter_lambda, pe0.period)
    g0, g1 = adaptation.foh_matrices(pe0.filter_lambda, pe0.period)
    rows = np.array([_case_row(c, seed + i) for i, c in enumerate(cases)])
    n_cyc = int(math.floor(duration / tp0.period + 1e-9)) + 1
    rms, rms_true, mxe = np.zeros((n, n_cyc)), np.zeros((n, n_cyc)), np.zeros((n, n_cyc))
    names = ctl0.config.basis
    beta, ratio = np.zeros((n, n_cyc, len(names))), np.ones((n, n_cyc))
    excit, steps, finite = np.zeros((n, 3)), np.zeros(n, dtype=np.int64), np.zeros(n, dtype=np.bool_)
    n_steps = int(duration / c0.plant.step_period) + 2
    traces = np.zeros((n, n_steps if keep_traces else 0, 2))
    errs = np.full((n, n_steps), np.nan)
    K.run_cases(K.compiled_basis(names), rows, kk, ad, bd, g0, g1, pe0.lower, pe0.upper, rms, rms_true, mxe, beta,
                ratio, excit, steps, finite, traces, errs)
    full = np.array([(cy + 1) * tp0.period <= duration + 1e-9 for cy in range(n_cyc)])
    keep = max(1, int(full.sum()))
    res = VecResult([c.name for c in cases], rms[:, :keep], mxe[:, :keep], rms_true[:, :keep], beta[:, :keep],
                    ratio[:, :keep], finite, tp0.period, int(steps.max()), names)
    # time to steady state: wdm_core.metrics on each case's per-step error, at the kernel's stamps (the batch
    # runner's: the step time rounded to ns) and maneuver cycles
    t_all = np.round(np.arange(n_steps) * c0.plant.step_period * 1e9) * 1e-9
    res.steady_rms_deg, res.time_to_steady_s = np.full(n, np.nan), np.full(n, np.nan)
    for i in range(n):
        t = t_all[:int(steps[i])]
        m = run_metrics(t, errs[i, :t.size], np.floor(t / tp0.period).astype(np.int64), tp0.period)
        res.steady_rms_deg[i] = m.steady_state_rms_deg
        res.time_to_steady_s[i] = np.nan if m.time_to_steady_state_s is None else m.time_to_steady_state_s
    if keep_traces:
        res.theta, res.phi = traces[:, :, 0].T, traces[:, :, 1].T
        res.extra['e'] = errs.T            # (steps, n) tracking error (rad)
    res.extra['excitation'] = excit       # (n, 3): prediction-error RMS (N m), tr P, smallest eigenvalue of P
    return res


def known_terms_inertia(name: str) -> float:
    """J_nom (kg m^2) of a known-terms file."""
    return load_plant_params(name).inertia


