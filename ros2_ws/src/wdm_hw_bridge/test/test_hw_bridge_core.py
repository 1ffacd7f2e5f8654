"""Bridge (backend + mapping + safety) on the real device path, emulator in a thread:
index zeroing, zero lost on a board restart, jumps, stale data, CRC bursts, wing encoder."""

import math
import time

import pytest
from hw_harness import SERVO, EmulatorThread, faults, make_rig

from wdm_hw_bridge.bridge import ERROR, Bridge
from wdm_hw_bridge.config import config_from_params
from wdm_hw_bridge.emulator.serial_board import SerialBoard
from wdm_hw_bridge.emulator.sysfs_tree import SysfsTree

DEG = math.pi / 180.0


@pytest.fixture
def cleanup():
    items = []
    yield items
    for item in reversed(items):
        item.stop() if hasattr(item, 'stop') else item.close()


# The emulator is Python on a shared 2-core machine: a process start elsewhere can stall it for
# more than the rig's 0.1 s stale limit, so these tests allow 0.5 s.
STALE = {'encoder_stale_s': 0.5}


def serial_bridge(tmp_path, cleanup, rig_kw=None, board_kw=None, **params):
    params = dict(STALE, **params)
    link = str(tmp_path / 'ttyWDM0')
    board = SerialBoard(make_rig(**(rig_kw or {})), SERVO, link, faults(), **(board_kw or {}))
    emu = EmulatorThread(board)
    bridge = Bridge(config_from_params(dict({'serial_port': link}, **params)))
    cleanup += [emu, bridge]
    bridge.open(time.monotonic())
    return emu, board, bridge


def run(bridge, seconds, phi=None):
    out = []
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        now = time.monotonic()
        if phi is not None:
            bridge.command(now, phi)
        out += bridge.step(now)
        time.sleep(0.005)
    return out


def run_until(bridge, pred, timeout, phi=None):
    """Step the bridge until ``pred()`` holds (at most ``timeout`` s); return whether it did."""
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        now = time.monotonic()
        if phi is not None:
            bridge.command(now, phi)
        bridge.step(now)
        if pred():
            return True
        time.sleep(0.005)
    return False


def drained(emu, bridge, board):
    """With the emulator paused: the newest reading the bridge gets, and the rig's true angle (rad)."""
    with emu.lock:
        readings = []
        for _ in range(5):
            readings += bridge.step(time.monotonic())
            time.sleep(0.005)
        return readings[-1] if readings else None, board.rig.theta


def test_index_pulse_zeroes_and_enables_commands(tmp_path, cleanup):
    emu, board, bridge = serial_bridge(tmp_path, cleanup, rig_kw={'theta0': math.radians(2.0), 'count_offset': 777},
                                       board_kw={'index_angle': 5 * DEG},
                                       index_zero=True, index_angle_deg=5.0, reconnect_period_s=0.1)
    bridge.activate(time.monotonic())
    run(bridge, 0.1)
    assert not bridge.sup.zeroed
    assert not bridge.command(time.monotonic(), -25 * DEG)[0]          # refused: not zeroed
    # released at 2 deg, the rig settles to its rest angle (7 deg at phi = 0), passing the index at 5 deg
    assert run_until(bridge, lambda: bridge.sup.zeroed, 5.0)
    assert bridge.zero_source == 'index'
    run(bridge, 0.2)
    reading, theta = drained(emu, bridge, board)
    assert reading.theta == pytest.approx(theta, abs=0.5 * DEG)      # the index gives the true angle
    assert bridge.command(time.monotonic(), -25 * DEG)[0]
    # a restarted board loses the counts: zero invalid, commands refused again
    emu.request('reboot')
    assert run_until(bridge, lambda: bridge.counters['device_resets'] == 1, 3.0)
    assert not bridge.sup.zeroed


@pytest.mark.faults
def test_jump_fault_and_stale_fault(tmp_path, cleanup):
    emu, board, bridge = serial_bridge(tmp_path, cleanup, require_zero=False, command_timeout_s=2.0,
                                       link_timeout_s=3.0)
    bridge.activate(time.monotonic())
    assert len(run(bridge, 0.3, phi=-10 * DEG)) > 10
    assert bridge.pulse_us == pytest.approx(SERVO.pulse_us(-10 * DEG))
    emu.request('jump', 300)                                      # 53 deg in one sample
    assert run_until(bridge, lambda: bridge.sup.fault is not None, 3.0, phi=-10 * DEG)
    assert bridge.sup.fault.startswith('implausible jump')
    run(bridge, 0.1, phi=-10 * DEG)                               # 10 deg at the 400 deg/s slew limit
    assert bridge.pulse_us == pytest.approx(1500.0)
    latched = run(bridge, 0.2)
    assert latched and all(r.fault for r in latched)              # published while latched, marked fault
    diag = {s.name: s for s in bridge.diagnostics(time.monotonic())}
    assert diag['hw_bridge: encoder'].level == ERROR and 'jump' in diag['hw_bridge: encoder'].message
    assert bridge.reset(time.monotonic())[0]
    after = run(bridge, 0.2)
    assert after and not any(r.fault for r in after)
    bridge.estop(time.monotonic())                                # an e-stop marks them too
    assert all(r.fault for r in run(bridge, 0.1))
    assert bridge.reset(time.monotonic())[0]
    emu.request('silence', 2.0)                                   # the board hangs
    assert run_until(bridge, lambda: bridge.sup.fault is not None, 1.5, phi=-10 * DEG)
    assert bridge.sup.fault.startswith('stale data')
    run(bridge, 0.1, phi=-10 * DEG)
    assert bridge.pulse_us == pytest.approx(1500.0)


def test_crc_error_burst_latches(tmp_path, cleanup):
    emu, board, bridge = serial_bridge(tmp_path, cleanup, require_zero=False, max_frame_errors=5)
    bridge.activate(time.monotonic())
    run(bridge, 0.2)
    emu.request('corrupt_next', 3)                                # a few bad frames: counted, no fault
    run(bridge, 0.4)
    assert bridge.sup.fault is None and bridge.counters['frame_errors'] == 3
    emu.request('corrupt', 0.5)
    assert run_until(bridge, lambda: bridge.sup.fault is not None, 3.0)
    assert bridge.sup.fault.startswith('frame errors')


def test_sysfs_wing_encoder(tmp_path, cleanup):
    rig = make_rig()
    tree = SysfsTree(rig, SERVO, str(tmp_path), faults(), wing_count='count1')
    emu = EmulatorThread(tree)
    bridge = Bridge(config_from_params({'backend': 'sysfs', 'sysfs_root': str(tmp_path),
                                        'wing_counter_count': 'count1', 'require_zero': False, **STALE}))
    cleanup += [emu, bridge]
    bridge.open(time.monotonic())
    assert bridge.backend.has_wing
    bridge.activate(time.monotonic())
    run(bridge, 0.8, phi=-20 * DEG)
    readings = run(bridge, 0.1, phi=-20 * DEG)
    assert readings[-1].phi == pytest.approx(-20 * DEG, abs=0.5 * DEG)     # the servo sits at -20 deg
