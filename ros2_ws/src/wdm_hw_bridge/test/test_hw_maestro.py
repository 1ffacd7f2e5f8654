"""Servo on a Pololu Maestro (compact protocol) against the emulated Maestro on a pty,
encoder from the sysfs counter; through the Bridge (mapping, safety) on the device path."""

import math
import os
import time

import pytest

from wdm_hw_bridge.backends.base import BackendError
from wdm_hw_bridge.backends.maestro import MaestroServo, set_target_bytes
from wdm_hw_bridge.backends.sysfs import SysfsBackend
from wdm_hw_bridge.bridge import Bridge
from wdm_hw_bridge.config import config_from_params
from wdm_hw_bridge.emulator.harness import SERVO, EmulatorThread, faults, make_rig
from wdm_hw_bridge.emulator.maestro import ERR_PROTOCOL, MaestroEmulator
from wdm_hw_bridge.emulator.sysfs_tree import SysfsTree

DEG = math.pi / 180.0


def test_set_target_encoding():
    # 1500 us = 6000 quarter-us = 0x1770 -> low 7 bits 0x70, high 7 bits 0x2E (the Pololu guide's example)
    assert set_target_bytes(0, 1500.0) == bytes([0x84, 0x00, 0x70, 0x2E])
    assert set_target_bytes(5, None) == bytes([0x84, 0x05, 0x00, 0x00])


@pytest.fixture
def rig(tmp_path):
    tree = SysfsTree(make_rig(), SERVO, str(tmp_path), faults())
    maestro = MaestroEmulator(str(tmp_path / 'ttyMaestro0'), channel=3, serial_timeout_s=0.3)
    tree.servo_source = maestro
    threads = [EmulatorThread(maestro), EmulatorThread(tree)]
    yield tree, maestro
    for th in threads:
        th.stop()


def test_bridge_drives_the_servo_through_the_maestro(tmp_path, rig):
    tree, maestro = rig
    cfg = config_from_params({'backend': 'sysfs', 'sysfs_root': str(tmp_path), 'servo_output': 'maestro',
                              'maestro_port': str(tmp_path / 'ttyMaestro0'), 'maestro_channel': 3,
                              'require_zero': False, 'encoder_stale_s': 0.5})
    bridge = Bridge(cfg)
    assert isinstance(bridge.backend, MaestroServo)
    bridge.open(time.monotonic())
    assert not os.path.exists(tmp_path / 'class/pwm/pwmchip0/pwm0')         # PWM not used
    bridge.activate(time.monotonic())
    t_end = time.monotonic() + 0.8
    readings = []
    while time.monotonic() < t_end:
        now = time.monotonic()
        bridge.command(now, -20 * DEG)
        readings += bridge.step(now)
        time.sleep(0.005)
    assert maestro.pulse_us == pytest.approx(SERVO.pulse_us(-20 * DEG), abs=0.25)
    assert tree.rig.phi == pytest.approx(-20 * DEG, abs=1 * DEG)              # the servo followed
    assert readings and readings[-1].counts > readings[0].counts               # nose up, counted
    # commands stop: watchdog -> neutral; the host keeps the Maestro's serial timeout from firing
    t_end = time.monotonic() + 0.8
    while time.monotonic() < t_end:
        bridge.step(time.monotonic())
        time.sleep(0.005)
    assert maestro.pulse_us == pytest.approx(1500.0) and not maestro.timed_out
    bridge.begin_release(time.monotonic())
    while not bridge.released(time.monotonic()):
        bridge.step(time.monotonic())
        time.sleep(0.005)
    bridge.step(time.monotonic())
    time.sleep(0.05)
    assert maestro.pulse_us is None                                            # pulses off
    bridge.close()


def test_maestro_errors_reported_and_timeout_when_host_gone(tmp_path, rig):
    tree, maestro = rig
    cfg = config_from_params({'backend': 'sysfs', 'sysfs_root': str(tmp_path), 'servo_output': 'maestro',
                              'maestro_port': str(tmp_path / 'ttyMaestro0'), 'maestro_channel': 3})
    be = MaestroServo(cfg, SysfsBackend(cfg))
    be.open(time.monotonic())
    be.set_output(time.monotonic(), 1600.0)
    time.sleep(0.05)
    assert maestro.pulse_us == pytest.approx(1600.0)
    os.write(os.open(str(tmp_path / 'ttyMaestro0'), os.O_WRONLY), b'\x99')   # garbage: a protocol error
    msgs = []
    t_end = time.monotonic() + 0.3
    while time.monotonic() < t_end:
        msgs += be.poll(time.monotonic()).messages
        time.sleep(0.01)
    assert any(f'0x{ERR_PROTOCOL:04x}' in m for m in msgs)
    time.sleep(0.5)                                 # host silent > the Maestro's serial timeout
    assert maestro.timed_out and maestro.pulse_us == pytest.approx(1500.0)     # its home position
    be.close()


def test_not_a_maestro(tmp_path):
    master, slave = os.openpty()
    try:
        cfg = config_from_params({'servo_output': 'maestro', 'maestro_port': os.ttyname(slave)})
        with pytest.raises(BackendError, match='maestro_port'):
            MaestroServo(cfg, SysfsBackend(cfg)).open(0.0)
    finally:
        os.close(master)
        os.close(slave)
