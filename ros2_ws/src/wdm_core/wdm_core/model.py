"""The wind-driven pitch manipulator's model, Eq. (1)-(2) of Magill, Komerath & Dorsey.

    J theta_ddot = W g c cos(theta + gamma)
                   - l [L(alpha) cos(theta + psi + alpha_i) + D(alpha) sin(theta + psi + alpha_i)]
                   - (l/2) N_arm(theta, theta_dot) + M_m(theta, theta_dot)

with alpha = alpha_i + theta + phi and
alpha_i = atan(l cos(theta + psi) theta_dot / (U + l sin(theta + psi) theta_dot)).

SI units throughout: angles rad, rates rad/s, moments N*m, forces N, inertias kg*m^2.

Sign conventions (checked in ``test_core_model.py``; derived from the paper's
u_w, v_w):  theta > 0 is nose up and positive moments are nose up.  The
induced velocity terms place the control wing *behind and below* the pitch
axle along the direction theta + psi (the arm trails downstream, 30 deg below
the horizontal at theta = 0), so that nose-up rotation moves the wing down and
raises its angle of attack (alpha_i > 0 for theta_dot > 0).  Resolving lift
(normal to the relative wind, upward) and drag (along it) at that point gives
exactly the paper's -l[L cos(.) + D sin(.)]: positive lift on the trailing wing
is a nose-down moment.  Hence:
  - static stability: dM/dtheta < 0 (a higher theta raises alpha, more lift,
    more nose-down moment);
  - aerodynamic damping: dM/dtheta_dot < 0 through alpha_i;
  - the gravity term +W g c cos(theta + gamma) puts the c.g. behind the axle
    along the arm (gamma = psi = 30 deg): tail-heavy, a nose-up moment that the
    wing's lift holds; with no wind (q = 0) the rig hangs as a pendulum at
    theta = 90 deg - gamma = 60 deg with omega_n = sqrt(W g c / J).
Trim on the Table 1 rig (17.1 m/s): the wing's effective angle of attack
alpha = theta + phi stays about 9-11 deg for theta in 0..40 deg, so the incidence
relative to the arm phi runs from about +10 deg (theta = 0) to about -30 deg
(theta = 40 deg).  See ``equilibrium_phi``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.optimize import brentq

from wdm_core.params import PlantParams, TestModel

_NO_MODEL = TestModel(name='none')


@dataclass(frozen=True)
class PlantModel:
    """The plant of ``f``: the manipulator's parameters and the mounted test model."""

    p: PlantParams
    test_model: TestModel = _NO_MODEL


# ---------------------------------------------------------------------------
# Control wing aerodynamics

def induced_angle(theta: float, theta_dot: float, p: PlantParams) -> float:
    """Induced angle of attack alpha_i (rad) of the control wing, scaled by p.damping_scale.

    theta (rad), theta_dot (rad/s).  alpha_i = damping_scale *
    atan(l cos(theta+psi) theta_dot / (U + l sin(theta+psi) theta_dot)); atan2 is
    used, identical to atan while the streamwise velocity is positive.
    """
    beta = theta + p.psi
    v_w = p.arm_length * math.cos(beta) * theta_dot
    u_w = p.u_inf + p.arm_length * math.sin(beta) * theta_dot
    return p.damping_scale * math.atan2(v_w, u_w)


def _smoothstep_blend(alpha: float, p: PlantParams) -> tuple[float, float]:
    """Weight s of the linear lift (1 below stall, 0 above) and ds/dalpha (1/rad)."""
    a = abs(alpha)
    lo = p.stall_angle - p.stall_width
    hi = p.stall_angle + p.stall_width
    if a <= lo:
        return 1.0, 0.0
    if a >= hi:
        return 0.0, 0.0
    x = (a - lo) / (hi - lo)
    s = 1.0 - x * x * (3.0 - 2.0 * x)
    ds = -6.0 * x * (1.0 - x) / (hi - lo) * (1.0 if alpha >= 0.0 else -1.0)
    return s, ds


