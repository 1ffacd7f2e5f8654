"""Linux counter subsystem (quadrature encoder) + sysfs PWM (servo).

Counter: ``<root>/bus/counter/devices/<counterN>/<countM>/{count,function,ceiling,enable}``;
the function is set to ``quadrature x4`` and the count wraps between 0 and ``ceiling``
(unwrapped here into a continuous count).  PWM: ``<root>/class/pwm/<pwmchipN>/export``,
then ``pwmK/{period,duty_cycle,enable}`` in ns.  The kernel creates ``pwmK`` after the
export write (udev may take a moment), so ``open`` waits briefly for it.

A sysfs PWM keeps its last duty cycle when the bridge dies.  So while the pulses are on, a
guard process (``wdm_hw_bridge.guard``) watches this backend over a pipe: every servo write
sends it a heartbeat; when the bridge process dies (the pipe closes) or stops writing for
``board_failsafe_timeout_s``, the guard writes the safe pulse, holds it ``safe_hold_s`` and
switches the output off.  A guard that took over is reported by ``poll`` as a lost device
(the bridge latches a fault); the guard is restarted with the next pulse.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from typing import Dict, Optional

from .. import guard as guard_mod
from ..mapping import ServoMap, unwrap_delta
from .base import Backend, BackendError, EncoderSample, PollResult

QUADRATURE_X4 = 'quadrature x4'
GUARD_RETRY_S = 1.0     # a guard that exits at once (e.g. cannot start) is restarted at most this often, s


def _read(path: str) -> str:
    with open(path) as fh:
        return fh.read().strip()


def _write(path: str, value: str) -> None:
    with open(path, 'w') as fh:
        fh.write(value)


class _Count:
    """One counter count, unwrapped."""

    def __init__(self, path: str) -> None:
        self.path = path
        self.modulus = 0
        self.last_raw: Optional[int] = None
        self.counts = 0

    def open(self) -> None:
        if not os.path.isdir(self.path):
            raise BackendError(f'counter count {self.path} does not exist (check sysfs_root, counter_device, '
                               'counter_count and that the counter driver is loaded)')
        function_file = os.path.join(self.path, 'function')
        try:
            if _read(function_file) != QUADRATURE_X4:
                _write(function_file, QUADRATURE_X4)
            function = _read(function_file)
        except OSError as exc:
            raise BackendError(f'cannot set {function_file} to {QUADRATURE_X4!r}: {exc}') from exc
        if function != QUADRATURE_X4:
            raise BackendError(f'{function_file} is {function!r}, not {QUADRATURE_X4!r}')
        try:
            self.modulus = int(_read(os.path.join(self.path, 'ceiling'))) + 1
            enable = os.path.join(self.path, 'enable')
            if os.path.exists(enable) and _read(enable) != '1':
                _write(enable, '1')
            raw = int(_read(os.path.join(self.path, 'count')))
        except (OSError, ValueError) as exc:
            raise BackendError(f'cannot read the counter at {self.path}: {exc}') from exc
        self.last_raw = raw
        # a count just below the ceiling is a small negative count
        self.counts = raw - self.modulus if raw >= self.modulus // 2 else raw

    def read(self) -> int:
        raw = int(_read(os.path.join(self.path, 'count')))
        if not 0 <= raw < self.modulus:
            raise ValueError(f'count {raw} outside [0, {self.modulus - 1}]')
        self.counts += unwrap_delta(raw, self.last_raw, self.modulus)
        self.last_raw = raw
        return self.counts


class Guard:
    """The guard process (``wdm_hw_bridge.guard``) and the write end of its heartbeat pipe."""

    def __init__(self, pwm: str, safe_duty_ns: int, timeout_s: float, hold_s: float) -> None:
        read_fd, self._fd = os.pipe()          # both ends close-on-exec; the child gets read_fd only
        try:
            self.proc = subprocess.Popen(
                [sys.executable, '-m', 'wdm_hw_bridge.guard', '--fd', str(read_fd), '--pwm', pwm,
                 '--safe-duty-ns', str(safe_duty_ns), '--timeout-s', repr(timeout_s), '--hold-s', repr(hold_s)],
                pass_fds=(read_fd,), stdin=subprocess.DEVNULL,
                start_new_session=True)        # a signal to the bridge's process group spares the guard
        finally:
            os.close(read_fd)
        os.set_blocking(self._fd, False)

    def exit_code(self) -> Optional[int]:
        """None while the guard runs, else its exit code (``guard.EXIT_TRIPPED``: it took over)."""
        return self.proc.poll()

    def heartbeat(self) -> None:
        try:
            os.write(self._fd, guard_mod.HEARTBEAT)
        except (BlockingIOError, BrokenPipeError):
            pass        # pipe full (the guard is slow: it still sees bytes) / guard gone (poll reports it)

    def stop(self, timeout_s: float = 2.0) -> None:
        """Orderly stop: the bridge has released the servo itself."""
        try:
            os.write(self._fd, guard_mod.QUIT)
        except (BlockingIOError, BrokenPipeError):
            pass
        try:
            self.proc.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        os.close(self._fd)


class SysfsBackend(Backend):
    name = 'sysfs'

    def __init__(self, cfg, safe_pulse_us: Optional[float] = None) -> None:
        dev = os.path.join(cfg.sysfs_root, 'bus', 'counter', 'devices', cfg.counter_device)
        self._count = _Count(os.path.join(dev, cfg.counter_count))
        self._wing = _Count(os.path.join(dev, cfg.wing_counter_count)) if cfg.wing_counter_count else None
        self.has_wing = self._wing is not None
        self._chip = os.path.join(cfg.sysfs_root, 'class', 'pwm', cfg.pwm_chip)
        self._channel = cfg.pwm_channel
        self._pwm = os.path.join(self._chip, f'pwm{cfg.pwm_channel}')
        self._period_ns = int(round(1e9 / cfg.pwm_frequency_hz))
        self._duty_ns: Optional[int] = None
        self._enabled = False
        self._exported = False
        self._stats: Dict[str, int] = {'read_errors': 0, 'write_errors': 0, 'samples': 0}
        self._open = False
        self._use_pwm = cfg.servo_output == 'backend'    # else the servo is on a Maestro
        if safe_pulse_us is None:
            safe_pulse_us = ServoMap(cfg.servo_neutral_us, cfg.servo_us_per_rad, cfg.servo_min_us,
                                     cfg.servo_max_us).pulse_us(cfg.safe_phi)
        self._safe_duty_ns = int(round(safe_pulse_us * 1000.0))
        self._guard_timeout_s = cfg.board_failsafe_timeout_s
        self._hold_s = cfg.safe_hold_s
        self._guard: Optional[Guard] = None
        self._guard_report = ''          # a trip not yet reported by poll (the output stays off until then)
        self._guard_messages = []
        self._guard_started: Optional[float] = None     # host monotonic s of the last guard start
        self._stats.update(guard_starts=0, guard_trips=0, guard_lost=0)

    def open(self, now: float) -> None:
        self._count.open()
        if self._wing is not None:
            self._wing.open()
        self._open = True
        if not self._use_pwm:
            return
        self._open = False
        if not os.path.isdir(self._chip):
            raise BackendError(f'PWM chip {self._chip} does not exist (check sysfs_root and pwm_chip)')
        try:
            if not os.path.isdir(self._pwm):
                _write(os.path.join(self._chip, 'export'), str(self._channel))
                self._exported = True
                for _ in range(200):      # the kernel/udev creates pwmK asynchronously
                    if os.path.exists(os.path.join(self._pwm, 'enable')):
                        break
                    time.sleep(0.005)
                else:
                    raise BackendError(f'{self._pwm} did not appear after exporting channel {self._channel}')
            _write(os.path.join(self._pwm, 'enable'), '0')
            duty = int(_read(os.path.join(self._pwm, 'duty_cycle')) or 0)
            if duty > self._period_ns:
                _write(os.path.join(self._pwm, 'duty_cycle'), '0')
            _write(os.path.join(self._pwm, 'period'), str(self._period_ns))
        except (OSError, ValueError) as exc:
            raise BackendError(f'cannot configure PWM {self._pwm}: {exc}') from exc
        self._duty_ns = None
        self._enabled = False
        self._open = True

    def poll(self, now: float) -> PollResult:
        res = PollResult()
        try:
            counts = self._count.read()
            wing = self._wing.read() if self._wing is not None else None
        except (OSError, ValueError) as exc:
            self._stats['read_errors'] += 1
            res.read_errors = 1
            res.messages.append(f'counter read failed: {exc}')
            self._report_guard(res)
            return res
        self._stats['samples'] += 1
        res.samples.append(EncoderSample(t=now, counts=counts, wing_counts=wing))
        self._report_guard(res)
        return res

    def _check_guard(self) -> None:
        """Notice a guard that exited; a trip is kept in ``_guard_report`` until ``poll`` reports it."""
        code = self._guard.exit_code() if self._guard is not None else None
        if code is None:
            return
        self._guard.stop()
        self._guard = None
        self._enabled, self._duty_ns = False, None     # the guard may have changed both
        if code == guard_mod.EXIT_TRIPPED:
            self._stats['guard_trips'] += 1
            self._guard_report = (f'servo guard took over: no servo write for {self._guard_timeout_s:g} s '
                                  '(board_failsafe_timeout_s); PWM driven safe and switched off')
        else:
            self._stats['guard_lost'] += 1
            self._guard_messages.append(f'servo guard exited unexpectedly (code {code}); restarted')

    def _report_guard(self, res: PollResult) -> None:
        self._check_guard()
        res.messages.extend(self._guard_messages)
        self._guard_messages = []
        if self._guard_report:
            res.link_lost = self._guard_report
            res.messages.append(self._guard_report)
            self._guard_report = ''

    def set_output(self, now: float, pulse_us: Optional[float]) -> None:
        if not self._open or not self._use_pwm:
            return
        self._check_guard()
        if self._guard_report:
            return               # the guard took over: the bridge must see the fault (poll) first
        try:
            if pulse_us is None:
                if self._enabled:
                    _write(os.path.join(self._pwm, 'enable'), '0')
                    self._enabled = False
                self._stop_guard()
                return
            if self._guard is None and (self._guard_started is None or now - self._guard_started >= GUARD_RETRY_S):
                self._guard = Guard(self._pwm, self._safe_duty_ns, self._guard_timeout_s, self._hold_s)
                self._guard_started = now
                self._stats['guard_starts'] += 1
            if self._guard is not None:
                self._guard.heartbeat()
            duty = int(round(pulse_us * 1000.0))
            if duty != self._duty_ns:
                _write(os.path.join(self._pwm, 'duty_cycle'), str(duty))
                self._duty_ns = duty
            if not self._enabled:
                _write(os.path.join(self._pwm, 'enable'), '1')
                self._enabled = True
        except OSError:
            self._stats['write_errors'] += 1
            self._duty_ns = None

    def _stop_guard(self) -> None:
        if self._guard is not None:
            self._guard.stop()
            self._guard = None

    def close(self) -> None:
        if self._open and self._use_pwm:
            self.set_output(0.0, None)
        self._stop_guard()
        if self._open and self._use_pwm:
            if self._exported:
                try:
                    _write(os.path.join(self._chip, 'unexport'), str(self._channel))
                except OSError:
                    pass
        self._open = False

    def stats(self) -> Dict[str, int]:
        return dict(self._stats)
