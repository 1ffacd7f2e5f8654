"""Adaptive control law: SPR check, exact cancellation, update laws, saturation, deadband, settings."""
import math
import random
from dataclasses import replace

import numpy as np
import pytest

from wdm_core import basis, model
from wdm_core.control import (
    AdaptiveController,
    ControllerConfig,
    control_law,
    load_estimates_yaml,
    require_spr,
    save_estimates_yaml,
    settings_from_params,
    spr_report,
)
from wdm_core.errors import ConfigError
from wdm_core.params import load_plant_params
from wdm_core.trajectory import Trajectory


def re_g(kp, kd, ke, w):
    s = 1j * w
    return ((s + ke) / (s * s + kd * s + kp)).real


# ----------------------------------------------------------------------------- SPR
def test_paper_gains_positive_real_not_strict_and_accepted():
    rep = spr_report(180.0, 8.0, 8.0)
    assert rep.accepted and not rep.strict and rep.margin == 0.0
    w = np.logspace(-3, 4, 2000)
    re = np.array([re_g(180, 8, 8, x) for x in w])
    assert np.all(re > 0)                         # positive real on the whole axis ...
    assert (w[-1] ** 2 * re[-1]) < 1e-3           # ... but w^2 Re G -> kd - ke = 0: not strictly


def test_strict_spr_when_kd_exceeds_ke():
    rep = spr_report(180.0, 10.0, 8.0)
    assert rep.strict and rep.accepted
    assert 1e5 ** 2 * re_g(180, 10, 8, 1e5) == pytest.approx(2.0, rel=1e-3)


@pytest.mark.parametrize('kp,kd,ke,bad', [(180, 6, 8, 'kd'), (-1, 8, 8, 'kp'), (180, 0, 8, 'kd'),
                                          (180, 8, 0, 'ke'), (180, 8, -2, 'ke'), (math.nan, 8, 8, 'kp')])
def test_bad_gains_refused(kp, kd, ke, bad):
    assert not spr_report(kp, kd, ke).accepted
    with pytest.raises(ConfigError) as info:
        require_spr(kp, kd, ke)
    assert info.value.param == bad
    with pytest.raises(ConfigError):
        ControllerConfig(kp=kp, kd=kd, ke=ke).validate()


def test_refused_gains_really_are_not_positive_real():
    # kd < ke: Re G turns negative above w = sqrt(ke kp / (ke - kd))
    w = np.logspace(-2, 4, 2000)
    assert min(re_g(180, 6, 8, x) for x in w) < 0
    wc = math.sqrt(8 * 180 / 2)
    assert re_g(180, 6, 8, 0.9 * wc) > 0 > re_g(180, 6, 8, 1.1 * wc)


def test_literal_form_checks_the_inertia_divided_gains():
    # literal: J s^2 + kd s + kp, SPR on kd/J, kp/J; kd = 0.5 N m s/rad -> kd/J = 4.6 < ke = 8
    with pytest.raises(ConfigError):
        ControllerConfig(pd_form='literal', kd=0.5, j_nom=0.109).validate()
    ControllerConfig(pd_form='literal', kd=8.0, j_nom=0.109).validate()


# ----------------------------------------------------------------------------- the law
def _true_known_pair():
    """A plant whose modelled part equals the known terms except a c.g. error, which beta_0 represents."""
    known = load_plant_params('table2')
    plant = replace(known, c=0.315)                  # Table 1's c.g. distance; Table 2 says 0.267
    beta0 = plant.mass * plant.gravity * (plant.c - known.c)   # M_g,u = beta0 cos(theta + psi) since gamma = psi
    return plant, known, beta0


def test_true_parameters_cancel_the_plant_exactly():
    plant, known, beta0 = _true_known_pair()
    assert plant.gamma == plant.psi
    rng = random.Random(3)
    kp, kd = 180.0, 8.0
    j_true = 0.131
    for _ in range(200):
        theta, theta_dot = rng.uniform(-0.1, 0.7), rng.uniform(-2.0, 2.0)
        ref = (rng.uniform(0.0, 0.7), rng.uniform(-1.5, 1.5), rng.uniform(-6.0, 6.0))
        xi, m_a2, f = control_law(theta, theta_dot, *ref, (beta0, 0.0, 0.0, 0.0), j_true, kp, kd, known)
        phi = xi / m_a2
        m_a1, m_a2_plant = model.aero_moment_split(theta, theta_dot, plant)
        theta_ddot = (m_a1 + m_a2_plant * phi + model.gravity_moment(theta, plant)) / j_true
        e, e_dot = ref[0] - theta, ref[1] - theta_dot
        # closed loop: e_ddot + kd e_dot + kp e = 0 exactly
        assert theta_ddot == pytest.approx(ref[2] + kd * e_dot + kp * e, abs=1e-9)