def lift_coefficient(alpha: float, p: PlantParams) -> float:
    """Lift coefficient C_L (-) at the effective angle of attack alpha (rad).

    Linear, C_L = lift_slope * alpha, as the paper assumes.  With stall_enabled,
    a C1 smoothstep blend over |alpha| in [stall_angle - stall_width,
    stall_angle + stall_width] (default 9.5..12.5 deg) into a flat-plate post-stall
    lift post_stall_lift * sin(2 alpha): below 9.5 deg it is exactly linear
    (C_L peaks at about 0.65 near 10 deg), at 15 deg C_L = 0.5 instead of the
    linear 1.0 (NACA 0012 near Re 1e5 stalls at about 10-11 deg).
    """
    linear = p.lift_slope * alpha
    if not p.stall_enabled:
        return linear
    s, _ = _smoothstep_blend(alpha, p)
    return s * linear + (1.0 - s) * p.post_stall_lift * math.sin(2.0 * alpha)


def lift_coefficient_slope(alpha: float, p: PlantParams) -> float:
    """dC_L/dalpha (1/rad) of ``lift_coefficient``."""
    if not p.stall_enabled:
        return p.lift_slope
    s, ds = _smoothstep_blend(alpha, p)
    post = p.post_stall_lift * math.sin(2.0 * alpha)
    return (s * p.lift_slope + (1.0 - s) * 2.0 * p.post_stall_lift * math.cos(2.0 * alpha)
            + ds * (p.lift_slope * alpha - post))


def lift(alpha: float, p: PlantParams) -> float:
    """Lift L (N) of the control wings at effective angle of attack alpha (rad): q S C_L."""
    return p.q_inf * p.wing_area * lift_coefficient(alpha, p)


def drag(alpha: float, p: PlantParams) -> float:
    """Drag D (N) at alpha (rad): q S (d2 alpha^2 + d1 alpha + d0) (Tables 1-2)."""
    d2, d1, d0 = p.drag_coeffs
    return p.q_inf * p.wing_area * ((d2 * alpha + d1) * alpha + d0)


def drag_slope(alpha: float, p: PlantParams) -> float:
    """dD/dalpha (N/rad) at alpha (rad): q S (2 d2 alpha + d1)."""
    d2, d1, _ = p.drag_coeffs
    return p.q_inf * p.wing_area * (2.0 * d2 * alpha + d1)


# ---------------------------------------------------------------------------
# Moments

def gravity_moment(theta: float, p: PlantParams) -> float:
    """Gravity moment M_g (N*m) of the manipulator at theta (rad): mass g c cos(theta + gamma)."""
    return p.mass * p.gravity * p.c * math.cos(theta + p.gamma)


def arm_normal_force(theta: float, theta_dot: float, p: PlantParams) -> float:
    """Aerodynamic normal force N_arm (N) on the arm and servo; 0 when p.arm_normal_cda == 0.

    theta (rad), theta_dot (rad/s).  Not given in the paper; the form used is
    cross-flow drag of the arm (independence principle) evaluated at the arm's
    mid-point, where the paper's -(l/2) N_arm acts:
        N_arm = q * CdA * v_n |v_n| / U^2,  v_n = U sin(theta + psi) + (l/2) theta_dot,
    v_n being the air velocity normal to the arm (toward the arm's upper side).
    N_arm > 0 pushes the trailing arm up, i.e. a nose-down moment; it adds both
    stiffness and damping.  CdA = p.arm_normal_cda (m^2), e.g. 1.2 * 0.457 m * 0.012 m.
    """
    if p.arm_normal_cda == 0.0:
        return 0.0
    v_n = math.sin(theta + p.psi) + 0.5 * p.arm_length * theta_dot / p.u_inf
    return p.q_inf * p.arm_normal_cda * v_n * abs(v_n)


def aero_moment(theta: float, theta_dot: float, phi: float, p: PlantParams) -> float:
    """Full nonlinear aerodynamic moment of the manipulator M_a (N*m), Eq. (2).

    theta (rad), theta_dot (rad/s), phi (rad, wing incidence to the arm).
    M_a = -l [L(alpha) cos(theta+psi+alpha_i) + D(alpha) sin(theta+psi+alpha_i)] - (l/2) N_arm.
    """
    alpha_i = induced_angle(theta, theta_dot, p)
    alpha = alpha_i + theta + phi
    beta = theta + p.psi + alpha_i
    wing = -p.arm_length * (lift(alpha, p) * math.cos(beta) + drag(alpha, p) * math.sin(beta))
    return wing - 0.5 * p.arm_length * arm_normal_force(theta, theta_dot, p)


