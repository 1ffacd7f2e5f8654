"""Configuration of the plant simulator, validated once (no rclpy: the node only passes a dict).

``plant_sim_config(values)`` takes the plant_sim node's parameters by their
ROS names (degrees in ``*_deg`` keys, as declared) and returns a frozen
``PlantSimConfig`` in SI units, raising ``ConfigError`` naming the ROS
parameter.  ``build_plant(cfg)`` makes the ``Plant`` the node steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from wdm_core import servo as servo_model
from wdm_core.encoder import count_size
from wdm_core.errors import ConfigError
from wdm_core.model import PlantModel, equilibrium_phi
from wdm_core.params import load_plant_params, load_test_model
from wdm_core.plant import Plant, Realism
from wdm_core.schema import Param, Schema
from wdm_core.servo import ServoParams

DEFAULT_STEP_PERIOD = 1.0 / 61.03  # s, the paper's T = 0.0164 s (61.03 Hz)

#: The plant_sim node's parameters: one declaration each (wdm_core.schema); all read-only.  A parameter that
#: replaces a value of the plant parameter set (``plant_params``) is either declared unset (damping_scale,
#: angle_offset_deg, stall_enabled: unset = the set's value) or has an explicit "the file's" value (u_inf 0,
#: q_inf < 0, inertia 0), so a default nobody set never replaces the data file's value.
PARAMS: tuple[Param, ...] = (
    Param('plant_params', 'table1', 'plant parameter set: wdm_core data name (table1, experiment, validation_fig4) '
          'or a YAML path'),
    Param('test_model', 'none', 'test model: none, delta_wing, f18, or a YAML path'),
    Param('u_inf', 0.0, "tunnel speed (0 = the parameter file's)", unit='m/s', min=0.0, max=100.0),
    Param('q_inf', -1.0, "dynamic pressure (< 0 = from u_inf with the file's air density)", unit='Pa',
          min=-1.0, max=10000.0),
    Param('inertia', 0.0, "manipulator inertia J (0 = the file's value)", unit='kg*m^2', min=0.0, max=100.0),
    Param('damping_scale', None, "scale on the induced angle alpha_i (paper Figs. 4-5: 1.5); unset = the parameter "
          "set's value", kind='float', min=0.0, max=10.0),
    Param('angle_offset_deg', None, "offset added to the measured pitch angle (paper: 0.47); unset = the parameter "
          "set's value", kind='float', unit='deg', min=-10.0, max=10.0),
    Param('stall_enabled', None, "NACA 0012 stall model (false = linear lift); unset = the parameter set's value",
          kind='bool'),
    *servo_model.PARAMS,
    Param('counts_per_rev', 2048, 'pitch encoder counts per revolution', unit='counts', min=1, max=1 << 30),
    Param('publish_rate_hz', 61.03, 'encoder publish rate in real-time mode', unit='Hz', min=0.1, max=10000.0),
    Param('integration_rate_hz', 1000.0, 'minimum RK4 sub-step rate (fixed-step RK4 at >= 1 kHz)', unit='Hz',
          min=1000.0, max=1e6),
    Param('theta0_deg', 0.0, 'initial pitch angle (at rest, servo trimmed)', unit='deg', min=-180.0, max=180.0),
    Param('lockstep', False, 'lockstep sim-time mode: publish /clock, one step per command'),
    Param('step_period_s', DEFAULT_STEP_PERIOD, 'lockstep step period', unit='s', min=1e-4, max=1.0),
    Param('max_sim_time_s', 0.0, 'end the run (exit 0) at this sim time (0 = unlimited)', unit='s', min=0.0, max=1e7),
    Param('ready_wait_for', '', 'lockstep: comma-separated node names (e.g. adaptive_controller,wdm_bag_recorder) '
          'whose start-up announcement on /wdm/ready the first sample waits for, matched in both directions '
          '(wdm_ros.readiness); empty = start at once'),
    Param('turbulence_rms', 0.0, 'turbulence torque RMS (first-order Gauss-Markov; 0 = off)', unit='N*m',
          min=0.0, max=100.0),
    Param('turbulence_bandwidth_hz', 1.0, 'turbulence torque corner frequency', unit='Hz', min=1e-3, max=1000.0),
    Param('encoder_jitter_counts', 0.0, 'Gaussian encoder jitter (standard deviation) added before quantization '
          '(0 = off)', unit='counts', min=0.0, max=1000.0),
    Param('noise_seed', 0, 'seed of the turbulence and jitter draws (same seed, same run)', min=0, max=2**31 - 1),
)
SCHEMA = Schema('plant_sim', PARAMS, settings_name='PlantSimSettings')
#: Plant realism parameters (plant_sim names) and their defaults, off (a view of :data:`PARAMS`).
REALISM_DEFAULTS = {p.name: p.default for p in PARAMS
                    if p.name in ('turbulence_rms', 'turbulence_bandwidth_hz', 'encoder_jitter_counts', 'noise_seed')}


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


def plant_sim_config(values: Any) -> PlantSimConfig:
    """Validate the plant_sim parameters (ROS names, :data:`PARAMS`; missing = default, None = unset; or the
    node's validated settings, ``SCHEMA.settings_type``) into a PlantSimConfig; ConfigError names the parameter.

    plant_params / test_model: a data name or a path; u_inf (m/s, 0 = the file's), q_inf (Pa, < 0 = derived
    from u_inf with the file's air density), inertia (kg*m^2, 0 = the file's); damping_scale, angle_offset_deg,
    stall_enabled: unset = the parameter set's value, else they replace it.
    """
    s = values if isinstance(values, SCHEMA.settings_type) else SCHEMA.build(values)
    try:
        p = load_plant_params(s.plant_params)
    except ConfigError as exc:
        raise ConfigError('plant_params', f"{s.plant_params!r}: "
                          + (exc.message if exc.param == 'plant_params' else str(exc))) from exc
    try:
        test_model = load_test_model(s.test_model)
    except ConfigError as exc:
        raise ConfigError('test_model', f"{s.test_model!r}: "
                          + (exc.message if exc.param == 'test_model' else str(exc))) from exc
    if s.u_inf > 0.0 or s.q_inf >= 0.0:
        p = p.with_airspeed(s.u_inf if s.u_inf > 0.0 else p.u_inf, s.q_inf if s.q_inf >= 0.0 else None)
    if s.inertia != 0.0:
        p = replace(p, inertia=s.inertia)
    # Only a value actually set replaces the parameter set's (a default nobody set never does).
    if s.damping_scale is not None:
        p = replace(p, damping_scale=s.damping_scale)
    if s.angle_offset is not None:
        p = replace(p, angle_offset=s.angle_offset)
    if s.stall_enabled is not None:
        p = replace(p, stall_enabled=s.stall_enabled)
    try:
        p.validate()
    except ConfigError as exc:
        ros_name = {'angle_offset': 'angle_offset_deg'}.get(exc.param, exc.param)
        raise ConfigError(ros_name, exc.message) from exc
    servo = ServoParams(rate_limit=s.servo_rate_limit, min_angle=s.servo_min, max_angle=s.servo_max,
                        time_constant=s.servo_time_constant_s).validate()   # ConfigErrors name servo_* params
    count_size(s.counts_per_rev)  # ConfigError('counts_per_rev', ...) unless a positive int
    realism = Realism(turbulence_rms=s.turbulence_rms, turbulence_bandwidth_hz=s.turbulence_bandwidth_hz,
                      encoder_jitter_counts=s.encoder_jitter_counts, seed=s.noise_seed).validate()
    return PlantSimConfig(plant_model=PlantModel(p, test_model), servo=servo, counts_per_rev=s.counts_per_rev,
                          publish_rate_hz=s.publish_rate_hz, integration_rate_hz=s.integration_rate_hz,
                          theta0=s.theta0, lockstep=s.lockstep, step_period=s.step_period_s,
                          max_sim_time=s.max_sim_time_s, realism=realism)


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
