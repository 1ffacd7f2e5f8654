"""The batch runner's loop for one case as a flat scalar kernel, compiled with numba when it is installed.

This is ``wdm_core.batch.run`` (plant.Plant + control.AdaptiveController in lockstep) written on plain
floats and arrays so that numba can compile it: the same formulas, operation for operation, as
model.pitch_acceleration, servo.Servo.stages, plant.Plant.advance, estimator.Estimator.update,
trajectory.Trajectory.evaluate, control.control_law and the update laws (control.AdaptiveController._update,
adaptation.PredictionErrorLaw.step).  Without numba the same code runs as plain Python (about as fast as
batch.run); the test wdm_experiments/test/test_robustness.py checks it against batch.run for each law.
Parameters arrive packed in float arrays (index names below); units SI (rad, rad/s, N m, kg m^2, s).
The basis functions (wdm_core.basis, the table the controller uses) arrive as a tuple of compiled functions
(:func:`compiled_basis`, numba first-class functions, called through their addresses: one compiled kernel
serves every basis of the same length); the per-case row ends with one initial beta and one gain weight
per basis function (indices NC + i and NC + m + i, m functions).
"""
from __future__ import annotations

import math
import warnings
from typing import Any, Sequence

import numpy as np


class _NoWarning(Warning):
    """Stand-in for numba's NumbaExperimentalFeatureWarning where numba is absent (never raised)."""


#: numba's warning that first-class function types (the basis functions' calls) are experimental
FCF_WARNING: type[Warning] = _NoWarning
try:   # optional accelerator; the kernel is plain Python either way
    from numba import njit
    from numba import types as nb_types
    from numba.core.errors import NumbaExperimentalFeatureWarning
    FCF_WARNING = NumbaExperimentalFeatureWarning
    HAVE_NUMBA = True
except ImportError:   # pragma: no cover - exercised where numba is absent
    HAVE_NUMBA = False

    def _plain(*args: Any, **kwargs: Any) -> Any:
        """numba.njit's stand-in: the decorated function unchanged."""
        if args and callable(args[0]):
            return args[0]
        return lambda f: f

    njit = _plain

# per-case parameter indices (array C of shape (n, NC))
(PSI, GAMMA, MGC, ARM, QS, U, LS, DS, D2, D1, D0, OFFSET, J, M_ON, M_X, M_QA, M_INC, M_KP, M_KV, M_DAMP, M_MGD,
 M_CG, TAU, RATE, S_LO, S_HI, THETA0, PHI0, TURB_RMS, TURB_BW, JITTER,
 KP, KD, KE, G1, G2, DEADBAND, PHI_MIN, PHI_MAX, ADAPT, SKIP_SAT, J_NOM, RATIO0,
 LAW, COMP, C_TAU, C_RATE, T_TH0, T_A1, T_F1, T_A2, T_F2, SEED, NC) = range(54)
# then, per basis function i of m: the initial beta_i at NC + i, the gain weight w_i at NC + m + i
# common scalars (array K)
(K_STEP, K_EST_F, K_EST_T, K_TPER, K_HOLD, K_BLEND, K_PSI, K_GAMMA, K_ARM, K_LA, K_QS, K_U, K_DS, K_D2, K_D1, K_D0,
 K_MGC, K_CS, K_RATE, K_DUR, K_CTL_T, K_LAM, K_NOISE, K_FORGET, K_TRMAX, K_P0, K_RMS_A, K_P0L, NK) = range(29)
LAW_GRADIENT, LAW_PE, LAW_ORACLE = 0.0, 1.0, 2.0


@njit(cache=True)
def _accel(c: np.ndarray, th: float, om: float, phi: float, turb: float) -> float:
    """model.pitch_acceleration (+ the turbulence torque as plant.Plant._accel)."""
    acc: float = _moment(c, th, om, phi) / c[J]
    if turb != 0.0:
        acc += turb * (1.0 / c[J])
    return acc