def known_aero_moment_split(theta: float, theta_dot: float, p: PlantParams) -> tuple[float, float]:
    """(M_a1,k (N*m), M_a2 (N*m/rad)): the control wing's part of the paper's state-equation split.

    theta (rad), theta_dot (rad/s).  Linear lift, drag linearized in phi:
      M_a1,k = -l [L_a (theta+alpha_i) cos(b) + D(theta+alpha_i) sin(b)],
      M_a2   = -l [L_a cos(b) + D'(theta+alpha_i) sin(b)],  b = theta+psi+alpha_i,
    L_a = lift_slope q S.  The arm term is not included (the controller does not
    know it).  Called by the controller with the Table 2 parameters.
    """
    alpha_i = induced_angle(theta, theta_dot, p)
    a0 = theta + alpha_i
    beta = theta + p.psi + alpha_i
    cb, sb = math.cos(beta), math.sin(beta)
    l_a = p.lift_slope * p.q_inf * p.wing_area
    m_a1 = -p.arm_length * (l_a * a0 * cb + drag(a0, p) * sb)
    m_a2 = -p.arm_length * (l_a * cb + drag_slope(a0, p) * sb)
    return m_a1, m_a2


def aero_moment_split(theta: float, theta_dot: float, p: PlantParams) -> tuple[float, float]:
    """(M_a1 (N*m), M_a2 (N*m/rad)) with M_a ~= M_a1 + M_a2 phi; M_a1 includes -(l/2) N_arm.

    theta (rad), theta_dot (rad/s).  Exact for linear lift and drag linear in
    alpha (d2 = 0); otherwise M_a - (M_a1 + M_a2 phi) = -l q S d2 phi^2 sin(b).
    """
    m_a1, m_a2 = known_aero_moment_split(theta, theta_dot, p)
    return m_a1 - 0.5 * p.arm_length * arm_normal_force(theta, theta_dot, p), m_a2


# ---------------------------------------------------------------------------
# Test model

def model_angle_of_attack(theta: float, theta_dot: float, p: PlantParams,
                          test_model: TestModel) -> float:
    """Angle of attack alpha_m (rad) of the test model: theta + incidence + induced angle at x_cp.

    The centre of pressure, x_cp ahead of the axle along the model axis
    (epsilon = theta + incidence), moves with theta_dot x_cp normal to the axis;
    as for the wing, the relative wind turns by
    atan2(-x_cp theta_dot cos(epsilon), U - x_cp theta_dot sin(epsilon)).
    """
    eps = theta + test_model.incidence
    x = test_model.x_cp
    return eps + math.atan2(-x * theta_dot * math.cos(eps), p.u_inf - x * theta_dot * math.sin(eps))


def model_normal_coefficient(alpha_m: float, test_model: TestModel) -> float:
    """Normal-force coefficient C_N (-) of the test model at alpha_m (rad).

    C_N = cn_linear sin(a) cos(a) + cn_quadratic sin(a)|sin(a)|, the Polhamus form
    (potential + vortex lift, written as normal force) with constants chosen per model.
    """
    s = math.sin(alpha_m)
    return test_model.cn_linear * s * math.cos(alpha_m) + test_model.cn_quadratic * s * abs(s)


def model_aero_moment(theta: float, theta_dot: float, p: PlantParams,
                      test_model: TestModel) -> float:
    """The test model's aerodynamic moment (N*m) about the axle.

    theta (rad), theta_dot (rad/s): x_cp q area C_N(alpha_m) - damping theta_dot.
    """
    if test_model.area == 0.0 and test_model.damping == 0.0:
        return 0.0
    alpha_m = model_angle_of_attack(theta, theta_dot, p, test_model)
    normal = p.q_inf * test_model.area * model_normal_coefficient(alpha_m, test_model)
    return test_model.x_cp * normal - test_model.damping * theta_dot


def model_gravity_moment(theta: float, p: PlantParams, test_model: TestModel) -> float:
    """The test model's gravity moment (N*m): mass g cg_distance cos(theta + cg_angle)."""
    return test_model.mass * p.gravity * test_model.cg_distance * math.cos(theta + test_model.cg_angle)


def model_moment(theta: float, theta_dot: float, p: PlantParams, test_model: TestModel) -> float:
    """M_m (N*m): everything the test model adds, its aerodynamic and its gravity moment.

    theta (rad), theta_dot (rad/s).  (The paper folds the model's weight into W;
    keeping it with the model lets one PlantParams serve every test model.  Both
    are unknown to the controller.)
    """
    return (model_aero_moment(theta, theta_dot, p, test_model)
            + model_gravity_moment(theta, p, test_model))


