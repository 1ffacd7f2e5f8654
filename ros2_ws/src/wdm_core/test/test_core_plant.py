"""Tests of the servo, the encoder, the Plant stepper and the plant simulator's configuration."""

import math
from dataclasses import replace

import pytest

from wdm_core import model as m
from wdm_core.encoder import angle_to_counts, count_size, counts_to_angle, quantize
from wdm_core.errors import ConfigError
from wdm_core.params import load_plant_params, load_test_model
from wdm_core.plant import Plant
from wdm_core.servo import Servo, servo_params
from wdm_core.sim_config import DEFAULT_STEP_PERIOD, build_plant, plant_sim_config

DEG = math.pi / 180.0
T1 = load_plant_params('table1')
NONE = load_test_model('none')
T = 1.0 / 61.03


# -- encoder -------------------------------------------------------------------

def test_encoder_quantization():
    step = 2 * math.pi / 2048
    assert count_size(2048) == step and math.degrees(step) == pytest.approx(0.17578125)
    for k in (-2048, -5, -1, 0, 1, 7, 1023):
        assert angle_to_counts(counts_to_angle(k, 2048), 2048) == k
    for theta in (0.001, -0.001, 0.3, -0.7, 1.234567):
        q = quantize(theta, 2048)
        assert abs(q - theta) <= step / 2 + 1e-15   # the paper's +-0.088 deg
    assert angle_to_counts(0.49 * step, 2048) == 0
    assert angle_to_counts(0.51 * step, 2048) == 1
    assert angle_to_counts(-0.51 * step, 2048) == -1
    assert angle_to_counts(0.5 * step, 2048) == 1 and angle_to_counts(2.5 * step, 2048) == 3  # ties up
    assert angle_to_counts(0.0, 2048, zero_offset_counts=100) == 100
    assert counts_to_angle(105, 2048, zero_offset_counts=100) == pytest.approx(5 * step)
    for bad in (0, -2048, 2048.0, True):
        with pytest.raises(ConfigError) as info:
            angle_to_counts(0.1, bad)
        assert info.value.param == 'counts_per_rev'


def test_one_rounding_rule_for_every_count():
    """nearest_count (ties up) is the plant encoder's rule (and the bridge's: wdm_hw_bridge/test/test_hw_mapping.py);
    Python's round() would send 0.5 and 2.5 down."""
    from wdm_core.encoder import nearest_count
    assert [nearest_count(x) for x in (0.5, 1.5, 2.5, -0.5, -1.5, 0.49, -0.51)] == [1, 2, 3, 0, -1, 0, -1]
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError, match='finite'):
            nearest_count(bad)
    step = 2 * math.pi / 2048
    for k in (0.5, 2.5, -1.5, 7.25):
        assert angle_to_counts(k * step, 2048) == nearest_count(k)


# -- servo ---------------------------------------------------------------------

def test_servo_first_order_lag():
    tau = 0.02
    servo = Servo(replace(servo_params(), rate_limit=100.0, time_constant=tau), phi0=0.0)  # rate limit out of reach
    dt, target = 1e-3, 0.2
    for _ in range(30):
        servo.step(target, dt)
    assert servo.phi == pytest.approx(target * (1 - math.exp(-0.03 / tau)), rel=1e-6)


def test_servo_rate_limit_and_travel():
    params = servo_params({'servo_rate_limit_deg_s': 400.0, 'servo_time_constant_s': 0.02})
    servo = Servo(params, phi0=0.0)
    dt = 1e-3
    prev = servo.phi
    for _ in range(400):
        phi = servo.step(math.radians(80.0), dt)    # beyond the +-45 deg travel
        assert phi - prev <= params.rate_limit * dt + 1e-15
        assert phi <= params.max_angle
        prev = phi
    assert servo.phi == pytest.approx(params.max_angle, abs=1e-6)
    # far from the target the servo moves at exactly the rate limit
    s2 = Servo(params, phi0=params.min_angle)
    s2.step(params.max_angle, dt)
    assert s2.phi - params.min_angle == pytest.approx(params.rate_limit * dt, rel=1e-12)
    # ideal servo (no lag): jumps, rate-limited
    s3 = Servo(replace(params, time_constant=0.0), phi0=0.0)
    assert s3.step(0.001, dt) == 0.001
    assert s3.step(1.0, dt) == pytest.approx(0.001 + params.rate_limit * dt)
    assert Servo(params, phi0=2.0).phi == params.max_angle


@pytest.mark.parametrize('kwargs, param', [
    ({'rate_limit': 0.0}, 'servo_rate_limit_deg_s'),
    ({'time_constant': -0.1}, 'servo_time_constant_s'),
    ({'min_angle': 0.5, 'max_angle': 0.1}, 'servo_min_deg'),
    ({'rate_limit': float('nan')}, 'servo_rate_limit_deg_s'),
])
def test_servo_validation(kwargs, param):
    with pytest.raises(ConfigError) as info:
        replace(servo_params(), **kwargs).validate()
    assert info.value.param == param


