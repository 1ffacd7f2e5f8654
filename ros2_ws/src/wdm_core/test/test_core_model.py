"""Tests of wdm_core.model (Eq. (2)) against values derived by hand from the paper's formulas."""

import math
from dataclasses import replace

import numpy as np
import pytest

from wdm_core import model as m
from wdm_core.params import load_plant_params, load_test_model

DEG = math.pi / 180.0
T1 = load_plant_params('table1')
NONE = load_test_model('none')
DELTA = load_test_model('delta_wing')
F18 = load_test_model('f18')
EXP = load_plant_params('experiment')

# Table 1 by hand
W_G_C = 0.607 * 9.81 * 0.315          # N m, weight times c.g. distance
QS_T1 = 174.3 * 0.031                 # N
LIFT_SLOPE_T1 = 3.84 * QS_T1          # N/rad
L_ARM = 0.457


def test_gravity_and_wing_terms_by_hand():
    theta = 12.0 * DEG
    assert m.gravity_moment(theta, T1) == pytest.approx(W_G_C * math.cos(theta + 30 * DEG), rel=1e-12)
    alpha = 0.1
    assert m.lift(alpha, T1) == pytest.approx(LIFT_SLOPE_T1 * 0.1, rel=1e-12)
    assert m.drag(alpha, T1) == pytest.approx(QS_T1 * (2.1 * 0.01 + 0.063), rel=1e-12)
    assert m.drag_slope(alpha, T1) == pytest.approx(QS_T1 * 2 * 2.1 * 0.1, rel=1e-12)
    # at rest the induced angle is zero and M_a = -l [L cos(theta+psi) + D sin(theta+psi)]
    phi = 3.0 * DEG
    a = theta + phi
    expected = -L_ARM * (LIFT_SLOPE_T1 * a * math.cos(theta + 30 * DEG)
                         + QS_T1 * (2.1 * a * a + 0.063) * math.sin(theta + 30 * DEG))
    assert m.aero_moment(theta, 0.0, phi, T1) == pytest.approx(expected, rel=1e-12)


def test_induced_angle_formula_and_damping_scale():
    theta, theta_dot = 10 * DEG, 2.0
    b = theta + 30 * DEG
    expected = math.atan(L_ARM * math.cos(b) * theta_dot / (17.1 + L_ARM * math.sin(b) * theta_dot))
    assert m.induced_angle(theta, theta_dot, T1) == pytest.approx(expected, rel=1e-12)
    assert m.induced_angle(theta, theta_dot, replace(T1, damping_scale=1.5)) == pytest.approx(1.5 * expected)
    assert m.induced_angle(theta, 0.0, T1) == 0.0


def test_sign_conventions_physical():
    """Nose-up rotation moves the trailing wing down: alpha_i > 0; lift on it is nose down."""
    assert m.induced_angle(0.0, 1.0, T1) > 0.0
    assert m.aero_moment(0.0, 0.0, 5 * DEG, T1) < 0.0          # positive lift -> nose-down moment
    assert m.gravity_moment(0.0, T1) > 0.0                       # tail-heavy arm: nose up
    for theta_deg in range(0, 41, 5):
        theta = theta_deg * DEG
        phi = m.equilibrium_phi(theta, T1)
        a_mat, b_mat = m.linearize(theta, phi, T1)
        assert a_mat[1, 0] < 0.0, 'statically stable'
        assert a_mat[1, 1] < 0.0, 'aerodynamically damped'
        assert b_mat[1, 0] < 0.0, 'more incidence, more nose-down moment'
        omega, zeta = m.natural_frequency_damping(theta, T1)
        assert 0.0 < zeta < 0.2, 'lightly damped'
        assert 1.0 < omega / (2 * math.pi) < 2.0
        # the wing's effective angle of attack that holds the arm is a few degrees to ~11 deg
        assert 5.0 < math.degrees(theta + phi) < 11.0