def test_full_nonlinear_moment_differs_only_by_the_drag_linearization():
    plant, known, beta0 = _true_known_pair()
    theta, theta_dot = 0.3, 0.5
    xi, m_a2, _ = control_law(theta, theta_dot, 0.32, 0.4, 1.0, (beta0, 0, 0, 0), 0.12, 180.0, 8.0, known)
    phi = xi / m_a2
    m_a1, _ = model.aero_moment_split(theta, theta_dot, plant)
    full = model.aero_moment(theta, theta_dot, phi, plant)
    b = theta + plant.psi + model.induced_angle(theta, theta_dot, plant)
    d2 = plant.drag_coeffs[0]
    assert full - (m_a1 + m_a2 * phi) == pytest.approx(
        -plant.arm_length * plant.q_inf * plant.wing_area * d2 * phi * phi * math.sin(b), rel=1e-9)


def test_basis_functions():
    f = basis.evaluate(basis.functions(basis.PAPER_BASIS), 0.3, 0.5, math.radians(30), 18.5)
    c = math.cos(0.3)
    assert f == pytest.approx((math.cos(0.3 + math.radians(30)), -0.3 * c, -(0.5 / 18.5) * c, 0.09 * c))


def _controller(**kw):
    known = load_plant_params('table2')
    return AdaptiveController(ControllerConfig(**kw), known, Trajectory.preset('baseline'))


def test_update_law_direction_and_euler_step():
    ctl = _controller(g1=0.08, g2=0.001, deadband=0.0, adaptation_units='rad')
    ctl.adapting = False
    ctl.step(0.0, 0.26)
    ctl.adapting = True
    r = ctl.step(ctl.config.period, 0.25)       # theta below theta_d: e > 0
    assert r.e > 0 and r.updated
    f = basis.evaluate(ctl.basis_fns, 0.25, r.theta_dot, ctl.known.psi, ctl.known.u_inf)
    # one forward-Euler step of beta_dot = -g1 F e1 from zero
    assert r.beta == pytest.approx(tuple(-ctl.config.period * 0.08 * fi * r.e1 for fi in f), rel=1e-12)
    ctl_deg = _controller(g1=0.08, g2=0.001, deadband=0.0, adaptation_units='deg')
    ctl_deg.adapting = False
    ctl_deg.step(0.0, 0.26)
    ctl_deg.adapting = True
    r_deg = ctl_deg.step(ctl.config.period, 0.25)
    assert r_deg.beta[0] == pytest.approx(math.degrees(1.0) * r.beta[0], rel=1e-12)
    # inertia ratio: Lambda_dot = +g2 theta_ddot e1 / J_bar
    assert r.inertia_ratio == pytest.approx(1.0 + ctl.config.period * 0.001 * r.theta_ddot * r.e1 / 0.109, rel=1e-12)


def test_deadband_and_saturation_stop_updates():
    ctl = _controller(g1=0.08, deadband=math.radians(1.4))
    theta0 = ctl.trajectory.params.theta0
    r = ctl.step(0.0, theta0 + math.radians(1.0))
    assert r.in_deadband and not r.updated and r.beta == (0.0, 0.0, 0.0, 0.0)
    r = ctl.step(ctl.config.period, theta0 + math.radians(2.0))
    assert not r.in_deadband and r.updated
    # a huge error saturates phi: with 'skip' no update, with 'update' an update
    for policy, expect in (('skip', False), ('update', True)):
        c = _controller(g1=0.08, deadband=0.0, saturation_policy=policy, phi_min=-0.1, phi_max=0.1)
        c.step(0.0, theta0 - 0.6)
        r = c.step(c.config.period, theta0 - 0.6)
        assert r.saturated and r.updated is expect
        assert r.phi in (-0.1, 0.1)


def test_disabled_adaptation_keeps_estimates():
    ctl = _controller(g1=0.08, deadband=0.0)
    ctl.adapting = False
    for k in range(20):
        r = ctl.step(k * ctl.config.period, 0.1)
    assert r.beta == (0.0, 0.0, 0.0, 0.0) and not r.updated


