"""The bridge's configuration: parameter table and a validated frozen dataclass (no rclpy).

Angles in the parameters are degrees (``*_deg`` keys), converted once to rad here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Dict, Mapping, Optional, Tuple

from wdm_core.errors import ConfigError

# name, default, description, min, max   (the node turns these into wdm_ros ParamSpecs)
PARAMS: Tuple[Tuple[str, Any, str, Optional[float], Optional[float]], ...] = (
    ('backend', 'serial', "device backend: 'serial' (USB board) or 'sysfs' (Linux counter + PWM)", None, None),
    ('autostart', False, 'go through configure and activate by itself at start-up', None, None),
    ('publish_rate_hz', 200.0, 'rate of polling the device and publishing /wdm/encoder, Hz', 1.0, 2000.0),
    ('diagnostics_rate_hz', 1.0, 'rate of /diagnostics, Hz', 0.1, 50.0),
    # serial backend
    ('serial_port', '/dev/ttyACM0', 'serial device of the board (a udev or emulator symlink is fine)', None, None),
    ('serial_baud', 115200, 'baud rate (USB CDC boards ignore it)', 1200, 4000000),
    ('encoder_period_us', 4000, 'period of the board encoder stream, us', 250, 100000),
    ('board_failsafe_timeout_s', 0.25, 'board (serial) or guard process (sysfs) drives the safe pulse after this '
     'long without host frames / servo writes, s', 0.02, 10.0),
    ('heartbeat_period_s', 0.05, 'host heartbeat period to the board, s', 0.005, 1.0),
    ('link_timeout_s', 0.5, 'no frame from the board for this long = link lost, s', 0.05, 10.0),
    ('reconnect_period_s', 1.0, 'retry period for reopening a lost device, s', 0.05, 60.0),
    ('servo_output', 'backend', "servo pulses from 'backend' (the board / sysfs PWM) or 'maestro' "
     '(a Pololu Maestro, compact protocol)', None, None),
    ('maestro_port', '/dev/ttyACM1', "the Maestro's command port (servo_output 'maestro')", None, None),
    ('maestro_channel', 0, 'Maestro channel of the servo', 0, 23),
    # sysfs backend
    ('sysfs_root', '/sys', 'root of the sysfs tree (tests point it at an emulated tree)', None, None),
    ('counter_device', 'counter0', 'counter device under bus/counter/devices', None, None),
    ('counter_count', 'count0', 'count of the pitch encoder in the counter device', None, None),
    ('wing_counter_count', '', "count of the wing encoder in the same device; '' = none", None, None),
    ('pwm_chip', 'pwmchip0', 'PWM chip under class/pwm', None, None),
    ('pwm_channel', 0, 'PWM channel of the servo', 0, 1023),
    ('pwm_frequency_hz', 50.0, 'servo frame rate, Hz', 20.0, 400.0),
    # mapping
    ('counts_per_rev', 2048, 'pitch encoder counts per revolution (x4 decoding)', 4, 1 << 30),
    ('encoder_direction', 1, '+1 or -1: sign so that positive angle is nose up', -1, 1),
    ('zero_offset_counts', 0, 'raw count at theta = 0 until zeroed by set_zero or index', None, None),
    ('wing_counts_per_rev', 4096, 'wing encoder counts per revolution', 4, 1 << 30),
    ('wing_direction', 1, '+1 or -1 for the wing encoder', -1, 1),
    ('wing_zero_offset_counts', 0, 'raw wing count at phi = 0', None, None),
    ('servo_neutral_us', 1500.0, 'pulse width at phi = 0, us', 500.0, 2500.0),
    ('servo_us_per_rad', 636.62, 'pulse width change per rad of phi, us/rad (negative = reversed)',
     -5000.0, 5000.0),
    ('servo_min_us', 1000.0, 'shortest pulse ever sent, us', 500.0, 2500.0),
    ('servo_max_us', 2000.0, 'longest pulse ever sent, us', 500.0, 2500.0),
    # safety
    ('phi_min_deg', -45.0, 'travel limit: lowest wing incidence commanded, deg', -90.0, 90.0),
    ('phi_max_deg', 45.0, 'travel limit: highest wing incidence commanded, deg', -90.0, 90.0),
    ('safe_phi_deg', 0.0, 'safe wing incidence (watchdog, e-stop, faults, release), deg', -90.0, 90.0),
    ('phi_slew_limit_deg_s', 400.0, 'slew-rate limit of the commanded wing incidence, deg/s', 1.0, 5000.0),
    ('command_timeout_s', 0.1, 'watchdog: no /wdm/wing_cmd for this long = servo to safe, s', 0.01, 5.0),
    ('require_zero', True, 'refuse closed-loop commands until zeroed (set_zero or index)', None, None),
    ('index_zero', False, 'zero at the encoder index pulse when the board reports one', None, None),
    ('index_angle_deg', 0.0, 'pitch angle at the index pulse, deg', -180.0, 180.0),
    ('encoder_stale_s', 0.1, 'no new encoder sample for this long = encoder fault, s', 0.005, 5.0),
    ('max_pitch_rate_deg_s', 1000.0, 'a count change faster than this between samples = implausible jump',
     1.0, 100000.0),
    ('max_frame_errors', 5, 'this many CRC/frame/read errors within frame_error_window_s = fault', 1, 100000),
    ('frame_error_window_s', 1.0, 'window for max_frame_errors, s', 0.01, 60.0),
    ('frozen_window_s', 1.0, 'frozen-encoder check window, s', 0.1, 60.0),
    ('frozen_phi_range_deg', 10.0, 'output moved this much in the window with no count change = frozen; '
     '0 disables', 0.0, 180.0),
    ('safe_hold_s', 0.3, 'hold the safe pulse this long before releasing the output, s', 0.0, 5.0),
)


@dataclass(frozen=True)
class BridgeConfig:
    """Validated bridge configuration; angles in rad, rates in rad/s, times in s."""

    backend: str = 'serial'
    autostart: bool = False
    publish_rate_hz: float = 200.0
    diagnostics_rate_hz: float = 1.0
    serial_port: str = '/dev/ttyACM0'
    serial_baud: int = 115200
    encoder_period_us: int = 4000
    board_failsafe_timeout_s: float = 0.25
    heartbeat_period_s: float = 0.05
    link_timeout_s: float = 0.5
    reconnect_period_s: float = 1.0
    servo_output: str = 'backend'
    maestro_port: str = '/dev/ttyACM1'
    maestro_channel: int = 0
    sysfs_root: str = '/sys'
    counter_device: str = 'counter0'
    counter_count: str = 'count0'
    wing_counter_count: str = ''
    pwm_chip: str = 'pwmchip0'
    pwm_channel: int = 0
    pwm_frequency_hz: float = 50.0
    counts_per_rev: int = 2048
    encoder_direction: int = 1
    zero_offset_counts: int = 0
    wing_counts_per_rev: int = 4096
    wing_direction: int = 1
    wing_zero_offset_counts: int = 0
    servo_neutral_us: float = 1500.0
    servo_us_per_rad: float = 636.62
    servo_min_us: float = 1000.0
    servo_max_us: float = 2000.0
    phi_min: float = math.radians(-45.0)
    phi_max: float = math.radians(45.0)
    safe_phi: float = 0.0
    phi_slew_limit: float = math.radians(400.0)
    command_timeout_s: float = 0.1
    require_zero: bool = True
    index_zero: bool = False
    index_angle: float = 0.0
    encoder_stale_s: float = 0.1
    max_pitch_rate: float = math.radians(1000.0)
    max_frame_errors: int = 5
    frame_error_window_s: float = 1.0
    frozen_window_s: float = 1.0
    frozen_phi_range: float = math.radians(10.0)
    safe_hold_s: float = 0.3

    def validate(self) -> BridgeConfig:
        """Raise ConfigError naming the parameter (as spelled in the YAML) if inconsistent."""
        from .backends import REGISTRY  # the registered backends (their modules are not imported here)
        if self.backend not in REGISTRY:
            raise ConfigError('backend', f'must be one of {", ".join(repr(n) for n in sorted(REGISTRY))} '
                              f'(wdm_hw_bridge.backends.REGISTRY), not {self.backend!r}')
        for name in ('encoder_direction', 'wing_direction'):
            if getattr(self, name) not in (1, -1):
                raise ConfigError(name, 'must be +1 or -1')
        if abs(self.servo_us_per_rad) < 1.0:
            raise ConfigError('servo_us_per_rad', 'magnitude must be at least 1 us/rad')
        if not self.servo_min_us < self.servo_max_us:
            raise ConfigError('servo_min_us', 'must be below servo_max_us')
        if not self.servo_min_us <= self.servo_neutral_us <= self.servo_max_us:
            raise ConfigError('servo_neutral_us', 'must lie within [servo_min_us, servo_max_us]')
        if not self.phi_min < self.phi_max:
            raise ConfigError('phi_min_deg', 'must be below phi_max_deg')
        if not self.phi_min <= self.safe_phi <= self.phi_max:
            raise ConfigError('safe_phi_deg', 'must lie within [phi_min_deg, phi_max_deg]')
        if self.servo_output not in ('backend', 'maestro'):
            raise ConfigError('servo_output', f"must be 'backend' or 'maestro', not {self.servo_output!r}")
        if self.servo_output == 'maestro' and not self.maestro_port:
            raise ConfigError('maestro_port', "must name the Maestro's command port")
        if self.backend == 'sysfs' and self.servo_output == 'backend':
            period_us = 1e6 / self.pwm_frequency_hz
            if self.servo_max_us >= period_us:
                raise ConfigError('pwm_frequency_hz', f'period {period_us:.0f} us is shorter than '
                                  f'servo_max_us {self.servo_max_us:.0f} us')
            for name in ('counter_device', 'counter_count', 'pwm_chip'):
                if not getattr(self, name) or '/' in getattr(self, name):
                    raise ConfigError(name, 'must be a plain sysfs entry name such as counter0')
        elif not self.serial_port:
            raise ConfigError('serial_port', 'must name the board serial device')
        if self.board_failsafe_timeout_s <= self.heartbeat_period_s:
            raise ConfigError('board_failsafe_timeout_s', 'must be longer than heartbeat_period_s')
        if self.encoder_stale_s * 1e6 < 2 * self.encoder_period_us and self.backend == 'serial':
            raise ConfigError('encoder_stale_s', 'must be at least two encoder_period_us')
        return self


_DEG_KEYS = {'phi_min_deg': 'phi_min', 'phi_max_deg': 'phi_max', 'safe_phi_deg': 'safe_phi',
             'phi_slew_limit_deg_s': 'phi_slew_limit', 'index_angle_deg': 'index_angle',
             'max_pitch_rate_deg_s': 'max_pitch_rate', 'frozen_phi_range_deg': 'frozen_phi_range'}


def defaults() -> Dict[str, Any]:
    """The parameter defaults as ``{name: value}`` (YAML spelling, degrees)."""
    return {name: default for name, default, *_ in PARAMS}


def config_from_params(values: Mapping[str, Any]) -> BridgeConfig:
    """Build and validate a BridgeConfig from ``{param name: value}`` (YAML spelling, degrees).

    Unknown names raise ConfigError; missing names take their defaults.
    """
    merged = defaults()
    table = {name: (default, lo, hi) for name, default, _, lo, hi in PARAMS}
    for name, value in values.items():
        if name not in merged:
            raise ConfigError(name, 'unknown parameter of hw_bridge')
        default, lo, hi = table[name]
        if isinstance(default, bool) != isinstance(value, bool) or \
                (isinstance(default, str) != isinstance(value, str)) or \
                (isinstance(default, int) and not isinstance(default, bool) and not isinstance(value, int)):
            raise ConfigError(name, f'must be of type {type(default).__name__}, got {value!r}')
        if isinstance(default, float):
            value = float(value)
            if not math.isfinite(value):
                raise ConfigError(name, f'must be finite, got {value!r}')
        if lo is not None and value < lo or hi is not None and value > hi:
            raise ConfigError(name, f'must be within [{lo:g}, {hi:g}], got {value!r}')
        merged[name] = value
    kwargs: Dict[str, Any] = {}
    known = {f.name: f.type for f in fields(BridgeConfig)}
    for name, value in merged.items():
        if name in _DEG_KEYS:
            kwargs[_DEG_KEYS[name]] = math.radians(float(value))
        else:
            kwargs[name] = value
    for name in kwargs:
        assert name in known, name
    return BridgeConfig(**kwargs).validate()