def test_equilibrium_no_drag_closed_form():
    """With D = 0 and psi = gamma: l L_a (theta + phi) cos(b) = W g c cos(b).

    So theta + phi = W g c / (l L_a) for every theta.
    """
    p = replace(T1, drag_coeffs=(0.0, 0.0, 0.0))
    alpha_trim = W_G_C / (L_ARM * LIFT_SLOPE_T1)
    assert math.degrees(alpha_trim) == pytest.approx(11.33, abs=0.01)
    for theta_deg in (-10.0, 0.0, 15.0, 35.0):
        theta = theta_deg * DEG
        assert m.equilibrium_phi(theta, p) == pytest.approx(alpha_trim - theta, abs=1e-12)
    for phi_deg in (5.0, -10.0, -25.0):
        phi = phi_deg * DEG
        assert m.equilibrium_theta(phi, p) == pytest.approx(alpha_trim - phi, abs=1e-10)


def test_equilibrium_with_table1_drag_by_quadratic_formula():
    """theta = 0: (l qS 2.1 s) a^2 + (l L_a c) a + (l qS 0.063 s - W g c c) = 0, c, s of 30 deg."""
    c30, s30 = math.cos(30 * DEG), math.sin(30 * DEG)
    qa = L_ARM * QS_T1 * 2.1 * s30
    qb = L_ARM * LIFT_SLOPE_T1 * c30
    qc = L_ARM * QS_T1 * 0.063 * s30 - W_G_C * c30
    alpha = (-qb + math.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa)
    assert m.equilibrium_phi(0.0, T1) == pytest.approx(alpha, abs=1e-12)
    assert m.equilibrium_theta(alpha, T1) == pytest.approx(0.0, abs=1e-10)
    # round trip over the range
    for theta_deg in (5.0, 20.0, 40.0):
        phi = m.equilibrium_phi(theta_deg * DEG, T1)
        theta = m.equilibrium_theta(phi, T1, theta_guess=theta_deg * DEG)
        assert theta == pytest.approx(theta_deg * DEG, abs=1e-10)


def test_no_wind_pendulum():
    """q = 0: the arm hangs at theta = 90 deg - gamma with omega = sqrt(W g c / J); stall or not."""
    p = replace(T1, q_inf=0.0)
    assert m.equilibrium_theta(0.0, p) == pytest.approx(60 * DEG, abs=1e-12)
    assert m.equilibrium_theta(0.3, p) == pytest.approx(60 * DEG, abs=1e-12)  # the wing does nothing
    a_mat, _ = m.linearize(60 * DEG, 0.0, p)
    assert math.sqrt(-a_mat[1, 0]) == pytest.approx(math.sqrt(W_G_C / 0.100), rel=1e-12)
    assert math.sqrt(W_G_C / 0.100) == pytest.approx(4.331, abs=1e-3)
    assert a_mat[1, 1] == 0.0  # no wind, no damping


def test_aero_moment_split_matches_full_model():
    theta, theta_dot, phi = 15 * DEG, 0.7, -8 * DEG
    p = replace(T1, drag_coeffs=(0.0, 0.3, 0.063))     # drag linear in alpha: the split is exact
    m_a1, m_a2 = m.aero_moment_split(theta, theta_dot, p)
    assert m_a1 + m_a2 * phi == pytest.approx(m.aero_moment(theta, theta_dot, phi, p), abs=1e-13)
    # quadratic drag: the residual is exactly -l qS d2 phi^2 sin(b)
    m_a1, m_a2 = m.aero_moment_split(theta, theta_dot, T1)
    b = theta + 30 * DEG + m.induced_angle(theta, theta_dot, T1)
    residual = m.aero_moment(theta, theta_dot, phi, T1) - (m_a1 + m_a2 * phi)
    assert residual == pytest.approx(-L_ARM * QS_T1 * 2.1 * phi * phi * math.sin(b), rel=1e-9)


def test_arm_normal_force_term():
    p = replace(T1, arm_normal_cda=0.0066)
    assert m.arm_normal_force(0.0, 0.0, T1) == 0.0
    n0 = m.arm_normal_force(0.0, 0.0, p)
    assert n0 == pytest.approx(174.3 * 0.0066 * 0.25, rel=1e-12)     # v_n/U = sin 30 deg
    assert m.arm_normal_force(0.0, 1.0, p) > n0                      # moving down: more normal force
    full = m.aero_moment(0.0, 0.0, 0.1, p)
    assert full == pytest.approx(m.aero_moment(0.0, 0.0, 0.1, T1) - 0.5 * L_ARM * n0, rel=1e-12)
    split = m.aero_moment_split(0.0, 0.0, p)[0]
    known = m.known_aero_moment_split(0.0, 0.0, p)[0]
    assert split - known == pytest.approx(-0.5 * L_ARM * n0, rel=1e-12)
    # the arm adds stiffness and damping
    a_off, _ = m.linearize(10 * DEG, 0.0, T1)
    a_on, _ = m.linearize(10 * DEG, 0.0, p)
    assert a_on[1, 0] < a_off[1, 0] and a_on[1, 1] < a_off[1, 1]


