"""Safety logic with the time passed in: watchdog, travel and slew limits, latched e-stop,
encoder faults (error bursts, stale data, implausible jumps, frozen counts), zeroing,
mapping and the configuration checks."""

import math

import pytest

from wdm_core.errors import ConfigError
from wdm_hw_bridge.config import BridgeConfig, config_from_params
from wdm_hw_bridge.mapping import EncoderMap, ServoMap, unwrap_delta
from wdm_hw_bridge.safety import Supervisor

DEG = math.pi / 180.0


def make(**overrides):
    params = {'require_zero': False, 'frozen_phi_range_deg': 0.0}
    params.update(overrides)
    cfg = config_from_params(params)
    sup = Supervisor(cfg)
    sup.start(0.0)
    sup.encoder_samples([(0.0, 100)])
    sup.enable_output(0.0)
    return sup


def feed(sup, t0, t1, dt=0.005, counts=100, cmd=None):
    """Samples and update() every dt from t0 to t1; returns the last output phi."""
    t = t0
    out = None
    while t <= t1 + 1e-12:
        sup.encoder_samples([(t, counts)])
        if cmd is not None:
            sup.command(t, cmd)
        out = sup.update(t)
        t += dt
    return out


def test_watchdog_returns_to_safe_when_commands_stop():
    sup = make(command_timeout_s=0.1, phi_slew_limit_deg_s=5000.0, safe_phi_deg=0.0)
    assert feed(sup, 0.0, 0.5, cmd=20 * DEG) == pytest.approx(20 * DEG)
    assert not sup.watchdog_tripped
    assert feed(sup, 0.505, 0.59) == pytest.approx(20 * DEG)        # within the timeout: holds
    out = feed(sup, 0.595, 0.7)                                     # past it: back to safe
    assert sup.watchdog_tripped and out == pytest.approx(0.0)
    assert sup.stats['watchdog_trips'] == 1
    sup.command(0.705, 10 * DEG)                                    # a new command re-arms it
    assert not sup.watchdog_tripped and sup.update(0.71) == pytest.approx(10 * DEG)


def test_travel_limits_clip_and_count():
    sup = make(phi_min_deg=-30.0, phi_max_deg=25.0, phi_slew_limit_deg_s=5000.0)
    assert feed(sup, 0.0, 0.2, cmd=60 * DEG) == pytest.approx(25 * DEG)
    assert feed(sup, 0.205, 0.4, cmd=-60 * DEG) == pytest.approx(-30 * DEG)
    assert sup.stats['commands_clipped'] > 0
    ok, reason = sup.command(0.41, float('nan'))
    assert not ok and 'finite' in reason


def test_slew_rate_limit():
    sup = make(phi_slew_limit_deg_s=100.0, command_timeout_s=1.0)
    outs = []
    t = 0.0
    sup.command(0.0, 40 * DEG)
    while t < 0.5:
        t += 0.01
        sup.encoder_samples([(t, 100)])
        outs.append(sup.update(t))
    steps = [b - a for a, b in zip([0.0] + outs, outs)]
    assert max(steps) <= 100 * DEG * 0.01 + 1e-12
    assert outs[19] == pytest.approx(20 * DEG)          # 0.2 s at 100 deg/s
    assert outs[-1] == pytest.approx(40 * DEG)


def test_estop_latches_until_reset():
    sup = make(phi_slew_limit_deg_s=5000.0, command_timeout_s=5.0)
    feed(sup, 0.0, 0.1, cmd=15 * DEG)
    sup.estop('operator')
    out = feed(sup, 0.105, 0.3, cmd=15 * DEG)                      # commands keep coming: refused
    assert out == pytest.approx(0.0)
    assert sup.refusals['e-stop latched'] > 0
    ok, _ = sup.command(0.31, 15 * DEG)
    assert not ok
    ok, msg = sup.reset(0.31)
    assert ok, msg
    assert feed(sup, 0.315, 0.4, cmd=15 * DEG) == pytest.approx(15 * DEG)


def test_reset_refused_while_encoder_stale():
    sup = make(encoder_stale_s=0.05)
    sup.estop('operator')
    sup.update(0.2)                      # no samples since t = 0: stale
    ok, msg = sup.reset(0.2)
    assert not ok and 'fresh' in msg
    assert sup.fault.startswith('stale data')


def test_stale_encoder_is_a_fault_and_servo_goes_safe():
    sup = make(encoder_stale_s=0.05, phi_slew_limit_deg_s=5000.0, command_timeout_s=5.0)
    feed(sup, 0.0, 0.1, cmd=10 * DEG)
    assert sup.fault is None
    assert sup.update(0.14) == pytest.approx(10 * DEG)            # 40 ms without a sample: fine
    assert sup.update(0.2) == pytest.approx(0.0)                  # 100 ms: fault, safe
    assert sup.fault.startswith('stale data')
    assert sup.encoder_samples([(0.21, 100)]) == [False]          # no publishing while latched
    ok, _ = sup.reset(0.21)
    assert ok and sup.encoder_samples([(0.22, 100)]) == [True]


def test_implausible_jump():
    sup = make(max_pitch_rate_deg_s=500.0)
    # 500 deg/s over 5 ms = 2.5 deg = 14.2 counts (+2 margin): 15 ok, 40 not
    assert sup.encoder_samples([(0.005, 115)]) == [True]
    assert sup.fault is None
    assert sup.encoder_samples([(0.010, 155)]) == [False]
    assert sup.fault.startswith('implausible jump')
    assert sup.update(0.011) == pytest.approx(0.0)