def test_estimates_roundtrip_and_reset(tmp_path):
    ctl = _controller(g1=0.08, deadband=0.0)
    for k in range(30):
        ctl.step(k * ctl.config.period, 0.1)
    est = ctl.estimates()
    assert any(b != 0.0 for b in est['beta'])
    path = str(tmp_path / 'est.yaml')
    save_estimates_yaml(path, est, t=1.5)
    other = _controller()
    other.load_estimates(load_estimates_yaml(path))
    assert other.estimates() == est
    other.reset_estimates()
    assert other.estimates()['beta'] == [0.0] * 4 and other.inertia_ratio == 1.0
    (tmp_path / 'bad.yaml').write_text('beta: [1, 2]\ninertia_ratio: 1.0\n')
    with pytest.raises(ConfigError):
        other.load_estimates(load_estimates_yaml(str(tmp_path / 'bad.yaml')), 'estimates_file')


# ----------------------------------------------------------------------------- settings
def test_settings_defaults_and_conversion():
    s = settings_from_params({'deadband_deg': 1.4, 'phi_max_deg': 30.0, 'trigger': 'sample'})
    assert s.deadband == pytest.approx(math.radians(1.4))
    assert s.phi_max == pytest.approx(math.radians(30.0))
    assert s.period == pytest.approx(1 / 61.03)
    assert s.trigger == 'sample'


@pytest.mark.parametrize('values,param', [({'kd': 6.0}, 'kd'), ({'trigger': 'often'}, 'trigger'),
                                          ({'phi_min_deg': 10.0, 'phi_max_deg': 5.0}, 'phi_max_deg'),
                                          ({'trajectory': 'loop'}, 'trajectory'), ({'bogus': 1}, 'bogus'),
                                          ({'deadband_deg': -1.0}, 'deadband_deg'), ({'rate_hz': 0.0}, 'rate_hz'),
                                          ({'cutoff_hz': 40.0}, 'cutoff_hz'),
                                          ({'beta_initial': [0.0]}, 'beta_initial'), ({'beta0': [0.0] * 4}, 'beta0'),
                                          ({'gain_weights': [1.0] * 5}, 'gain_weights'), ({'basis': []}, 'basis'),
                                          ({'basis': ['gravity', 'gravity']}, 'basis'),
                                          ({'basis': ['gravity', 'stifness']}, 'basis'),
                                          ({'pe_beta_min': [-1.0] * 3}, 'pe_beta_min'),
                                          ({'pd_form': 'other'}, 'pd_form')])
def test_invalid_settings_name_the_parameter(values, param):
    with pytest.raises(ConfigError) as info:
        settings_from_params(values)
    assert info.value.param == param


def test_inertia_law_sign_on_a_clean_inertia_error():
    """Plant = the known terms except J (0.109 vs J_nom 0.07): the Lyapunov sign moves Lambda toward the true
    1.56 and stays below it; the printed sign runs past the true value and keeps growing."""
    from wdm_core.model import PlantModel
    from wdm_core.params import load_test_model
    from wdm_core.plant import Plant
    from wdm_core.servo import servo_params
    p = load_plant_params('table2')
    known = replace(p, inertia=0.07)
    true_ratio = p.inertia / known.inertia
    final = {}
    for sign in ('lyapunov', 'paper'):
        traj = Trajectory.preset('high_rate')
        ideal_servo = replace(servo_params(), time_constant=0.0, rate_limit=100.0)
        plant = Plant(PlantModel(p, load_test_model('none')), ideal_servo,
                      counts_per_rev=2 ** 20, theta0=traj.params.theta0)
        ctl = AdaptiveController(ControllerConfig(g1=0.0, g2=0.001, deadband=0.0, update_sign=sign), known, traj)
        t = ctl.config.period
        history = []
        for k in range(int(2 * 16.7 / t)):
            s = plant.sample()
            r = ctl.step(k * t, s.theta_measured)
            plant.advance(r.phi, (k + 1) * t)
            history.append(ctl.inertia_ratio)
        final[sign] = history
    lyap, paper = final['lyapunov'], final['paper']
    assert 1.15 < lyap[-1] < true_ratio and max(lyap) < true_ratio
    assert paper[-1] > true_ratio + 0.4 and paper[-1] > paper[len(paper) // 2]
