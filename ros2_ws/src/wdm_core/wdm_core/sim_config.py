"""Configuration of the plant simulator, validated once (no rclpy: the node only passes a dict).

``plant_sim_config(values)`` takes the plant_sim node's parameters by their
ROS names (degrees in ``*_deg`` keys, as declared) and returns a frozen
``PlantSimConfig`` in SI units, raising ``ConfigError`` naming the ROS
parameter.  ``build_plant(cfg)`` makes the ``Plant`` the node steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Mapping

from wdm_core.encoder import count_size
from wdm_core.errors import ConfigError
from wdm_core.model import PlantModel, equilibrium_phi
from wdm_core.params import load_plant_params, load_test_model
from wdm_core.plant import Plant, Realism
from wdm_core.servo import ServoParams

DEFAULT_STEP_PERIOD = 1.0 / 61.03  # s, the paper's T = 0.0164 s (61.03 Hz)

#: Plant realism parameters (plant_sim names), off by default (wdm_core.plant.Realism).
REALISM_DEFAULTS = {'turbulence_rms': 0.0, 'turbulence_bandwidth_hz': 1.0, 'encoder_jitter_counts': 0.0,
                    'noise_seed': 0}


@dataclass(frozen=True)
class PlantSimConfig:
    """The plant simulator's validated configuration (SI).

    plant_model (PlantModel), servo (ServoParams), counts_per_rev (int),
    publish_rate_hz (Hz, real-time mode), integration_rate_hz (Hz, >= 1000),
    theta0 (rad), lockstep (bool), step_period (s, lockstep), max_sim_time (s,
    0 = unlimited).
    """

    plant_model: PlantModel
    servo: ServoParams
    counts_per_rev: int
    publish_rate_hz: float
    integration_rate_hz: float
    theta0: float
    lockstep: bool
    step_period: float
    max_sim_time: float
    realism: Realism = Realism()


def _num(values: Mapping[str, Any], name: str) -> float:
    value = values[name]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ConfigError(name, f'must be a finite number, got {value!r}')
    return float(value)


def plant_sim_config(values: Mapping[str, Any]) -> PlantSimConfig:
    """Validate the plant_sim parameters (ROS names) into a PlantSimConfig; ConfigError names the parameter.

    Keys: plant_params (name or path), test_model (name or path), u_inf (m/s, 0 =
    the file's), q_inf (Pa, < 0 = derived from u_inf with the file's air
    density), inertia (kg*m^2, 0 = the file's); optional (absent or None = the parameter
    set's value, else they replace it): damping_scale (-), angle_offset_deg (deg),
    stall_enabled (bool); servo_rate_limit_deg_s,
    servo_min_deg, servo_max_deg, servo_time_constant_s, counts_per_rev,
    publish_rate_hz, integration_rate_hz, theta0_deg, lockstep, step_period_s,
    max_sim_time_s; optional (REALISM_DEFAULTS): turbulence_rms (N*m), turbulence_bandwidth_hz (Hz),
    encoder_jitter_counts (counts), noise_seed.
    """
    try:
        p = load_plant_params(str(values['plant_params']))
    except ConfigError as exc:
        raise ConfigError('plant_params', f"{values['plant_params']!r}: "
                          + (exc.message if exc.param == 'plant_params' else str(exc))) from exc
    try:
        test_model = load_test_model(str(values['test_model']))
    except ConfigError as exc:
        raise ConfigError('test_model', f"{values['test_model']!r}: "
                          + (exc.message if exc.param == 'test_model' else str(exc))) from exc

    u_inf, q_inf = _num(values, 'u_inf'), _num(values, 'q_inf')
    if u_inf < 0.0:
        raise ConfigError('u_inf', 'must be > 0 m/s, or 0 to keep the parameter file\'s speed')
    if u_inf > 0.0 or q_inf >= 0.0:
        p = p.with_airspeed(u_inf if u_inf > 0.0 else p.u_inf, q_inf if q_inf >= 0.0 else None)
    inertia = _num(values, 'inertia')
    if inertia != 0.0:
        p = replace(p, inertia=inertia)
    # Only a value actually set replaces the parameter set's (a default nobody set never does).
    if values.get('damping_scale') is not None:
        p = replace(p, damping_scale=_num(values, 'damping_scale'))
    if values.get('angle_offset_deg') is not None:
        p = replace(p, angle_offset=math.radians(_num(values, 'angle_offset_deg')))
    if values.get('stall_enabled') is not None:
        if not isinstance(values['stall_enabled'], bool):
            raise ConfigError('stall_enabled', 'must be true or false')
        p = replace(p, stall_enabled=values['stall_enabled'])
    try:
        p.validate()
    except ConfigError as exc:
        ros_name = {'angle_offset': 'angle_offset_deg'}.get(exc.param, exc.param)
        raise ConfigError(ros_name, exc.message) from exc

    servo = ServoParams(rate_limit=math.radians(_num(values, 'servo_rate_limit_deg_s')),
                        min_angle=math.radians(_num(values, 'servo_min_deg')),
                        max_angle=math.radians(_num(values, 'servo_max_deg')),
                        time_constant=_num(values, 'servo_time_constant_s'))
    try:
        servo.validate()
    except ConfigError as exc:
        ros_name = {'servo.rate_limit': 'servo_rate_limit_deg_s', 'servo.min_angle': 'servo_min_deg',
                    'servo.max_angle': 'servo_max_deg',
                    'servo.time_constant': 'servo_time_constant_s'}.get(exc.param, exc.param)
        raise ConfigError(ros_name, exc.message) from exc

    cpr = values['counts_per_rev']
    count_size(cpr)  # ConfigError('counts_per_rev', ...) unless a positive int
    publish_rate = _num(values, 'publish_rate_hz')
    if not 0.0 < publish_rate <= 10000.0:
        raise ConfigError('publish_rate_hz', 'must be in (0, 10000] Hz')
    integration_rate = _num(values, 'integration_rate_hz')
    if not 1000.0 <= integration_rate <= 1e6:
        raise ConfigError('integration_rate_hz', 'must be in [1000, 1e6] Hz (fixed-step RK4 at >= 1 kHz)')
    theta0 = math.radians(_num(values, 'theta0_deg'))
    if abs(theta0) > math.pi:
        raise ConfigError('theta0_deg', 'must be within +-180 deg')
    if not isinstance(values['lockstep'], bool):
        raise ConfigError('lockstep', 'must be true or false')
    step_period = _num(values, 'step_period_s')
    if not 1e-4 <= step_period <= 1.0:
        raise ConfigError('step_period_s', 'must be in [1e-4, 1] s')
    max_sim_time = _num(values, 'max_sim_time_s')
    if max_sim_time < 0.0:
        raise ConfigError('max_sim_time_s', 'must be >= 0 s (0 = unlimited)')
    r = {**REALISM_DEFAULTS, **{k: values[k] for k in REALISM_DEFAULTS if k in values}}
    realism = Realism(turbulence_rms=r['turbulence_rms'], turbulence_bandwidth_hz=r['turbulence_bandwidth_hz'],
                      encoder_jitter_counts=r['encoder_jitter_counts'], seed=r['noise_seed']).validate()
    return PlantSimConfig(plant_model=PlantModel(p, test_model), servo=servo, counts_per_rev=int(cpr),
                          publish_rate_hz=publish_rate, integration_rate_hz=integration_rate,
                          theta0=theta0, lockstep=values['lockstep'], step_period=step_period,
                          max_sim_time=max_sim_time, realism=realism)


def build_plant(cfg: PlantSimConfig) -> Plant:
    """The Plant for cfg: at rest at theta0 with the servo at the trim incidence (clipped to its travel)."""
    return Plant(cfg.plant_model, cfg.servo, counts_per_rev=cfg.counts_per_rev, theta0=cfg.theta0,
                 integration_rate_hz=cfg.integration_rate_hz, realism=cfg.realism)


def trim_summary(cfg: PlantSimConfig) -> str:
    """One line describing the configured rig (for the node's start-up log)."""
    p, tm = cfg.plant_model.p, cfg.plant_model.test_model
    try:
        trim = f'{math.degrees(equilibrium_phi(cfg.theta0, p, tm)):.2f} deg'
    except ValueError:
        trim = 'none'
    return (f'test_model={tm.name} u_inf={p.u_inf:.2f} m/s q_inf={p.q_inf:.1f} Pa '
            f'damping_scale={p.damping_scale:g} angle_offset={math.degrees(p.angle_offset):g} deg '
            f'stall={p.stall_enabled} J={p.inertia + tm.added_inertia:.4f} kg m^2 '
            f'theta0={math.degrees(cfg.theta0):.2f} deg trim phi={trim}')
