"""DeadlineLoop (timing_mode 'thread'): steps at absolute deadlines without drift, skips overruns, stops."""
import time

import pytest

from wdm_controller.deadline_loop import DeadlineLoop, check_timing_mode
from wdm_core.errors import ConfigError


def test_steps_on_absolute_deadlines_without_drift():
    period = 0.01
    ticks = []
    loop = DeadlineLoop(period, lambda: ticks.append(time.monotonic()))
    t0 = time.monotonic()
    loop.start()
    time.sleep(0.5)
    loop.stop()
    assert not loop.running
    assert 40 <= len(ticks) <= 51
    # the k-th tick is near t0 + k * period (absolute deadlines: no accumulated lateness)
    k = len(ticks)
    assert ticks[-1] - (t0 + k * period) < 0.02
    assert all(b > a for a, b in zip(ticks, ticks[1:]))


def test_overrun_skips_deadlines_instead_of_bursting():
    period = 0.01
    ticks = []

    def slow_step():
        ticks.append(time.monotonic())
        if len(ticks) == 3:
            time.sleep(0.055)   # 5.5 periods late

    loop = DeadlineLoop(period, slow_step)
    loop.start()
    time.sleep(0.2)
    loop.stop()
    assert loop.overruns >= 4
    gaps = [b - a for a, b in zip(ticks, ticks[1:])]
    assert min(gaps[3:]) > 0.5 * period   # no burst of catch-up steps after the long one


def test_ok_false_stops_the_loop():
    calls = []
    loop = DeadlineLoop(0.005, lambda: calls.append(1), ok=lambda: len(calls) < 3)
    loop.start()
    time.sleep(0.2)
    assert not loop.running
    assert len(calls) == 3


def test_timing_mode_values():
    assert check_timing_mode('executor') == 'executor'
    assert check_timing_mode('thread') == 'thread'
    with pytest.raises(ConfigError) as exc:
        check_timing_mode('realtime')
    assert exc.value.param == 'timing_mode'
    with pytest.raises(ConfigError):
        DeadlineLoop(0.0, lambda: None)


def test_thread_priority_is_applied_or_explained():
    with pytest.raises(ConfigError) as exc:
        DeadlineLoop(0.01, lambda: None, priority=100)
    assert exc.value.param == 'thread_priority'
    loop = DeadlineLoop(0.01, lambda: None, priority=10)
    loop.start()
    loop.stop()
    assert loop.priority_note.startswith('SCHED_FIFO priority 10')   # applied, or 'not permitted (...)'
    assert DeadlineLoop(0.01, lambda: None).priority_note == 'normal scheduling'
