"""The prediction-error law (wdm_core.adaptation) against hand-derivable cases, and its hook in the controller."""
import math

import numpy as np
import pytest
from wdm_experiments.catalog import experiment_files  # the experiments' params files (test input)

from wdm_core import adaptation, batch
from wdm_core.adaptation import (
    PredictionErrorLaw,
    filter_matrices,
    forgetting_factor,
    project_box,
    rls_update,
)
from wdm_core.adaptation import settings_from_params as pe_settings_from_params
from wdm_core.control import settings_from_params
from wdm_core.errors import ConfigError

T = 1.0 / 61.03


def test_rls_on_a_static_regression_converges_to_least_squares():
    rng = np.random.default_rng(1)
    m, n_samples = 5, 400
    phi = rng.normal(size=(n_samples, m)) * np.array([1.0, 0.5, 2.0, 0.1, 1.5])
    y = phi @ np.array([0.3, -1.2, 2.0, 7.0, -0.4]) + rng.normal(scale=0.2, size=n_samples)
    p0, big = np.zeros((1, m)), 1e8
    p, cov = p0.copy(), np.eye(m)[None] * big
    for k in range(n_samples):
        p, cov, _ = rls_update(p, cov, phi[k][None], np.array([y[k]]), noise=1.0, mu=1.0)
    # RLS from P0 = big I solves the regularized normal equations (Phi'Phi + I/big) p = Phi'y exactly
    ls = np.linalg.lstsq(phi, y, rcond=None)[0]
    assert np.allclose(p[0], ls, atol=1e-6), (p[0], ls)
    # and P is the inverse information matrix
    assert np.allclose(cov[0], np.linalg.inv(phi.T @ phi + np.eye(m) / big), rtol=1e-6, atol=1e-12)


def test_rls_weights_samples_by_noise_and_is_batched():
    phi = np.array([[1.0, 0.0], [0.0, 2.0]])
    p, cov = np.zeros((2, 2)), np.stack([np.eye(2) * 4.0] * 2)
    p2, cov2, eps = rls_update(p, cov, phi, np.array([3.0, 4.0]), noise=4.0)
    # case 0: gain 4 / (4 + 4) = 0.5 on the first parameter; case 1: 8/(4 + 16) = 0.4 on the second
    assert np.allclose(p2, [[1.5, 0.0], [0.0, 1.6]])
    assert np.allclose(eps, [3.0, 4.0])
    assert np.allclose(cov2[0], [[2.0, 0.0], [0.0, 4.0]]) and np.allclose(cov2[1], [[4.0, 0.0], [0.0, 0.8]])


def test_initial_covariance_is_a_prior_per_parameter():
    """P0 = diag(pe_p0 x4, pe_p0_inertia_ratio); without forgetting, RLS from it solves the regularized normal
    equations (Phi'Phi/m2 + P0^-1) (p - p_init) = Phi'(y - Phi p_init)/m2: a small Lambda entry holds Lambda
    near its start where the data say little, and not where they say much."""
    s = pe_settings_from_params({'pe_p0': 20.0, 'pe_p0_inertia_ratio': 0.5}, T)
    law = PredictionErrorLaw(s, np.zeros((1, 4)), np.ones(1), 0.109)
    assert np.array_equal(law.cov[0], np.diag([20.0, 20.0, 20.0, 20.0, 0.5]))
    rng = np.random.default_rng(3)
    p_init = np.array([0.0, 0.0, 0.0, 0.0, 1.0])
    p_true = np.array([0.5, -1.0, 2.0, 3.0, 1.6])
    for scale in (0.05, 5.0):          # the Lambda regressor weak, then strong
        phi = rng.normal(size=(50, 5)) * np.array([1.0, 1.0, 1.0, 1.0, scale])
        y = phi @ p_true
        p, cov = p_init[None].copy(), law.cov.copy()
        for k in range(len(y)):
            p, cov, _ = rls_update(p, cov, phi[k][None], np.array([y[k]]), noise=s.noise)
        expected = p_init + np.linalg.solve(phi.T @ phi / s.noise + np.diag(1.0 / s.p0_diag),
                                            phi.T @ (y - phi @ p_init) / s.noise)
        assert np.allclose(p[0], expected, atol=1e-9)
        if scale < 1.0:
            assert abs(p[0, 4] - 1.0) < 0.1        # weak data: Lambda stays near its start
        else:
            assert abs(p[0, 4] - 1.6) < 0.01       # strong data: identified


def test_projection_keeps_the_bounds_and_leaves_inside_points_alone():
    lower, upper = np.array([-1.0, 0.5]), np.array([2.0, 2.0])
    p = np.array([[5.0, 0.1], [-3.0, 3.0], [0.5, 1.0], [np.inf, -np.inf]])
    out = project_box(p, lower, upper)
    assert np.all(out >= lower) and np.all(out <= upper)
    assert np.array_equal(out, [[2.0, 0.5], [-1.0, 2.0], [0.5, 1.0], [2.0, 0.5]])


def test_law_projection_holds_under_absurd_measurements():
    s = pe_settings_from_params({}, T)
    law = PredictionErrorLaw(s, np.zeros((1, 4)), np.ones(1), 0.109)
    rng = np.random.default_rng(0)
    for _ in range(300):
        law.step(rng.normal(scale=0.5, size=1), rng.normal(scale=1e4, size=1), rng.normal(scale=1e4, size=1),
                 rng.normal(size=(1, 4)))
        assert np.all(law.p >= s.lower) and np.all(law.p <= s.upper)
        assert s.inertia_ratio_min <= law.inertia_ratio[0] <= s.inertia_ratio_max