def total_inertia(p: PlantParams, test_model: TestModel) -> float:
    """J (kg*m^2) of manipulator plus test model about the pitch axle."""
    return p.inertia + test_model.added_inertia


def total_moment(theta: float, theta_dot: float, phi: float, p: PlantParams,
                 test_model: TestModel) -> float:
    """Net moment M (N*m) of Eq. (1)-(2): M_g + M_a + M_m at theta (rad), theta_dot (rad/s), phi (rad)."""
    return (gravity_moment(theta, p) + aero_moment(theta, theta_dot, phi, p)
            + model_moment(theta, theta_dot, p, test_model))


def pitch_acceleration(theta: float, theta_dot: float, phi: float, p: PlantParams,
                       test_model: TestModel) -> float:
    """theta_ddot (rad/s^2) from Eq. (1): M(theta, theta_dot, phi) / J."""
    return total_moment(theta, theta_dot, phi, p, test_model) / total_inertia(p, test_model)


def f(t: float, x: Sequence[float], u: Sequence[float], params: PlantModel) -> np.ndarray:
    """State derivative (python-control style): x = [theta (rad), theta_dot (rad/s)], u = [phi (rad)].

    t (s) is unused (the plant is time invariant) but always passed in.
    Returns [theta_dot (rad/s), theta_ddot (rad/s^2)].
    """
    theta, theta_dot = float(x[0]), float(x[1])
    acc = pitch_acceleration(theta, theta_dot, float(u[0]), params.p, params.test_model)
    return np.array([theta_dot, acc])


# ---------------------------------------------------------------------------
# Equilibria and linearization

def equilibrium_phi(theta: float, p: PlantParams, test_model: TestModel = _NO_MODEL) -> float:
    """Wing incidence phi (rad) that holds the arm at rest at theta (rad): M(theta, 0, phi) = 0.

    Starts from the linear split phi0 = -(M_g + M_a1 + M_m)/M_a2 and refines on
    the full model (quadratic drag, stall) with Newton steps; falls back to the
    root nearest phi0 on [-90, 90] deg.  Raises ValueError if there is none.
    """
    def g(phi: float) -> float:
        return total_moment(theta, 0.0, phi, p, test_model)

    m_a1, m_a2 = aero_moment_split(theta, 0.0, p)
    if m_a2 == 0.0:
        raise ValueError('no wing authority (M_a2 = 0): q_inf or lift_slope is zero')
    phi = -(gravity_moment(theta, p) + m_a1 + model_moment(theta, 0.0, p, test_model)) / m_a2
    phi0 = phi
    for _ in range(50):
        h = 1e-7
        slope = (g(phi + h) - g(phi - h)) / (2.0 * h)
        if slope == 0.0:
            break
        step = g(phi) / slope
        phi -= step
        if abs(step) < 1e-14:
            if abs(g(phi)) < 1e-9 and abs(phi) < math.pi / 2:
                return phi
            break
    grid = np.linspace(-math.pi / 2, math.pi / 2, 721)
    vals = [g(x) for x in grid]
    roots = [brentq(g, grid[i], grid[i + 1], xtol=1e-15)
             for i in range(len(grid) - 1) if vals[i] == 0.0 or vals[i] * vals[i + 1] < 0.0]
    if not roots:
        raise ValueError(f'no wing incidence in +-90 deg holds theta = {math.degrees(theta):.2f} deg')
    return float(min(roots, key=lambda r: abs(r - phi0)))


def equilibrium_theta(phi: float, p: PlantParams, test_model: TestModel = _NO_MODEL,
                      theta_guess: float = 0.0) -> float:
    """Stable rest angle theta (rad) of the arm for a held wing incidence phi (rad).

    Solves M(theta, 0, phi) = 0 with dM/dtheta < 0 on theta in [-180, 180) deg
    (a + to - sign change); of several stable roots returns the one nearest
    theta_guess (rad).  Raises ValueError if there is none.
    """
    def g(theta: float) -> float:
        return total_moment(theta, 0.0, phi, p, test_model)

    grid = np.linspace(-math.pi, math.pi, 1441)
    vals = [g(x) for x in grid]
    roots = []
    for i in range(len(grid) - 1):
        if vals[i] > 0.0 >= vals[i + 1]:
            roots.append(brentq(g, grid[i], grid[i + 1], xtol=1e-15, rtol=4 * np.finfo(float).eps))
    if not roots:
        raise ValueError(f'no stable rest angle for phi = {math.degrees(phi):.2f} deg')
    return float(min(roots, key=lambda r: abs(r - theta_guess)))