@njit(cache=True)
def _moment(c: np.ndarray, th: float, om: float, phi: float) -> float:
    """model.total_moment (N m)."""
    b = th + c[PSI]
    ai = c[DS] * math.atan2(c[ARM] * math.cos(b) * om, c[U] + c[ARM] * math.sin(b) * om)
    alpha = ai + th + phi
    be = th + c[PSI] + ai
    wing = -c[ARM] * (c[QS] * (c[LS] * alpha) * math.cos(be)
                      + c[QS] * ((c[D2] * alpha + c[D1]) * alpha + c[D0]) * math.sin(be))
    aero = wing - 0.5 * c[ARM] * 0.0
    m_aero = 0.0
    if c[M_ON] != 0.0:
        eps = th + c[M_INC]
        am = eps + math.atan2(-c[M_X] * om * math.cos(eps), c[U] - c[M_X] * om * math.sin(eps))
        s = math.sin(am)
        cn = c[M_KP] * s * math.cos(am) + c[M_KV] * s * abs(s)
        m_aero = c[M_X] * (c[M_QA] * cn) - c[M_DAMP] * om
    m_grav = c[M_MGD] * math.cos(th + c[M_CG])
    total: float = c[MGC] * math.cos(th + c[GAMMA]) + aero + (m_aero + m_grav)
    return total


@njit(cache=True)
def _srate(c: np.ndarray, p: float, target: float) -> float:
    rate: float = min(max((target - p) / c[TAU], -c[RATE]), c[RATE])
    return rate


@njit(cache=True)
def _smooth(x: float) -> tuple[float, float, float]:
    if x <= 0.0:
        return 0.0, 0.0, 0.0
    if x >= 1.0:
        return 1.0, 0.0, 0.0
    x2 = x * x
    x3 = x2 * x
    return x3 * (10.0 - 15.0 * x + 6.0 * x2), 30.0 * x2 * (1.0 - x) ** 2, 60.0 * x * (1.0 - x) * (1.0 - 2.0 * x)


@njit(cache=True)
def _known_split(k: np.ndarray, th: float, om: float) -> tuple[float, float]:
    b = th + k[K_PSI]
    ai = k[K_DS] * math.atan2(k[K_ARM] * math.cos(b) * om, k[K_U] + k[K_ARM] * math.sin(b) * om)
    a0 = th + ai
    beta = th + k[K_PSI] + ai
    cb, sb = math.cos(beta), math.sin(beta)
    l_a = k[K_LA]
    m_a1 = -k[K_ARM] * (l_a * a0 * cb + k[K_QS] * ((k[K_D2] * a0 + k[K_D1]) * a0 + k[K_D0]) * sb)
    m_a2 = -k[K_ARM] * (l_a * cb + k[K_QS] * (2.0 * k[K_D2] * a0 + k[K_D1]) * sb)
    return m_a1, m_a2


@njit(cache=True)
def _true_split(c: np.ndarray, th: float, om: float) -> tuple[float, float]:
    """M_g + M_m + M_a1 (N m) and M_a2 (N m/rad) of the true plant (model.aero_moment_split, no arm term)."""
    b = th + c[PSI]
    ai = c[DS] * math.atan2(c[ARM] * math.cos(b) * om, c[U] + c[ARM] * math.sin(b) * om)
    a0 = th + ai
    beta = th + c[PSI] + ai
    cb, sb = math.cos(beta), math.sin(beta)
    l_a = c[LS] * c[QS]
    m_a1 = -c[ARM] * (l_a * a0 * cb + c[QS] * ((c[D2] * a0 + c[D1]) * a0 + c[D0]) * sb)
    m_a2 = -c[ARM] * (l_a * cb + c[QS] * (2.0 * c[D2] * a0 + c[D1]) * sb)
    m_m = 0.0
    if c[M_ON] != 0.0:
        eps = th + c[M_INC]
        am = eps + math.atan2(-c[M_X] * om * math.cos(eps), c[U] - c[M_X] * om * math.sin(eps))
        s = math.sin(am)
        m_m = c[M_X] * (c[M_QA] * (c[M_KP] * s * math.cos(am) + c[M_KV] * s * abs(s))) - c[M_DAMP] * om
    m_m += c[M_MGD] * math.cos(th + c[M_CG])
    return c[MGC] * math.cos(th + c[GAMMA]) + m_m + m_a1, m_a2