def test_forgetting_stops_at_the_trace_bound():
    cov = np.stack([np.eye(5) * 1.0, np.eye(5) * 20.0])
    mu = forgetting_factor(cov, rate=0.1, period=0.01, trace_max=50.0)
    assert mu[0] == pytest.approx(1.0 - 0.001 * (1.0 - 5.0 / 50.0))
    assert mu[1] == 1.0   # trace 100 > 50: no forgetting
    # with no excitation the covariance grows only up to the bound
    s = pe_settings_from_params({'pe_forgetting': 1.0, 'pe_trace_max': 100.0, 'pe_p0': 1.0}, T)
    law = PredictionErrorLaw(s, np.zeros((1, 4)), np.ones(1), 0.109)
    for _ in range(5000):
        law.step(np.zeros(1), np.zeros(1), np.zeros(1), np.zeros((1, 4)))
    tr = np.trace(law.cov[0])
    assert 90.0 < tr <= 100.0


def test_filter_matrices_are_the_exact_zoh_discretization():
    from scipy.linalg import expm
    lam = 5.0
    a = np.array([[0.0, 1.0], [-lam * lam, -2.0 * lam]])
    ad, bd = filter_matrices(lam, T)
    assert np.allclose(ad, expm(a * T), atol=1e-14)
    big = expm(np.block([[a, np.array([[0.0], [1.0]])], [np.zeros((1, 3))]]) * T)
    assert np.allclose(bd, big[:2, 2], atol=1e-14)


def test_law_identifies_a_simulated_plant_equation_exactly():
    """Plant obeying the controller's model exactly: J theta_ddot = xi + known + beta.F (held xi, 1 kHz)."""
    beta_true, ratio_true, j_nom = np.array([0.3, -2.0, 1.5, -5.0]), 1.4, 0.109
    s = pe_settings_from_params({'pe_forgetting': 0.0, 'pe_p0': 10.0, 'pe_p0_inertia_ratio': 10.0}, T)
    law = PredictionErrorLaw(s, np.zeros((1, 4)), np.ones(1), j_nom)
    theta, omega, n_sub = 0.2, 0.0, 16
    for k in range(61 * 60):
        t = k * T
        f = np.array([math.cos(theta + 0.5), -theta * math.cos(theta), -omega / 18.4 * math.cos(theta),
                      theta * abs(theta) * math.cos(theta)])
        known = -3.0 * theta
        xi = (0.5 * math.sin(1.3 * t) + 0.3 * math.sin(4.1 * t) - 6.0 * (theta - 0.2) - 0.4 * omega
              - beta_true @ f - known)
        law.step(np.array([theta]), np.array([known]), np.array([xi]), f[None])
        h = T / n_sub
        for _ in range(n_sub):   # xi held; known and F move with the state (fine steps: nearly held)
            f_now = np.array([math.cos(theta + 0.5), -theta * math.cos(theta), -omega / 18.4 * math.cos(theta),
                              theta * abs(theta) * math.cos(theta)])
            acc = (xi + (-3.0 * theta) + beta_true @ f_now) / (ratio_true * j_nom)
            theta, omega = theta + h * omega, omega + h * acc
    assert law.inertia_ratio[0] == pytest.approx(ratio_true, rel=0.02)
    # beta itself is poorly excited over 0.1..0.35 rad (the basis is nearly collinear there), the moment is not
    for th in np.linspace(0.1, 0.35, 11):
        f = np.array([math.cos(th + 0.5), -th * math.cos(th), 0.0, th * abs(th) * math.cos(th)])
        assert abs((law.beta[0] - beta_true) @ f) < 0.05, th


def test_parameters_are_validated_with_the_ros_name():
    for key, bad in (('adaptation_law', 'rls'), ('pe_filter_lambda', -1.0), ('pe_forgetting', math.nan),
                     ('pe_p0_inertia_ratio', 0.0), ('pe_p0_inertia_ratio', math.inf),
                     ('pe_beta_min', [1.0, 2.0]), ('pe_inertia_ratio_min', 3.0)):
        with pytest.raises(ConfigError) as err:
            settings_from_params({key: bad})
        assert err.value.param == key, (key, err.value)


def test_gradient_law_stays_the_default_and_unchanged():
    assert adaptation.PARAM_DEFAULTS['adaptation_law'] == 'gradient'
    files = experiment_files('delta_adaptive')
    res = batch.run(batch.merged_params(files, 'plant_sim'), batch.merged_params(files, 'adaptive_controller'),
                    cycles=1, keep_rows=False)
    # the per-cycle numbers of docs/controller.md (paper's law) to 1e-9 deg
    assert res.cycles[0].rms_deg == pytest.approx(1.3222371775730426, abs=1e-9)


def test_prediction_error_law_tracks_better_than_the_paper_law_in_two_cycles():
    files = experiment_files('delta_adaptive')
    plant = batch.merged_params(files, 'plant_sim')
    res = batch.run(plant, batch.merged_params(files, 'adaptive_controller', {'adaptation_law': 'prediction_error'}),
                    cycles=2, keep_rows=False)
    assert res.cycles[1].rms_deg < 0.4, [c.rms_deg for c in res.cycles]
    ratio = res.estimates['inertia_ratio']
    assert 0.5 <= ratio <= 2.0
