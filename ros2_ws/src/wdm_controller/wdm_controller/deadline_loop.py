"""A dedicated control thread on absolute deadlines (``timing_mode: thread`` of adaptive_controller).

As ros2_control's controller manager runs its update loop: one thread sleeps to the absolute deadlines
t0 + k * period (monotonic clock), calls the control step, and publishes through rclpy from that thread;
the executor thread keeps receiving encoder samples and serving the services.  The deadlines do not
drift (each one is computed from t0, not from the previous wake-up); an overrun (a step later than one
whole period) skips the missed deadlines instead of firing a burst, and is counted.

Pure Python, no rclpy import: the node passes the step and an ``ok()`` callable (its context's).
"""
from __future__ import annotations

import math
import os
import threading
import time
from typing import Callable, Optional

from wdm_core.errors import ConfigError

#: Values of the adaptive_controller parameter ``timing_mode``.
TIMING_MODES = ('executor', 'thread')


def check_timing_mode(value: str) -> str:
    """Return ``value`` if it is a known timing mode, else raise ConfigError('timing_mode', ...)."""
    if value not in TIMING_MODES:
        raise ConfigError('timing_mode', f"must be 'executor' (rclpy timer) or 'thread' (dedicated thread on "
                                         f"absolute deadlines), got {value!r}")
    return value


def check_thread_priority(value: int) -> int:
    """Return ``value`` if it is a valid SCHED_FIFO priority request (0 = off, 1..99), else raise ConfigError."""
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 99:
        raise ConfigError('thread_priority',
                          f'must be an integer 0 (normal scheduling) .. 99 (SCHED_FIFO), got {value!r}')
    return value


class DeadlineLoop:
    """Call ``step()`` every ``period_s`` seconds at absolute deadlines, in its own daemon thread.

    ``ok()`` is checked before every step (stop when it returns False, e.g. the rclpy context shut down);
    ``lock`` is held around each step, so other threads (service callbacks) can exclude it.
    ``priority`` > 0: the thread asks for SCHED_FIFO at that priority (1..99, as ros2_control's controller
    manager does with its ``thread_priority``); where that is not permitted it runs at normal priority
    and ``priority_note`` says why.
    """

    def __init__(self, period_s: float, step: Callable[[], None], ok: Callable[[], bool] = lambda: True,
                 name: str = 'wdm_control_loop', priority: int = 0) -> None:
        if not (math.isfinite(period_s) and period_s > 0.0):
            raise ConfigError('rate_hz', f'the control period must be a positive number of seconds, got {period_s!r}')
        self.period_s = period_s
        self.step = step
        self.ok = ok
        self.lock = threading.Lock()
        self.overruns = 0          # deadlines skipped because a step ran past the next one
        self.steps = 0
        self.error: Optional[BaseException] = None
        self.priority = check_thread_priority(priority)
        self.priority_note = 'normal scheduling'
        self._started = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self) -> None:
        """Start the thread (returns once it has set its scheduling); the first step is one period from now."""
        self._thread.start()
        self._started.wait(2.0)

    def stop(self, timeout_s: float = 1.0) -> None:
        """Ask the thread to stop and wait up to ``timeout_s`` (s) for it."""
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout_s)

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def _set_priority(self) -> None:
        if self.priority <= 0:
            return
        try:   # pid 0 = the calling thread on Linux
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(self.priority))
            self.priority_note = f'SCHED_FIFO priority {self.priority}'
        except (OSError, AttributeError) as exc:
            self.priority_note = (f'SCHED_FIFO priority {self.priority} not permitted ({exc}); normal scheduling '
                                  '(give the process CAP_SYS_NICE or an rtprio limit)')

    def _run(self) -> None:
        self._set_priority()
        self._started.set()
        t0 = time.monotonic()
        k = 1
        while not self._stop.is_set():
            deadline = t0 + k * self.period_s
            remaining = deadline - time.monotonic()
            if remaining > 0.0:
                time.sleep(remaining)   # as the plain loop of bench/timing_baselines.py
            if self._stop.is_set() or not self.ok():
                break
            try:
                with self.lock:
                    self.step()
            except Exception as exc:  # noqa: BLE001 - a shut-down context mid-step ends the loop
                if not self.ok():
                    break
                self.error = exc
                raise
            self.steps += 1
            k += 1
            late = time.monotonic() - (t0 + k * self.period_s)
            if late > 0.0:             # past the next deadline already: skip, do not burst
                skipped = int(late // self.period_s) + 1
                self.overruns += skipped
                k += skipped