def linearize(theta: float, phi: float, p: PlantParams,
              test_model: TestModel = _NO_MODEL) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of x_dot = A dx + B du about rest at theta (rad), theta_dot = 0, phi (rad).

    Analytic partial derivatives of Eq. (2) (at theta_dot = 0, alpha_i = 0,
    d alpha_i/d theta = 0, d alpha_i/d theta_dot = damping_scale l cos(theta+psi)/U):
      dM/dtheta = -W g c sin(theta+gamma)
                  - l [L' cos b - L sin b + D' sin b + D cos b] - (l/2) dN_arm/dtheta + dM_m/dtheta
      dM/dtheta_dot = -l [L' cos b - L sin b + D' sin b + D cos b] k l cos b / U
                  - (l/2) dN_arm/dtheta_dot + dM_m/dtheta_dot
      dM/dphi = -l [L' cos b + D' sin b],   b = theta + psi, alpha = theta + phi.
    A = [[0, 1], [dM/dtheta / J, dM/dtheta_dot / J]], B = [[0], [dM/dphi / J]]
    (units 1/s^2, 1/s; B in 1/s^2).  At a non-equilibrium point the theta_dot
    derivative is still exact (the theta-derivative of alpha_i vanishes at rest).
    """
    l_len = p.arm_length
    alpha = theta + phi
    b = theta + p.psi
    cb, sb = math.cos(b), math.sin(b)
    qs = p.q_inf * p.wing_area
    lift_v, lift_d = lift(alpha, p), qs * lift_coefficient_slope(alpha, p)
    drag_v, drag_d = drag(alpha, p), drag_slope(alpha, p)
    # d/d(alpha) of the bracket at fixed b, plus d/d(b) of the bracket at fixed alpha
    bracket_alpha = lift_d * cb + drag_d * sb
    bracket_b = -lift_v * sb + drag_v * cb
    dm_dtheta = -p.mass * p.gravity * p.c * math.sin(theta + p.gamma) - l_len * (bracket_alpha + bracket_b)
    dalpha_i = p.damping_scale * l_len * cb / p.u_inf
    dm_dthetadot = -l_len * (bracket_alpha + bracket_b) * dalpha_i
    dm_dphi = -l_len * bracket_alpha
    if p.arm_normal_cda != 0.0:
        v_n = sb
        dn = p.q_inf * p.arm_normal_cda * 2.0 * abs(v_n)
        dm_dtheta -= 0.5 * l_len * dn * cb
        dm_dthetadot -= 0.5 * l_len * dn * 0.5 * l_len / p.u_inf
    tm = test_model
    dm_dtheta -= tm.mass * p.gravity * tm.cg_distance * math.sin(theta + tm.cg_angle)
    if tm.area != 0.0:
        eps = theta + tm.incidence
        s, c = math.sin(eps), math.cos(eps)
        dcn = tm.cn_linear * math.cos(2.0 * eps) + tm.cn_quadratic * 2.0 * abs(s) * c
        k_n = tm.x_cp * p.q_inf * tm.area * dcn
        dm_dtheta += k_n
        dm_dthetadot += k_n * (-tm.x_cp * c / p.u_inf)
    dm_dthetadot -= tm.damping
    j = total_inertia(p, tm)
    a_mat = np.array([[0.0, 1.0], [dm_dtheta / j, dm_dthetadot / j]])
    b_mat = np.array([[0.0], [dm_dphi / j]])
    return a_mat, b_mat


def natural_frequency_damping(theta: float, p: PlantParams,
                              test_model: TestModel = _NO_MODEL) -> tuple[float, float]:
    """(omega_n (rad/s), zeta (-)) of the rig linearized about rest at theta (rad), phi trimmed."""
    phi = equilibrium_phi(theta, p, test_model)
    a_mat, _ = linearize(theta, phi, p, test_model)
    k = -a_mat[1, 0]
    if k <= 0.0:
        raise ValueError(f'statically unstable at theta = {math.degrees(theta):.2f} deg')
    omega_n = math.sqrt(k)
    return omega_n, -a_mat[1, 1] / (2.0 * omega_n)