@njit(cache=True)
def run_case(funcs: tuple[Any, ...], c: np.ndarray, k: np.ndarray, ad: np.ndarray, bd: np.ndarray,
             g0: np.ndarray, g1: np.ndarray, lower: np.ndarray, upper: np.ndarray, rms: np.ndarray,
             rms_true: np.ndarray, mxe: np.ndarray, beta_out: np.ndarray, ratio_out: np.ndarray, excit: np.ndarray,
             trace: np.ndarray, err: np.ndarray) -> tuple[int, bool]:
    """Run one case with the basis ``funcs`` (m compiled functions, :func:`compiled_basis`); per-cycle sums into
    rms / rms_true (sums of squares), mxe (max |e|), estimates at the cycle ends into beta_out (cycles, m) and
    ratio_out; excit = [eps RMS, tr P, 1/tr(P^-1) proxy unused]; err[step] = e (rad) of each step while it has
    room (wdm_core.metrics' time to steady state).  Returns (steps, finite)."""
    np.random.seed(int(c[SEED]))
    n_cyc = rms.shape[0]
    # plant state
    th, om, ph = c[THETA0], 0.0, c[PHI0]
    turb = c[TURB_RMS] * np.random.standard_normal() if c[TURB_RMS] > 0.0 else 0.0
    # estimator
    hist = np.zeros(5)
    started = False
    td, tdd = 0.0, 0.0
    nb = len(funcs)          # basis functions
    npar = nb + 1            # prediction-error parameters: beta, Lambda
    nch = nb + 3             # its filter channels: xi, known, F_1..F_m, theta
    beta = np.empty(nb)
    for i in range(nb):
        beta[i] = c[NC + i]
    ratio = c[RATIO0]
    law = c[LAW]
    # prediction-error law state
    p = np.empty(npar)
    for i in range(nb):
        p[i] = c[NC + i]
    p[nb] = c[RATIO0]
    for i in range(npar):
        p[i] = min(max(p[i], lower[i]), upper[i])
    if law == LAW_PE:
        for i in range(nb):
            beta[i] = p[i]
        ratio = p[nb]
    cov = np.eye(npar) * k[K_P0]
    cov[nb, nb] = k[K_P0L]
    xs = np.zeros((nch, 2))
    u_prev = np.zeros(nch)
    u = np.zeros(nch)
    pe_started = False
    eps_ms = 0.0
    # servo model (compensation)
    a_lag = c[C_TAU] / k[K_CTL_T] * (1.0 - math.exp(-k[K_CTL_T] / c[C_TAU]))
    phi_model = 0.0
    model_set = False
    cnt = np.zeros(n_cyc)
    f = np.zeros(nb)
    t_plant = 0.0
    step = 0
    finite = True
    deg = 180.0 / math.pi
    lam = k[K_LAM]
    l2 = lam * lam
    while True:
        # -- sample (plant.Plant.sample)
        ang = th + c[OFFSET]
        if c[JITTER] > 0.0:
            ang = ang + c[JITTER] * k[K_CS] * np.random.standard_normal()
        theta = math.floor(ang / k[K_CS] + 0.5) * k[K_CS]     # encoder.nearest_count, inlined for numba
        ns = round(t_plant * 1e9)
        t = ns * 1e-9
        # -- estimator
        if not started:
            for i in range(5):
                hist[i] = theta
            td, tdd = 0.0, 0.0
            started = True
        else:
            for i in range(4):
                hist[i] = hist[i + 1]
            hist[4] = theta
            td_prev = td
            td = k[K_EST_F] * td_prev + (1.0 - k[K_EST_F]) * (hist[4] - hist[0]) / (4.0 * k[K_EST_T])
            tdd = k[K_EST_F] * tdd + (1.0 - k[K_EST_F]) * (td - td_prev) / k[K_EST_T]
        # -- trajectory
        cyc = max(0, int(math.floor(t / k[K_TPER])))
        s = t - k[K_TPER] * cyc - k[K_HOLD]
        if s <= 0.0:
            thd, thd_d, thd_dd = c[T_TH0], 0.0, 0.0
        else:
            span = k[K_TPER] - k[K_HOLD]
            bl = k[K_BLEND]
            if s < bl:
                w, dw, ddw = _smooth(s / bl)
                dw, ddw = dw / bl, ddw / bl ** 2
            elif s > span - bl:
                w, dw, ddw = _smooth((span - s) / bl)
                dw, ddw = -dw / bl, ddw / bl ** 2
            else:
                w, dw, ddw = 1.0, 0.0, 0.0
            w1 = 2.0 * math.pi * c[T_F1]
            w2 = 2.0 * math.pi * c[T_F2]
            sin1, cos1 = math.sin(w1 * s + 0.0), math.cos(w1 * s + 0.0)
            sin2, cos2 = math.sin(w2 * s + 0.0), math.cos(w2 * s + 0.0)
            a1, a2 = c[T_A1], c[T_A2]
            g = a1 * sin1 + a2 * sin2
            dg = a1 * w1 * cos1 + a2 * w2 * cos2
            ddg = -a1 * w1 * w1 * sin1 - a2 * w2 * w2 * sin2
            thd, thd_d, thd_dd = c[T_TH0] + w * g, dw * g + w * dg, ddw * g + 2.0 * dw * dg + w * ddg
        # -- control law (control.control_law)
        e = thd - theta
        e_dot = thd_d - td
        e1 = e_dot + c[KE] * e
        inertia = ratio * c[J_NOM]
        m_a1k, m_a2 = _known_split(k, theta, td)
        m_gk = k[K_MGC] * math.cos(theta + k[K_GAMMA])
        for i in range(nb):   # basis.evaluate
            f[i] = funcs[i](theta, td, k[K_PSI], k[K_U])
        bf = 0.0
        for i in range(nb):
            bf = bf + beta[i] * f[i]
        v = thd_dd + c[KD] * e_dot + c[KP] * e
        if law == LAW_ORACLE:   # invert the true moment: M(theta, theta_dot, phi) = J v (Newton from the split)
            rest, m_a2 = _true_split(c, theta, td)
            xi = c[J] * v - rest
            ph_o = xi / m_a2
            for _ in range(4):
                r0 = _moment(c, theta, td, ph_o) - c[J] * v
                dm = (_moment(c, theta, td, ph_o + 1e-6) - _moment(c, theta, td, ph_o - 1e-6)) / 2e-6
                ph_o = ph_o - r0 / dm
            xi = ph_o * m_a2
        else:
            xi = inertia * v
            xi -= m_a1k + m_gk + bf
        if abs(m_a2) > 1e-9:
            phi_cmd = xi / m_a2
        else:
            phi_cmd = math.copysign(math.inf, xi * m_a2) if xi != 0.0 else 0.0
        if c[COMP] != 0.0:   # servo_comp.ServoModel.command (control.AdaptiveController.step)
            if not model_set:
                phi_model = min(max(phi_cmd if math.isfinite(phi_cmd) else 0.0, c[PHI_MIN]), c[PHI_MAX])
                model_set = True
            phi_cmd = (phi_cmd - a_lag * phi_model) / (1.0 - a_lag)
        phi = min(max(phi_cmd, c[PHI_MIN]), c[PHI_MAX])
        saturated = phi != phi_cmd
        in_db = abs(e) < c[DEADBAND]
        applied = phi
        if c[COMP] != 0.0:   # servo_comp.ServoModel.advance
            target = min(max(phi, c[PHI_MIN]), c[PHI_MAX])
            d0 = target - phi_model
            sg = 1.0 if d0 > 0.0 else (-1.0 if d0 < 0.0 else 0.0)
            t_lin = min(max((abs(d0) - c[C_RATE] * c[C_TAU]) / c[C_RATE], 0.0), k[K_CTL_T])
            rest_t = k[K_CTL_T] - t_lin
            phi_lin = phi_model + sg * c[C_RATE] * t_lin
            d1 = target - phi_lin
            dec = math.exp(-rest_t / c[C_TAU])
            applied = (phi_model * t_lin + sg * c[C_RATE] * t_lin * t_lin / 2.0 + target * rest_t
                       - d1 * c[C_TAU] * (1.0 - dec)) / k[K_CTL_T]
            phi_model = target - d1 * dec
        # -- update laws
        if law == LAW_GRADIENT:
            if c[ADAPT] != 0.0 and not in_db and not (saturated and c[SKIP_SAT] != 0.0):
                e1a = e1 * deg
                sign_t = 1.0 * k[K_CTL_T]
                for i in range(nb):
                    beta[i] = beta[i] - sign_t * c[G1] * c[NC + nb + i] * f[i] * e1a
                ratio += sign_t * c[G2] * tdd * e1a / inertia
                if ratio < 1e-3:
                    ratio = 1e-3
        elif law == LAW_PE:
            u[0] = applied * m_a2
            u[1] = m_a1k + m_gk
            for i in range(nb):
                u[2 + i] = f[i]
            u[nch - 1] = theta
            if not pe_started:
                for ch in range(nch):
                    xs[ch, 0] = u[ch] / (lam * lam)
                    xs[ch, 1] = 0.0
                    u_prev[ch] = u[ch]
                pe_started = True
            else:
                for ch in range(nch):
                    x0, x1 = xs[ch, 0], xs[ch, 1]
                    n0 = x0 * ad[0, 0] + x1 * ad[0, 1]
                    n1 = x0 * ad[1, 0] + x1 * ad[1, 1]
                    if ch == 0:
                        n0 += u_prev[0] * bd[0]
                        n1 += u_prev[0] * bd[1]
                    else:
                        n0 += u_prev[ch] * g0[0] + u[ch] * g1[0]
                        n1 += u_prev[ch] * g0[1] + u[ch] * g1[1]
                    xs[ch, 0], xs[ch, 1] = n0, n1
                    u_prev[ch] = u[ch]
                y_f = l2 * (xs[0, 0] + xs[1, 0])
                phi_r = np.empty(npar)
                for i in range(nb):
                    phi_r[i] = -(l2 * xs[2 + i, 0])
                phi_r[nb] = c[J_NOM] * (l2 * (theta - 2.0 * lam * xs[nch - 1, 1] - l2 * xs[nch - 1, 0]))
                tr = 0.0
                for i in range(npar):
                    tr += cov[i, i]
                mu = 1.0 - k[K_CTL_T] * k[K_FORGET] * min(max(1.0 - tr / k[K_TRMAX], 0.0), 1.0)
                pphi = cov @ phi_r
                den = k[K_NOISE] + np.dot(phi_r, pphi)
                eps = y_f - np.dot(phi_r, p)
                if c[ADAPT] != 0.0:
                    for i in range(npar):
                        p[i] = min(max(p[i] + pphi[i] / den * eps, lower[i]), upper[i])
                    for i in range(npar):
                        for j2 in range(npar):
                            cov[i, j2] = cov[i, j2] - pphi[i] / den * pphi[j2]
                    for i in range(npar):
                        for j2 in range(i + 1, npar):
                            sym = 0.5 * (cov[i, j2] + cov[j2, i])
                            cov[i, j2] = sym
                            cov[j2, i] = sym
                    for i in range(npar):
                        for j2 in range(npar):
                            cov[i, j2] = cov[i, j2] / mu
                eps_ms = eps_ms + k[K_RMS_A] * (eps * eps - eps_ms)
            for i in range(nb):
                beta[i] = p[i]
            ratio = p[nb]
        # -- statistics (batch._accumulate)
        if step < trace.shape[0]:
            trace[step, 0] = theta
            trace[step, 1] = phi
        if step < err.shape[0]:
            err[step] = e
        cy = min(cyc, n_cyc - 1)
        rms[cy] += e * e
        rms_true[cy] += (thd - th) ** 2
        mxe[cy] = max(mxe[cy], abs(e))
        cnt[cy] += 1.0
        for i in range(nb):
            beta_out[cy, i] = beta[i]
        ratio_out[cy] = ratio
        # -- plant (plant.Plant.advance)
        t_next = (step + 1) * k[K_STEP]
        if t_next > k[K_DUR] + 1e-12:
            break
        span = t_next - t_plant
        nsub = max(1, math.ceil(span * k[K_RATE] - 1e-9))
        h = span / nsub
        a_t = math.exp(-2.0 * math.pi * c[TURB_BW] * h) if c[TURB_RMS] > 0.0 else 0.0
        for _ in range(nsub):
            target = min(max(phi, c[S_LO]), c[S_HI])
            s1 = _srate(c, ph, target)
            p2 = ph + 0.5 * h * s1
            s2 = _srate(c, p2, target)
            p3 = ph + 0.5 * h * s2
            s3 = _srate(c, p3, target)
            p4 = ph + h * s3
            s4 = _srate(c, p4, target)
            ph_new = min(max(ph + h / 6.0 * (s1 + 2.0 * s2 + 2.0 * s3 + s4), c[S_LO]), c[S_HI])
            k1t, k1o = om, _accel(c, th, om, ph, turb)
            k2t, k2o = om + 0.5 * h * k1o, _accel(c, th + 0.5 * h * k1t, om + 0.5 * h * k1o, p2, turb)
            k3t, k3o = om + 0.5 * h * k2o, _accel(c, th + 0.5 * h * k2t, om + 0.5 * h * k2o, p3, turb)
            k4t, k4o = om + h * k3o, _accel(c, th + h * k3t, om + h * k3o, p4, turb)
            th = th + h / 6.0 * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
            om = om + h / 6.0 * (k1o + 2.0 * k2o + 2.0 * k3o + k4o)
            ph = ph_new
            if c[TURB_RMS] > 0.0:
                turb = a_t * turb + c[TURB_RMS] * math.sqrt(1.0 - a_t * a_t) * np.random.standard_normal()
        t_plant = t_next
        step += 1
        if not (math.isfinite(th) and math.isfinite(om) and abs(th) < 10.0 and math.isfinite(ratio)):
            finite = False
            break
    for cy in range(n_cyc):
        if cnt[cy] > 0:
            rms[cy] = math.sqrt(rms[cy] / cnt[cy]) * deg
            rms_true[cy] = math.sqrt(rms_true[cy] / cnt[cy]) * deg
            mxe[cy] = mxe[cy] * deg
        else:   # not reached (the case blew up before)
            rms[cy] = math.nan
            rms_true[cy] = math.nan
            mxe[cy] = math.nan
    tr = 0.0
    for i in range(npar):
        tr += cov[i, i]
    excit[0] = math.sqrt(eps_ms)
    excit[1] = tr
    excit[2] = np.linalg.eigvalsh(cov)[0]
    return step + 1, finite


