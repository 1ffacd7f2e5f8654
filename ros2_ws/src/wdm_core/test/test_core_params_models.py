"""Tests of wdm_core.params (Table 1/2 files, overrides, validation) and of the test models."""

import math
from dataclasses import replace

import numpy as np
import pytest

from wdm_core import model as m
from wdm_core.errors import ConfigError
from wdm_core.params import PlantParams, load_design_notes, load_plant_params, load_test_model

DEG = math.pi / 180.0


def test_config_error_format():
    err = ConfigError('inertia', 'must be > 0')
    assert err.param == 'inertia'
    assert str(err) == "invalid parameter 'inertia': must be > 0"
    assert isinstance(err, ValueError)


def test_table1_values():
    p = load_plant_params('table1')
    assert (math.degrees(p.psi), math.degrees(p.gamma)) == pytest.approx((30.0, 30.0))
    assert (p.c, p.mass, p.inertia, p.arm_length, p.wing_area) == (0.315, 0.607, 0.100, 0.457, 0.031)
    assert (p.q_inf, p.u_inf, p.lift_slope, p.drag_coeffs) == (174.3, 17.1, 3.84, (2.1, 0.0, 0.063))
    assert (p.damping_scale, p.angle_offset, p.stall_enabled, p.arm_normal_cda) == (1.0, 0.0, False, 0.0)
    assert p.air_density == pytest.approx(2 * 174.3 / 17.1 ** 2)


def test_table2_values():
    p = load_plant_params('table2')
    assert (p.c, p.inertia, p.q_inf, p.u_inf, p.lift_slope) == (0.267, 0.109, 201.3, 18.5, 4.4)
    assert p.drag_coeffs == (5.25, -0.35, 0.063)


def test_overlays_and_airspeed_rule():
    v = load_plant_params('validation_fig4')
    assert v.damping_scale == 1.5 and math.degrees(v.angle_offset) == pytest.approx(0.47)
    assert v.c == 0.315  # the rest from Table 1
    e = load_plant_params('experiment')
    rho = 2 * 174.3 / 17.1 ** 2
    assert e.u_inf == 18.4 and e.q_inf == pytest.approx(0.5 * rho * 18.4 ** 2)
    assert e.q_inf == pytest.approx(201.8, abs=0.05)
    o = load_plant_params('table1', u_inf=18.4, psi_deg=25.0)
    assert o.q_inf == pytest.approx(e.q_inf) and math.degrees(o.psi) == pytest.approx(25.0)
    assert load_plant_params('table1', u_inf=18.4, q_inf=190.0).q_inf == 190.0
    assert load_plant_params('table1').with_airspeed(18.4).q_inf == pytest.approx(e.q_inf)


def test_load_by_path(tmp_path):
    path = tmp_path / 'rig.yaml'
    path.write_text('base: table1\ninertia: 0.12\nstall_enabled: true\n')
    p = load_plant_params(str(path))
    assert p.inertia == 0.12 and p.stall_enabled and p.c == 0.315


@pytest.mark.parametrize('overrides, param', [
    ({'inertia': -0.1}, 'inertia'),
    ({'inertia': float('nan')}, 'inertia'),
    ({'q_inf': float('inf')}, 'q_inf'),
    ({'arm_length': 0.0}, 'arm_length'),
    ({'damping_scale': -1.0}, 'damping_scale'),
    ({'drag_coeffs': (1.0, 2.0)}, 'drag_coeffs'),
    ({'stall_enabled': 'yes'}, 'stall_enabled'),
    ({'angle_offset_deg': 20.0}, 'angle_offset'),
    ({'inertai': 0.1}, 'plant_params.inertai'),
])
def test_invalid_plant_params_name_the_field(overrides, param):
    with pytest.raises(ConfigError) as info:
        load_plant_params('table1', **overrides)
    assert info.value.param == param


def test_missing_files_and_fields(tmp_path):
    with pytest.raises(ConfigError) as info:
        load_plant_params('table9')
    assert info.value.param == 'plant_params' and 'table1' in str(info.value)
    with pytest.raises(ConfigError) as info:
        load_test_model('x29')
    assert info.value.param == 'test_model' and 'delta_wing' in str(info.value)
    path = tmp_path / 'short.yaml'
    path.write_text('c: 0.3\n')
    with pytest.raises(ConfigError) as info:
        load_plant_params(str(path))
    assert info.value.param.startswith('plant_params.')
    with pytest.raises(ConfigError) as info:
        replace(load_plant_params('table1'), mass=-1.0).validate()
    assert info.value.param == 'mass'


def test_test_model_files():
    none = load_test_model('none')
    assert none.name == 'none' and none.added_inertia == 0.0
    assert m.model_moment(0.3, 1.0, load_plant_params('table1'), none) == 0.0
    delta = load_test_model('delta_wing')
    assert math.degrees(delta.incidence) == pytest.approx(30.0)  # the paper's rod incidence
    with pytest.raises(ConfigError) as info:
        load_test_model('delta_wing', added_inertia=-1.0)
    assert info.value.param == 'test_model.added_inertia'


def _mean_abs_moments(p: PlantParams, tm, lo_deg: float, hi_deg: float):
    thetas = np.linspace(lo_deg, hi_deg, 61) * DEG
    m_model, m_wing = [], []
    for theta in thetas:
        phi = m.equilibrium_phi(theta, p, tm)
        m_model.append(abs(m.model_aero_moment(theta, 0.0, p, tm)))
        m_wing.append(abs(m.aero_moment(theta, 0.0, phi, p)))
    return float(np.mean(m_model)), float(np.mean(m_wing))


def test_delta_wing_is_a_quarter_of_the_aerodynamic_moment():
    """The YAML's definition, at rest and trimmed over the maneuver range.

    mean|M_m,aero| / (mean|M_m,aero| + mean|M_a|) = 0.25.
    """
    design = load_design_notes('delta_wing')
    p = load_plant_params(design['plant'])
    tm = load_test_model('delta_wing')
    lo, hi = design['maneuver_range_deg']
    mm, ma = _mean_abs_moments(p, tm, lo, hi)
    share = mm / (mm + ma)
    assert share == pytest.approx(design['moment_share_target'], abs=0.03)
    # light: the inertia is "assumed known"
    assert tm.added_inertia < 0.05 * p.inertia
    # trimmed without stalling the control wing over the range
    for theta in np.linspace(lo, hi, 7) * DEG:
        assert abs(theta + m.equilibrium_phi(theta, p, tm)) < 10.0 * DEG


def test_f18_inertia_is_half_the_manipulators_and_its_aero_moment_small():
    design = load_design_notes('f18')
    p = load_plant_params(design['plant'])
    tm = load_test_model('f18')
    assert tm.added_inertia / p.inertia == pytest.approx(design['inertia_ratio_target'], rel=0.1)
    assert m.total_inertia(p, tm) / p.inertia == pytest.approx(1.5, rel=0.1)  # the paper's estimate
    lo, hi = design['maneuver_range_deg']
    mm, ma = _mean_abs_moments(p, tm, lo, hi)
    assert mm / (mm + ma) < 0.10                                   # "not very large aerodynamically"
    assert abs(m.model_gravity_moment(0.0, p, tm)) > 0.1            # heavy foam: some gravity moment
