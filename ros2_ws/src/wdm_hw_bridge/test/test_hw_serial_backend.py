"""The serial backend against the emulated board on a real pseudo-terminal."""

import math
import os
import time

import pytest
from hw_harness import SERVO, EmulatorThread, faults, make_rig, run_for

from wdm_hw_bridge.backends.base import BackendError
from wdm_hw_bridge.backends.serial_board import SerialBackend
from wdm_hw_bridge.config import config_from_params
from wdm_hw_bridge.emulator.serial_board import SerialBoard


def setup(tmp_path, rig_kw=None, board_kw=None, **params):
    rig = make_rig(**(rig_kw or {}))
    link = str(tmp_path / 'ttyWDM0')
    board = SerialBoard(rig, SERVO, link, faults(), **(board_kw or {}))
    emu = EmulatorThread(board)
    cfg = config_from_params(dict({'serial_port': link, 'encoder_period_us': 4000}, **params))
    backend = SerialBackend(cfg, safe_pulse_us=1500.0)
    return emu, board, backend


def test_stream_counts_timestamps_and_servo(tmp_path, cleanup):
    emu, board, be = setup(tmp_path, rig_kw={'count_offset': 1000})
    cleanup += [be, emu]
    be.open(time.monotonic())
    res = run_for(be, 0.6, pulse=SERVO.pulse_us(math.radians(-20.0)))
    samples = [s for r in res for s in r.samples]
    assert 100 <= len(samples) <= 200                      # 250 Hz stream for 0.6 s (late ones caught up)
    assert sum(r.frame_errors for r in res) == 0 and sum(r.dropped for r in res) == 0
    ts = [s.t for s in samples]
    assert all(b > a for a, b in zip(ts, ts[1:]))
    gaps = sorted(b - a for a, b in zip(ts, ts[1:]))
    assert gaps[len(gaps) // 2] == pytest.approx(0.004, abs=0.0015)   # board stamps, not arrival times
    assert samples[0].counts == pytest.approx(1000, abs=3)             # the board counts from its offset
    with emu.lock:
        assert board.enabled and board.pulse_us == round(SERVO.pulse_us(math.radians(-20.0)))
        assert board.failsafe_ms == 250 and board.safe_pulse_us == 1500
        phi = board.rig.phi
    assert phi == pytest.approx(math.radians(-20.0), abs=math.radians(1.0))   # the servo followed
    be.set_output(time.monotonic(), None)
    run_for(be, 0.05)
    with emu.lock:
        assert not board.enabled


def test_board_failsafe_when_host_goes_quiet(tmp_path, cleanup):
    emu, board, be = setup(tmp_path)
    cleanup += [be, emu]
    be.open(time.monotonic())
    run_for(be, 0.2, pulse=SERVO.pulse_us(math.radians(25.0)))
    # the host process hangs: nothing is sent for 0.5 s (> board_failsafe_timeout_s 0.25 s)
    time.sleep(0.5)
    with emu.lock:
        assert board.failsafe_active
        assert board.phi_cmd == pytest.approx(0.0)
    res = run_for(be, 0.3, pulse=SERVO.pulse_us(math.radians(25.0)))   # the host is back
    assert any('code 4' in m for r in res for m in r.messages)          # ERR_FAILSAFE reported
    with emu.lock:
        assert not board.failsafe_active                                 # cleared by a new SET_PULSE


def test_dropped_and_corrupted_frames_are_counted(tmp_path, cleanup):
    emu, board, be = setup(tmp_path)
    cleanup += [be, emu]
    be.open(time.monotonic())
    run_for(be, 0.1)
    emu.request('drop', 0.2)
    emu.request('corrupt', 0.1)
    res = run_for(be, 0.8)
    emu.request('clear')
    assert sum(r.dropped for r in res) > 10
    assert sum(r.frame_errors for r in res) > 5
    assert board.frames_corrupted > 5
    assert len([s for r in res for s in r.samples]) > 80                 # the rest still arrives


def test_disconnect_reconnect_and_board_restart(tmp_path, cleanup):
    emu, board, be = setup(tmp_path, reconnect_period_s=0.1)
    cleanup += [be, emu]
    be.open(time.monotonic())
    run_for(be, 0.2)
    emu.request('disconnect', 0.4)
    res = run_for(be, 1.2)
    lost = [r.link_lost for r in res if r.link_lost]
    assert len(lost) == 1 and 'serial read failed' in lost[0]
    assert sum(r.device_reset for r in res) == 1                          # new boot_id after re-plug
    assert be.stats()['reconnects'] == 1
    after = [s for r in res[[i for i, r in enumerate(res) if r.device_reset][0]:] for s in r.samples]
    assert len(after) > 50


def test_silent_board_is_a_lost_link(tmp_path, cleanup):
    emu, board, be = setup(tmp_path, link_timeout_s=0.2, reconnect_period_s=0.1)
    cleanup += [be, emu]
    be.open(time.monotonic())
    run_for(be, 0.1)
    emu.request('silence', 0.5)
    res = run_for(be, 1.0)
    assert any('no frame from the board' in r.link_lost for r in res)
    res += run_for(be, 0.5)
    assert not any(r.device_reset for r in res)                           # same board, same boot
    assert any(r.samples for r in res[-20:])                              # streaming again


def test_counter_wrap_at_int32(tmp_path, cleanup):
    emu, board, be = setup(tmp_path, rig_kw={'count_offset': 2 ** 31 - 3, 'theta0': math.radians(20.0)})
    cleanup += [be, emu]
    be.open(time.monotonic())
    res = run_for(be, 0.8, pulse=SERVO.pulse_us(math.radians(-20.0)))
    counts = [s.counts for r in res for s in r.samples]
    assert counts[0] == pytest.approx(2 ** 31 - 3, abs=2)
    assert max(counts) > 2 ** 31 + 10               # past the board's int32 wrap, still continuous
    assert all(abs(b - a) < 50 for a, b in zip(counts, counts[1:]))
    with emu.lock:
        assert board.rig.counts() + board.count_base > 2 ** 31   # the board's int32 did wrap


def test_index_pulse_latch(tmp_path, cleanup):
    emu, board, be = setup(tmp_path, rig_kw={'theta0': math.radians(2.0)},
                           board_kw={'index_angle': math.radians(5.0)})
    cleanup += [be, emu]
    be.open(time.monotonic())
    assert be.has_index
    res = run_for(be, 1.0, pulse=SERVO.pulse_us(math.radians(-25.0)))     # nose up through 5 deg
    idx = [s.index_counts for r in res for s in r.samples if s.index_counts is not None]
    assert idx and len(set(idx)) == 1


def test_wrong_port_refuses_with_the_parameter(tmp_path):
    cfg = config_from_params({'serial_port': str(tmp_path / 'nothing')})
    with pytest.raises(BackendError, match='serial_port'):
        SerialBackend(cfg, 1500.0).open(0.0)
    # a pty with no board behind it: no STATUS
    master, slave = os.openpty()
    try:
        cfg = config_from_params({'serial_port': os.ttyname(slave)})
        with pytest.raises(BackendError, match='no STATUS'):
            SerialBackend(cfg, 1500.0).open(0.0)
    finally:
        os.close(master)
        os.close(slave)