@njit(cache=True)
def _run_cases(funcs: tuple[Any, ...], cs: np.ndarray, k: np.ndarray, ad: np.ndarray, bd: np.ndarray,
               g0: np.ndarray, g1: np.ndarray, lower: np.ndarray, upper: np.ndarray, rms: np.ndarray,
               rms_true: np.ndarray, mxe: np.ndarray, beta_out: np.ndarray, ratio_out: np.ndarray,
               excit: np.ndarray, steps: np.ndarray, finite: np.ndarray, traces: np.ndarray,
               errs: np.ndarray) -> None:
    """run_case for every row of cs (outputs indexed by case first; traces (n, steps, 2) or (n, 0, 2);
    errs (n, steps) or (n, 0))."""
    for i in range(cs.shape[0]):
        st, ok = run_case(funcs, cs[i], k, ad, bd, g0, g1, lower, upper, rms[i], rms_true[i], mxe[i], beta_out[i],
                          ratio_out[i], excit[i], traces[i], errs[i])
        steps[i] = st
        finite[i] = ok


def run_cases(*args: Any) -> None:
    """run_case for every row of cs: (funcs, cs, k, ad, bd, g0, g1, lower, upper, rms, rms_true, mxe, beta_out,
    ratio_out, excit, steps, finite, traces), outputs indexed by case first."""
    with warnings.catch_warnings():   # numba calls the basis functions as first-class functions ("experimental")
        warnings.simplefilter('ignore', FCF_WARNING)
        _run_cases(*args)