# -- plant ---------------------------------------------------------------------

def _run(plant: Plant, commands, period=T):
    samples = []
    for k, phi in enumerate(commands):
        plant.advance(phi, (k + 1) * period)
        samples.append(plant.sample())
    return samples


def _commands(n=300):
    return [math.radians(-5.0 + 15.0 * math.sin(0.05 * k) + 4.0 * math.sin(0.31 * k)) for k in range(n)]


def test_plant_is_deterministic_bit_for_bit():
    pm = m.PlantModel(load_plant_params('experiment'), load_test_model('delta_wing'))
    a = _run(Plant(pm, servo_params()), _commands())
    b = _run(Plant(pm, servo_params()), _commands())
    assert a == b   # dataclass equality: every float identical
    assert len({s.counts for s in a}) > 20


def test_plant_starts_at_rest_in_trim_and_settles_at_equilibrium():
    pm = m.PlantModel(T1, NONE)
    plant = Plant(pm, servo_params(), theta0=10 * DEG)
    assert plant.servo.phi == pytest.approx(m.equilibrium_phi(10 * DEG, T1))
    _run(plant, [plant.last_command] * 61)
    assert plant.theta == pytest.approx(10 * DEG, abs=1e-9)
    phi = -12 * DEG
    plant2 = Plant(pm, servo_params())
    for k in range(1, 61 * 15):
        plant2.advance(phi, k * T)
    theta_eq = m.equilibrium_theta(phi, T1)
    assert plant2.theta == pytest.approx(theta_eq, abs=1e-4)
    s = plant2.sample()
    assert s.counts == angle_to_counts(theta_eq, 2048)
    assert s.theta_measured == pytest.approx(quantize(theta_eq, 2048))
    assert s.phi_measured == pytest.approx(phi, abs=1e-12)


def test_free_oscillation_matches_linearization():
    """Released 2 deg off trim with phi held: the oscillation frequency is the linearized omega_d."""
    pm = m.PlantModel(T1, NONE)
    theta_eq = 15 * DEG
    phi = m.equilibrium_phi(theta_eq, T1)
    plant = Plant(pm, servo_params(), theta0=theta_eq + 2 * DEG, phi0=phi)
    crossings, prev, dt = [], plant.theta - theta_eq, 1e-3
    for k in range(1, 4001):
        plant.advance(phi, k * dt)
        cur = plant.theta - theta_eq
        if prev < 0.0 <= cur:
            crossings.append(k * dt - dt * cur / (cur - prev))
        prev = cur
    omega_n, zeta = m.natural_frequency_damping(theta_eq, T1)
    period = (crossings[-1] - crossings[0]) / (len(crossings) - 1)
    assert 2 * math.pi / period == pytest.approx(omega_n * math.sqrt(1 - zeta ** 2), rel=0.01)


def test_no_wind_pendulum_period():
    p = replace(T1, q_inf=0.0)
    plant = Plant(m.PlantModel(p, NONE), servo_params(), theta0=61 * DEG, phi0=0.0)
    crossings, prev, dt = [], plant.theta - 60 * DEG, 1e-3
    for k in range(1, 6001):
        plant.advance(0.0, k * dt)
        cur = plant.theta - 60 * DEG
        if prev < 0.0 <= cur:
            crossings.append(k * dt)
        prev = cur
    period = (crossings[-1] - crossings[0]) / (len(crossings) - 1)
    assert period == pytest.approx(2 * math.pi / math.sqrt(0.607 * 9.81 * 0.315 / 0.1), rel=2e-3)


def test_integration_converges():
    pm = m.PlantModel(T1, NONE)
    coarse = _run(Plant(pm, servo_params(), integration_rate_hz=1000.0), _commands(200))[-1]
    fine = _run(Plant(pm, servo_params(), integration_rate_hz=16000.0), _commands(200))[-1]
    assert coarse.theta_true == pytest.approx(fine.theta_true, abs=1e-5)


def test_angle_offset_applies_to_the_measured_angle_only():
    p = load_plant_params('validation_fig4')
    plant = Plant(m.PlantModel(p, NONE), servo_params(), theta0=0.0)
    s = plant.sample()
    assert s.theta_true == 0.0
    assert s.counts == angle_to_counts(0.47 * DEG, 2048) == 3
    assert s.theta_measured == pytest.approx(quantize(0.47 * DEG, 2048))


def test_plant_rejects_bad_inputs():
    plant = Plant(m.PlantModel(T1, NONE), servo_params())
    with pytest.raises(ValueError):
        plant.advance(float('nan'), 0.1)
    plant.advance(0.1, 0.1)
    with pytest.raises(ValueError):
        plant.advance(0.1, 0.05)
    with pytest.raises(ConfigError) as info:
        Plant(m.PlantModel(T1, NONE), servo_params(), integration_rate_hz=500.0)
    assert info.value.param == 'integration_rate_hz'
    with pytest.raises(ConfigError) as info:
        Plant(m.PlantModel(T1, NONE), servo_params(), counts_per_rev=0)
    assert info.value.param == 'counts_per_rev'


