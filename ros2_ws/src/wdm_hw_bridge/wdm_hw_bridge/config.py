"""The bridge's configuration: its parameter schema and the validated frozen settings (no rclpy).

One declaration per parameter (:data:`SCHEMA`, wdm_core.schema); ``BridgeConfig`` is generated from it
(angles in rad, rates in rad/s, times in s: ``*_deg`` parameters become rad fields by the schema's one rule).
"""

from __future__ import annotations

from typing import Any, Mapping

from wdm_core.errors import ConfigError
from wdm_core.schema import Param, Schema

PARAMS = (
    Param('backend', 'serial', "device backend: 'serial' (USB board), 'sysfs' (Linux counter + PWM) or another "
          'in wdm_hw_bridge.backends.REGISTRY'),
    Param('autostart', False, 'go through configure and activate by itself at start-up'),
    Param('publish_rate_hz', 200.0, 'rate of polling the device and publishing /wdm/encoder', unit='Hz', min=1.0,
          max=2000.0),
    Param('diagnostics_rate_hz', 1.0, 'rate of /diagnostics', unit='Hz', min=0.1, max=50.0),
    # serial backend
    Param('serial_port', '/dev/ttyACM0', 'serial device of the board (a udev or emulator symlink is fine)'),
    Param('serial_baud', 115200, 'baud rate (USB CDC boards ignore it)', min=1200, max=4000000),
    Param('encoder_period_us', 4000, 'period of the board encoder stream', unit='us', min=250, max=100000),
    Param('board_failsafe_timeout_s', 0.25,
          'board (serial) or guard process (sysfs) drives the safe pulse after this long without host frames / '
          'servo writes', unit='s', min=0.02, max=10.0),
    Param('heartbeat_period_s', 0.05, 'host heartbeat period to the board', unit='s', min=0.005, max=1.0),
    Param('link_timeout_s', 0.5, 'no frame from the board for this long = link lost', unit='s', min=0.05, max=10.0),
    Param('reconnect_period_s', 1.0, 'retry period for reopening a lost device', unit='s', min=0.05, max=60.0),
    Param('servo_output', 'backend',
          "servo pulses from 'backend' (the board / sysfs PWM) or 'maestro' (a Pololu Maestro, compact protocol)",
                                        choices=('backend', 'maestro')),
    Param('maestro_port', '/dev/ttyACM1', "the Maestro's command port (servo_output 'maestro')"),
    Param('maestro_channel', 0, 'Maestro channel of the servo', min=0, max=23),
    # sysfs backend
    Param('sysfs_root', '/sys', 'root of the sysfs tree (tests point it at an emulated tree)'),
    Param('counter_device', 'counter0', 'counter device under bus/counter/devices'),
    Param('counter_count', 'count0', 'count of the pitch encoder in the counter device'),
    Param('wing_counter_count', '', "count of the wing encoder in the same device; '' = none"),
    Param('pwm_chip', 'pwmchip0', 'PWM chip under class/pwm'),
    Param('pwm_channel', 0, 'PWM channel of the servo', min=0, max=1023),
    Param('pwm_frequency_hz', 50.0, 'servo frame rate', unit='Hz', min=20.0, max=400.0),
    # mapping
    Param('counts_per_rev', 2048, 'pitch encoder counts per revolution (x4 decoding)', unit='counts', min=4,
          max=1 << 30),
    Param('encoder_direction', 1, '+1 or -1: sign so that positive angle is nose up', min=-1, max=1),
    Param('zero_offset_counts', 0, 'raw count at theta = 0 until zeroed by set_zero or index', unit='counts'),
    Param('wing_counts_per_rev', 4096, 'wing encoder counts per revolution', unit='counts', min=4, max=1 << 30),
    Param('wing_direction', 1, '+1 or -1 for the wing encoder', min=-1, max=1),
    Param('wing_zero_offset_counts', 0, 'raw wing count at phi = 0', unit='counts'),
    Param('servo_neutral_us', 1500.0, 'pulse width at phi = 0', unit='us', min=500.0, max=2500.0),
    Param('servo_us_per_rad', 636.62, 'pulse width change per rad of phi (negative = reversed)', unit='us/rad',
          min=-5000.0, max=5000.0),
    Param('servo_min_us', 1000.0, 'shortest pulse ever sent', unit='us', min=500.0, max=2500.0),
    Param('servo_max_us', 2000.0, 'longest pulse ever sent', unit='us', min=500.0, max=2500.0),
    # safety
    Param('phi_min_deg', -45.0, 'travel limit: lowest wing incidence commanded', unit='deg', min=-90.0, max=90.0),
    Param('phi_max_deg', 45.0, 'travel limit: highest wing incidence commanded', unit='deg', min=-90.0, max=90.0),
    Param('safe_phi_deg', 0.0, 'safe wing incidence (watchdog, e-stop, faults, release)', unit='deg', min=-90.0,
          max=90.0),
    Param('phi_slew_limit_deg_s', 400.0, 'slew-rate limit of the commanded wing incidence', unit='deg/s', min=1.0,
          max=5000.0),
    Param('command_timeout_s', 0.1, 'watchdog: no /wdm/wing_cmd for this long = servo to safe', unit='s', min=0.01,
          max=5.0),
    Param('require_zero', True, 'refuse closed-loop commands until zeroed (set_zero or index)'),
    Param('index_zero', False, 'zero at the encoder index pulse when the board reports one'),
    Param('index_angle_deg', 0.0, 'pitch angle at the index pulse', unit='deg', min=-180.0, max=180.0),
    Param('encoder_stale_s', 0.1, 'no new encoder sample for this long = encoder fault', unit='s', min=0.005, max=5.0),
    Param('max_pitch_rate_deg_s', 1000.0, 'a count change faster than this between samples = implausible jump',
          unit='deg/s', min=1.0, max=100000.0),
    Param('max_frame_errors', 5, 'this many CRC/frame/read errors within frame_error_window_s = fault', min=1,
          max=100000),
    Param('frame_error_window_s', 1.0, 'window for max_frame_errors', unit='s', min=0.01, max=60.0),
    Param('frozen_window_s', 1.0, 'frozen-encoder check window', unit='s', min=0.1, max=60.0),
    Param('frozen_phi_range_deg', 10.0,
          'output moved this much in the window with no count change = frozen; 0 disables', unit='deg', min=0.0,
              max=180.0),
    Param('safe_hold_s', 0.3, 'hold the safe pulse this long before releasing the output', unit='s', min=0.0, max=5.0),
)