_COMPILED: dict[str, Any] = {}


def compiled_basis(names: Sequence[str]) -> tuple[Any, ...]:
    """The basis functions of wdm_core.basis named ``names``, each compiled with numba for float64 arguments
    (the plain Python functions without numba), as the tuple run_case takes."""
    from wdm_core import basis
    fns = basis.functions(names)
    if not HAVE_NUMBA:
        return fns
    out = []
    for name, fn in zip(names, fns):
        if name not in _COMPILED:
            f8 = nb_types.float64
            _COMPILED[name] = njit(f8(f8, f8, f8, f8), cache=True)(fn)
        out.append(_COMPILED[name])
    return tuple(out)


def warm_up(names: Sequence[str] = ()) -> None:
    """Compile the kernel (numba) for a basis of len(names) functions (default: the paper's four) in this
    process before worker processes fork from it (a no-op without numba)."""
    from wdm_core import basis
    funcs = compiled_basis(names or basis.PAPER_BASIS)
    m = len(funcs)
    z2 = np.zeros((0, 1))
    run_cases(funcs, np.zeros((0, NC + 2 * m)), np.zeros(NK), np.eye(2), np.zeros(2), np.zeros(2), np.zeros(2),
              np.zeros(m + 1), np.zeros(m + 1), z2, z2, z2, np.zeros((0, 1, m)), z2, np.zeros((0, 3)),
              np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.bool_), np.zeros((0, 0, 2)), np.zeros((0, 0)))