# -- plant_sim configuration ---------------------------------------------------

DEFAULTS = {
    'plant_params': 'table1', 'test_model': 'none', 'u_inf': 0.0, 'q_inf': -1.0, 'inertia': 0.0,
    'damping_scale': 1.0, 'angle_offset_deg': 0.0, 'stall_enabled': False,
    'servo_rate_limit_deg_s': 400.0, 'servo_min_deg': -45.0, 'servo_max_deg': 45.0,
    'servo_time_constant_s': 0.02, 'counts_per_rev': 2048, 'publish_rate_hz': 61.03,
    'integration_rate_hz': 1000.0, 'theta0_deg': 0.0, 'lockstep': False,
    'step_period_s': DEFAULT_STEP_PERIOD, 'max_sim_time_s': 0.0,
}


def test_plant_sim_config_defaults_and_overrides():
    cfg = plant_sim_config(DEFAULTS)
    assert cfg.plant_model.p == T1 and cfg.plant_model.test_model == NONE
    cfg = plant_sim_config({**DEFAULTS, 'u_inf': 18.4, 'test_model': 'f18', 'damping_scale': 1.5,
                            'angle_offset_deg': 0.47})
    p = cfg.plant_model.p
    assert p.q_inf == pytest.approx(201.8, abs=0.05) and p.damping_scale == 1.5
    assert p.angle_offset == pytest.approx(0.47 * DEG) and cfg.plant_model.test_model.name == 'f18'
    assert plant_sim_config({**DEFAULTS, 'q_inf': 0.0}).plant_model.p.q_inf == 0.0
    plant = build_plant(cfg)
    assert plant.servo.phi == pytest.approx(m.equilibrium_phi(0.0, p, cfg.plant_model.test_model))


# The parameters a plant parameter set also holds: only a value actually set replaces the set's.
UNSET = {k: v for k, v in DEFAULTS.items() if k not in ('damping_scale', 'angle_offset_deg', 'stall_enabled')}


@pytest.mark.parametrize('unset', [None, 'absent'])
def test_plant_params_values_are_not_replaced_by_unset_parameters(unset, tmp_path):
    def values(**kw):
        extra = {} if unset == 'absent' else dict.fromkeys(('damping_scale', 'angle_offset_deg',
                                                            'stall_enabled'))
        return {**UNSET, **extra, **kw}
    # plant_params: experiment alone runs with the experiment set's damping scale 1.5 (issue 13)
    p = plant_sim_config(values(plant_params='experiment')).plant_model.p
    assert p.damping_scale == 1.5 and p.angle_offset == 0.0 and p.u_inf == 18.4
    p = plant_sim_config(values(plant_params='validation_fig4')).plant_model.p
    assert p.damping_scale == 1.5 and p.angle_offset == pytest.approx(0.47 * DEG)
    path = tmp_path / 'stall.yaml'
    path.write_text('base: table1\nstall_enabled: true\n')
    assert plant_sim_config(values(plant_params=str(path))).plant_model.p.stall_enabled is True
    assert plant_sim_config(values()).plant_model.p == T1


def test_plant_params_values_are_replaced_by_set_parameters(tmp_path):
    path = tmp_path / 'stall.yaml'
    path.write_text('base: table1\nstall_enabled: true\n')
    cfg = plant_sim_config({**UNSET, 'plant_params': 'experiment', 'damping_scale': 1.0})
    assert cfg.plant_model.p.damping_scale == 1.0
    cfg = plant_sim_config({**UNSET, 'plant_params': 'experiment', 'damping_scale': 0.0})
    assert cfg.plant_model.p.damping_scale == 0.0          # 0 is a value, not "unset"
    p = plant_sim_config({**UNSET, 'plant_params': 'validation_fig4', 'angle_offset_deg': 0.0}).plant_model.p
    assert p.angle_offset == 0.0 and p.damping_scale == 1.5
    p = plant_sim_config({**UNSET, 'plant_params': str(path), 'stall_enabled': False}).plant_model.p
    assert p.stall_enabled is False
    with pytest.raises(ConfigError) as info:
        plant_sim_config({**UNSET, 'plant_params': 'experiment', 'stall_enabled': 'yes'})
    assert info.value.param == 'stall_enabled'


@pytest.mark.parametrize('key, value', [
    ('inertia', -0.1), ('damping_scale', float('nan')), ('counts_per_rev', 0),
    ('test_model', 'x29'), ('plant_params', 'table9'), ('servo_min_deg', 50.0),
    ('servo_rate_limit_deg_s', 0.0), ('integration_rate_hz', 100.0), ('u_inf', -3.0),
    ('step_period_s', 0.0), ('max_sim_time_s', -1.0), ('angle_offset_deg', 30.0),
])
def test_plant_sim_config_names_the_bad_parameter(key, value):
    with pytest.raises(ConfigError) as info:
        plant_sim_config({**DEFAULTS, key: value})
    assert info.value.param == key