def test_frame_error_burst_is_a_fault_single_errors_are_not():
    sup = make(max_frame_errors=3, frame_error_window_s=1.0)
    sup.frame_errors(0.0, 1)
    sup.frame_errors(1.5, 1)
    sup.frame_errors(3.0, 1)
    assert sup.fault is None
    sup.frame_errors(3.1, 1)
    sup.frame_errors(3.2, 1)
    assert sup.fault.startswith('frame errors')


def test_frozen_encoder_while_output_moves():
    sup = make(frozen_phi_range_deg=5.0, frozen_window_s=0.5, phi_slew_limit_deg_s=100.0, command_timeout_s=5.0)
    t = 0.0
    while t < 2.0 and sup.fault is None:
        t += 0.01
        sup.encoder_samples([(t, 100)])
        sup.command(t, 20 * DEG * math.sin(2 * math.pi * t))
        sup.update(t)
    assert sup.fault is not None and sup.fault.startswith('frozen encoder')
    # the same motion with counts that change is fine
    sup2 = make(frozen_phi_range_deg=5.0, frozen_window_s=0.5, phi_slew_limit_deg_s=100.0, command_timeout_s=5.0)
    t = 0.0
    while t < 2.0:
        t += 0.01
        sup2.encoder_samples([(t, 100 + int(10 * math.sin(2 * math.pi * t)))])
        sup2.command(t, 20 * DEG * math.sin(2 * math.pi * t))
        sup2.update(t)
    assert sup2.fault is None
    # a step just now, before the rig could respond, is not a frozen encoder
    sup3 = make(frozen_phi_range_deg=5.0, frozen_window_s=1.0, phi_slew_limit_deg_s=400.0, command_timeout_s=5.0)
    feed(sup3, 0.0, 1.5)
    feed(sup3, 1.505, 1.9, cmd=-20 * DEG)
    assert sup3.fault is None
    feed(sup3, 1.905, 2.2, cmd=-20 * DEG)          # 0.7 s after the step and still no count: frozen
    assert sup3.fault is not None and sup3.fault.startswith('frozen encoder')


def test_require_zero_refuses_commands():
    sup = make(require_zero=True)
    ok, reason = sup.command(0.0, 0.1)
    assert not ok and 'zero' in reason
    sup.zeroed = True
    assert sup.command(0.0, 0.1)[0]


def test_release_holds_safe_then_disables():
    sup = make(safe_hold_s=0.2, phi_slew_limit_deg_s=100.0, command_timeout_s=5.0, safe_phi_deg=5.0)
    feed(sup, 0.0, 0.5, cmd=-20 * DEG)
    sup.begin_release(0.5)
    t = 0.5
    while not sup.release_done(t):
        t += 0.01
        sup.encoder_samples([(t, 100)])
        out = sup.update(t)
        assert out is not None
        assert t < 2.0
    assert out == pytest.approx(5 * DEG)
    assert t >= 0.5 + 0.25        # 25 deg at 100 deg/s, and at least safe_hold_s
    assert sup.update(t + 0.01) is None
    assert not sup.command(t, 0.0)[0]


def test_mapping_round_trips():
    enc = EncoderMap(2048, -1, 0)
    off = enc.zero_at(5000, 10 * DEG)
    assert enc.angle(5000) == pytest.approx(10 * DEG, abs=math.pi / 2048)
    assert off == 5000 + round(10 * DEG * 2048 / (2 * math.pi))
    assert enc.counts(enc.angle(4321)) == 4321
    servo = ServoMap(1500.0, 636.62, 1000.0, 2000.0)
    assert servo.pulse_us(0.0) == 1500.0
    assert servo.pulse_us(math.pi / 4) == pytest.approx(2000.0, abs=0.01)
    assert servo.pulse_us(1.0) == 2000.0 and servo.pulse_us(-1.0) == 1000.0
    assert servo.phi(servo.pulse_us(0.3)) == pytest.approx(0.3)
    assert unwrap_delta(2, 65534, 65536) == 4 and unwrap_delta(65534, 2, 65536) == -4


@pytest.mark.parametrize('params, name', [
    ({'backend': 'can'}, 'backend'), ({'servo_min_us': 2100.0}, 'servo_min_us'),
    ({'servo_neutral_us': 900.0}, 'servo_neutral_us'), ({'phi_min_deg': 50.0}, 'phi_min_deg'),
    ({'safe_phi_deg': 60.0}, 'safe_phi_deg'), ({'encoder_direction': 0}, 'encoder_direction'),
    ({'servo_max_us': 2600.0}, 'servo_max_us'), ({'counts_per_rev': 2048.5}, 'counts_per_rev'),
    ({'require_zero': 1}, 'require_zero'), ({'command_timeout_s': float('nan')}, 'command_timeout_s'),
    ({'backend': 'sysfs', 'pwm_frequency_hz': 400.0, 'servo_max_us': 2500.0}, 'pwm_frequency_hz'),
    ({'backend': 'sysfs', 'counter_device': '../x'}, 'counter_device'),
    ({'servo_us_per_rad': 0.0}, 'servo_us_per_rad'), ({'bogus': 1}, 'bogus')])
def test_invalid_config_names_the_parameter(params, name):
    with pytest.raises(ConfigError) as err:
        config_from_params(params)
    assert err.value.param == name


def test_defaults_agree():
    assert config_from_params({}) == BridgeConfig()
