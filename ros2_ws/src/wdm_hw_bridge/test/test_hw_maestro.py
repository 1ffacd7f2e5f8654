"""Servo on a Pololu Maestro (compact protocol) against the emulated Maestro on a pty,
encoder from the sysfs counter; through the Bridge (mapping, safety) on the device path."""

import math
import os
import time

import pytest
from hw_harness import SERVO, EmulatorThread, faults, make_rig

from wdm_hw_bridge.backends.base import BackendError
from wdm_hw_bridge.backends.maestro import MaestroServo, set_target_bytes
from wdm_hw_bridge.backends.sysfs import SysfsBackend
from wdm_hw_bridge.bridge import Bridge
from wdm_hw_bridge.config import config_from_params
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
                              'require_zero': False, 'encoder_stale_s': 1.0})
    bridge = Bridge(cfg)
    assert isinstance(bridge.backend, MaestroServo)
    bridge.open(time.monotonic())
    assert not os.path.exists(tmp_path / 'class/pwm/pwmchip0/pwm0')         # PWM not used
    bridge.activate(time.monotonic())
    readings = []

    def until(pred, timeout, phi=None):
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end and not pred():
            now = time.monotonic()
            if phi is not None:
                bridge.command(now, phi)
            readings.extend(bridge.step(now))
            time.sleep(0.005)
        return pred()

    target = SERVO.pulse_us(-20 * DEG)
    assert until(lambda: abs(tree.rig.phi + 20 * DEG) < 1 * DEG, 3.0, phi=-20 * DEG)   # the servo followed
    assert maestro.pulse_us == pytest.approx(target, abs=0.25)
    assert until(lambda: readings[-1].counts > readings[0].counts + 10, 3.0, phi=-20 * DEG)  # nose up, counted
    # commands stop: watchdog -> neutral; the host keeps the Maestro's serial timeout from firing
    assert until(lambda: maestro.pulse_us == 1500.0, 2.0)
    until(lambda: False, 0.6)
    assert maestro.pulse_us == 1500.0 and not maestro.timed_out
    bridge.begin_release(time.monotonic())
    assert until(lambda: bridge.released(time.monotonic()), 3.0)
    assert until(lambda: maestro.pulse_us is None, 1.0)                         # pulses off
    bridge.close()


def test_maestro_errors_reported_and_timeout_when_host_gone(tmp_path, rig):
    tree, maestro = rig
    cfg = config_from_params({'backend': 'sysfs', 'sysfs_root': str(tmp_path), 'servo_output': 'maestro',
                              'maestro_port': str(tmp_path / 'ttyMaestro0'), 'maestro_channel': 3})
    be = MaestroServo(cfg, SysfsBackend(cfg))
    be.open(time.monotonic())
    be.set_output(time.monotonic(), 1600.0)
    t_end = time.monotonic() + 2.0
    while maestro.pulse_us != 1600.0 and time.monotonic() < t_end:
        time.sleep(0.01)
    assert maestro.pulse_us == pytest.approx(1600.0)
    os.write(os.open(str(tmp_path / 'ttyMaestro0'), os.O_WRONLY), b'\x99')   # garbage: a protocol error
    msgs = []
    t_end = time.monotonic() + 3.0
    while time.monotonic() < t_end and not any(f'0x{ERR_PROTOCOL:04x}' in m for m in msgs):
        msgs += be.poll(time.monotonic()).messages
        time.sleep(0.01)
    assert any(f'0x{ERR_PROTOCOL:04x}' in m for m in msgs)
    t_end = time.monotonic() + 3.0                  # host silent > the Maestro's serial timeout (0.3 s)
    while not maestro.timed_out and time.monotonic() < t_end:
        time.sleep(0.01)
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
