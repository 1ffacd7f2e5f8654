"""The sysfs backend against the emulated counter + PWM tree (real files, the emulator plays the kernel)."""

import math
import os
import time

import pytest
from hw_harness import SERVO, EmulatorThread, faults, make_rig, run_for

from wdm_hw_bridge.backends.base import BackendError
from wdm_hw_bridge.backends.sysfs import SysfsBackend
from wdm_hw_bridge.config import config_from_params
from wdm_hw_bridge.emulator.sysfs_tree import SysfsTree


def setup(tmp_path, rig_kw=None, tree_kw=None, **params):
    rig = make_rig(**(rig_kw or {}))
    tree = SysfsTree(rig, SERVO, str(tmp_path), faults(), **(tree_kw or {}))
    emu = EmulatorThread(tree)
    cfg = config_from_params(dict({'backend': 'sysfs', 'sysfs_root': str(tmp_path)}, **params))
    return emu, tree, SysfsBackend(cfg)


def test_open_sets_function_exports_pwm_and_drives_servo(tmp_path, cleanup):
    emu, tree, be = setup(tmp_path, rig_kw={'count_offset': 1000})
    cleanup += [be, emu]
    count_dir = tmp_path / 'bus/counter/devices/counter0/count0'
    assert (count_dir / 'function').read_text() == 'increase'
    be.open(time.monotonic())
    assert (count_dir / 'function').read_text() == 'quadrature x4'
    assert (count_dir / 'enable').read_text() == '1'
    pwm = tmp_path / 'class/pwm/pwmchip0/pwm0'
    assert (pwm / 'period').read_text() == '20000000'                      # 50 Hz in ns
    res = run_for(be, 0.6, pulse=SERVO.pulse_us(math.radians(-20.0)))
    assert (pwm / 'duty_cycle').read_text() == str(round(SERVO.pulse_us(math.radians(-20.0)) * 1000))
    assert (pwm / 'enable').read_text() == '1'
    samples = [s for r in res for s in r.samples]
    assert len(samples) > 50 and samples[0].counts == pytest.approx(1000, abs=3)
    with emu.lock:
        assert tree.rig.phi == pytest.approx(math.radians(-20.0), abs=math.radians(1.0))
        moved = tree.rig.counts()
    assert samples[-1].counts == pytest.approx(moved, abs=60) and samples[-1].counts > samples[0].counts + 20
    be.set_output(time.monotonic(), None)
    assert (pwm / 'enable').read_text() == '0'
    be.close()
    t_end = time.monotonic() + 2.0
    while pwm.exists() and time.monotonic() < t_end:
        time.sleep(0.01)
    assert not pwm.exists()                                                 # unexported


def test_counter_wraps_at_the_ceiling(tmp_path, cleanup):
    emu, tree, be = setup(tmp_path, rig_kw={'count_offset': 4095 - 3, 'theta0': math.radians(20.0)},
                          tree_kw={'ceiling': 4095})
    cleanup += [be, emu]
    be.open(time.monotonic())
    res = run_for(be, 0.8, pulse=SERVO.pulse_us(math.radians(-20.0)))
    counts = [s.counts for r in res for s in r.samples]
    raw = int((tmp_path / 'bus/counter/devices/counter0/count0/count').read_text())
    assert counts[0] == pytest.approx(-4, abs=3)                           # 4092 of 0..4095 = -4
    assert min(counts) < -3 and max(counts) > 10          # the raw count went 4095 -> 0 on the way
    assert abs(raw - counts[-1] % 4096) < 30
    assert all(abs(b - a) < 50 for a, b in zip(counts, counts[1:]))


def test_negative_start_reads_as_small_negative(tmp_path, cleanup):
    emu, tree, be = setup(tmp_path, rig_kw={'count_offset': -5})
    cleanup += [be, emu]
    be.open(time.monotonic())
    res = run_for(be, 0.05)
    assert res[0].samples[0].counts == pytest.approx(-5, abs=2)


def test_read_errors_garbage_and_missing_file(tmp_path, cleanup):
    emu, tree, be = setup(tmp_path)
    cleanup += [be, emu]
    be.open(time.monotonic())
    emu.request('corrupt', 0.5)
    res = run_for(be, 0.3)
    emu.request('clear')
    assert sum(r.read_errors for r in res) > 5 and any(r.samples for r in res)
    emu.request('disconnect', 0.3)
    time.sleep(0.05)
    res = run_for(be, 0.5)
    assert sum(r.read_errors for r in res) > 10
    res = run_for(be, 0.2)
    assert res[-1].samples and res[-1].read_errors == 0                    # back after the disconnect


def test_frozen_counter(tmp_path, cleanup):
    emu, tree, be = setup(tmp_path)
    cleanup += [be, emu]
    be.open(time.monotonic())
    emu.request('freeze', 0.0)
    time.sleep(0.05)
    res = run_for(be, 0.5, pulse=lambda t: SERVO.pulse_us(math.radians(25.0 * math.sin(8 * t))))
    counts = {s.counts for r in res for s in r.samples}
    assert len(counts) == 1


def test_missing_devices_refuse_with_a_clear_message(tmp_path):
    cfg = config_from_params({'backend': 'sysfs', 'sysfs_root': str(tmp_path)})
    with pytest.raises(BackendError, match='counter_device'):
        SysfsBackend(cfg).open(0.0)
    count = tmp_path / 'bus/counter/devices/counter0/count0'
    count.mkdir(parents=True)
    for name, text in (('function', 'quadrature x4'), ('ceiling', '65535'), ('count', '0')):
        (count / name).write_text(text)
    with pytest.raises(BackendError, match='pwm_chip'):
        SysfsBackend(cfg).open(0.0)
    (tmp_path / 'class/pwm/pwmchip0').mkdir(parents=True)
    (tmp_path / 'class/pwm/pwmchip0/export').write_text('')
    with pytest.raises(BackendError, match='did not appear'):           # nobody creates pwm0
        SysfsBackend(cfg).open(0.0)
    assert os.path.exists(count / 'count')