def _check(cfg: Any) -> None:
    """The cross-field checks (ConfigError naming the parameter as spelled in the YAML)."""
    from .backends import REGISTRY  # the registered backends (their modules are not imported here)
    if cfg.backend not in REGISTRY:
        raise ConfigError('backend', f'must be one of {", ".join(repr(n) for n in sorted(REGISTRY))} '
                          f'(wdm_hw_bridge.backends.REGISTRY), not {cfg.backend!r}')
    for name in ('encoder_direction', 'wing_direction'):
        if getattr(cfg, name) not in (1, -1):
            raise ConfigError(name, 'must be +1 or -1')
    if abs(cfg.servo_us_per_rad) < 1.0:
        raise ConfigError('servo_us_per_rad', 'magnitude must be at least 1 us/rad')
    if not cfg.servo_min_us < cfg.servo_max_us:
        raise ConfigError('servo_min_us', 'must be below servo_max_us')
    if not cfg.servo_min_us <= cfg.servo_neutral_us <= cfg.servo_max_us:
        raise ConfigError('servo_neutral_us', 'must lie within [servo_min_us, servo_max_us]')
    if not cfg.phi_min < cfg.phi_max:
        raise ConfigError('phi_min_deg', 'must be below phi_max_deg')
    if not cfg.phi_min <= cfg.safe_phi <= cfg.phi_max:
        raise ConfigError('safe_phi_deg', 'must lie within [phi_min_deg, phi_max_deg]')
    if cfg.servo_output == 'maestro' and not cfg.maestro_port:
        raise ConfigError('maestro_port', "must name the Maestro's command port")
    if cfg.backend == 'sysfs' and cfg.servo_output == 'backend':
        period_us = 1e6 / cfg.pwm_frequency_hz
        if cfg.servo_max_us >= period_us:
            raise ConfigError('pwm_frequency_hz', f'period {period_us:.0f} us is shorter than '
                              f'servo_max_us {cfg.servo_max_us:.0f} us')
        for name in ('counter_device', 'counter_count', 'pwm_chip'):
            if not getattr(cfg, name) or '/' in getattr(cfg, name):
                raise ConfigError(name, 'must be a plain sysfs entry name such as counter0')
    elif not cfg.serial_port:
        raise ConfigError('serial_port', 'must name the board serial device')
    if cfg.board_failsafe_timeout_s <= cfg.heartbeat_period_s:
        raise ConfigError('board_failsafe_timeout_s', 'must be longer than heartbeat_period_s')
    if cfg.encoder_stale_s * 1e6 < 2 * cfg.encoder_period_us and cfg.backend == 'serial':
        raise ConfigError('encoder_stale_s', 'must be at least two encoder_period_us')


SCHEMA = Schema('hw_bridge', PARAMS, checks=(_check,), settings_name='BridgeConfig')
#: Validated bridge configuration (generated from SCHEMA): angles in rad, rates in rad/s, times in s.
BridgeConfig = SCHEMA.settings_type


def config_from_params(values: Mapping[str, Any]) -> Any:
    """The validated BridgeConfig for ``{param name: value}`` (YAML spelling, degrees); unknown names
    and invalid values raise ConfigError naming the parameter; missing names take their defaults."""
    return SCHEMA.build(values)


def defaults() -> dict[str, Any]:
    """The parameter defaults as ``{name: value}`` (YAML spelling, degrees): a view of :data:`SCHEMA`."""
    return SCHEMA.defaults()