def test_stall_model():
    p = replace(T1, stall_enabled=True)
    for a_deg in (-8.9, 0.0, 3.0, 8.9):
        assert m.lift_coefficient(a_deg * DEG, p) == pytest.approx(3.84 * a_deg * DEG, rel=1e-12)
    assert m.lift_coefficient(15 * DEG, p) == pytest.approx(math.sin(30 * DEG), rel=1e-12)
    assert m.lift_coefficient(-15 * DEG, p) == pytest.approx(-math.sin(30 * DEG), rel=1e-12)
    grid = np.linspace(0.0, 20 * DEG, 2001)
    cl = np.array([m.lift_coefficient(a, p) for a in grid])
    assert np.max(np.abs(np.diff(cl))) < 3 * 3.84 * (grid[1] - grid[0])   # continuous, no jump
    first_peak = int(np.argmax(np.diff(cl) < 0.0))            # first local maximum
    assert 8.5 < math.degrees(grid[first_peak]) < 11.0        # the lift breaks near 9-11 deg
    at15 = int(round(15.0 / 20.0 * 2000))
    assert cl[at15] < 0.85 * cl[first_peak]                   # and has dropped by 15 deg
    assert m.lift_coefficient(15 * DEG, T1) == pytest.approx(3.84 * 15 * DEG)  # off by default


@pytest.mark.parametrize('p, tm, theta_deg, theta_dot, phi_deg', [
    (T1, NONE, 10.0, 0.0, 0.0),
    (replace(T1, damping_scale=1.5, arm_normal_cda=0.005), NONE, 25.0, 0.0, -15.0),
    (replace(EXP, stall_enabled=True), DELTA, 5.0, 0.0, 9.5),
    (EXP, DELTA, 20.0, 0.0, -10.0),
    (EXP, F18, 30.0, 0.0, -20.0),
])
def test_linearization_against_finite_differences(p, tm, theta_deg, theta_dot, phi_deg):
    theta, phi = theta_deg * DEG, phi_deg * DEG
    params = m.PlantModel(p, tm)
    a_mat, b_mat = m.linearize(theta, phi, p, tm)
    x0 = np.array([theta, theta_dot])
    h = 1e-6
    fd_a = np.zeros((2, 2))
    for j in range(2):
        dx = np.zeros(2)
        dx[j] = h
        fd_a[:, j] = (m.f(0.0, x0 + dx, [phi], params) - m.f(0.0, x0 - dx, [phi], params)) / (2 * h)
    fd_b = (m.f(0.0, x0, [phi + h], params) - m.f(0.0, x0, [phi - h], params)) / (2 * h)
    np.testing.assert_allclose(a_mat, fd_a, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(b_mat[:, 0], fd_b, rtol=1e-6, atol=1e-6)


def test_f_and_pitch_acceleration_include_test_model():
    theta, theta_dot, phi = 0.2, 0.3, -0.1
    acc = m.pitch_acceleration(theta, theta_dot, phi, EXP, F18)
    total = (m.gravity_moment(theta, EXP) + m.aero_moment(theta, theta_dot, phi, EXP)
             + m.model_moment(theta, theta_dot, EXP, F18))
    assert acc == pytest.approx(total / (0.100 + 0.050), rel=1e-12)
    xdot = m.f(1.0, [theta, theta_dot], [phi], m.PlantModel(EXP, F18))
    assert xdot[0] == theta_dot and xdot[1] == pytest.approx(acc, rel=1e-15)


def test_equilibrium_with_test_models_balances_all_terms():
    for tm in (DELTA, F18):
        for theta_deg in (0.0, 15.0, 30.0):
            theta = theta_deg * DEG
            phi = m.equilibrium_phi(theta, EXP, tm)
            assert abs(m.total_moment(theta, 0.0, phi, EXP, tm)) < 1e-10
            assert m.equilibrium_theta(phi, EXP, tm, theta_guess=theta) == pytest.approx(theta, abs=1e-9)
