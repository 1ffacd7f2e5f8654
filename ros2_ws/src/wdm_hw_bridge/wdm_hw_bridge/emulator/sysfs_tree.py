"""A directory tree laid out like sysfs: a counter device and a PWM chip (no rclpy, no clock).

    <root>/bus/counter/devices/counter0/name
    <root>/bus/counter/devices/counter0/count0/{count,ceiling,function,function_available,enable,name}
    <root>/bus/counter/devices/counter0/count1/...            (wing encoder, optional)
    <root>/class/pwm/pwmchip0/{export,unexport,npwm}
    <root>/class/pwm/pwmchip0/pwm0/{period,duty_cycle,enable,polarity}   (after "0" > export)

``step(now)`` plays the kernel: it creates ``pwmK`` after an export write, reads the
PWM files to get the servo pulse, moves the plant and writes the count (atomically,
as a sysfs read is).  The count only advances in ``quadrature x4`` with ``enable`` 1.
"""

from __future__ import annotations

import os
import shutil
from typing import Optional

from ..mapping import ServoMap
from .faults import Faults
from .rig import Rig

KERNEL_POLL_S = 0.005
FUNCTIONS = ('increase', 'decrease', 'pulse-direction', 'quadrature x1 a', 'quadrature x1 b',
             'quadrature x2 a', 'quadrature x2 b', 'quadrature x4')


def _write(path: str, text: str) -> None:
    tmp = path + '.tmp'
    with open(tmp, 'w') as fh:
        fh.write(text)
    os.replace(tmp, path)


def _read(path: str) -> Optional[str]:
    try:
        with open(path) as fh:
            return fh.read().strip()
    except OSError:
        return None


class SysfsTree:
    def __init__(self, rig: Rig, servo: ServoMap, root: str, faults: Faults, counter_device: str = 'counter0',
                 counter_count: str = 'count0', wing_count: str = '', pwm_chip: str = 'pwmchip0',
                 ceiling: int = 65535, function: str = 'increase') -> None:
        self.rig = rig
        self.servo = servo
        self.root = root
        self.faults = faults
        self.ceiling = ceiling
        self.dev = os.path.join(root, 'bus', 'counter', 'devices', counter_device)
        self.count_dir = os.path.join(self.dev, counter_count)
        self.wing_dir = os.path.join(self.dev, wing_count) if wing_count else None
        self.chip = os.path.join(root, 'class', 'pwm', pwm_chip)
        self.phi_cmd = rig.phi          # the servo holds where it is until pulses come
        self.servo_source = None        # an object with .pulse_us (e.g. MaestroEmulator) drives the servo
        self.pulse_us: Optional[float] = None
        self._base = self.rig.counts()
        self._counts = self.rig.opts.count_offset   # the counter's value (unwrapped)
        self._last_written: Optional[str] = None
        self.reads_corrupted = 0
        self._next_kernel = 0.0
        self._function = function
        self._enabled = False
        os.makedirs(self.dev, exist_ok=True)
        _write(os.path.join(self.dev, 'name'), 'wdm-emulated-qep')
        self._make_count(self.count_dir, function)
        if self.wing_dir:
            self._make_count(self.wing_dir, 'quadrature x4')
        os.makedirs(self.chip, exist_ok=True)
        for name, text in (('export', ''), ('unexport', ''), ('npwm', '2')):
            _write(os.path.join(self.chip, name), text)

    def _make_count(self, path: str, function: str) -> None:
        os.makedirs(path, exist_ok=True)
        for name, text in (('ceiling', str(self.ceiling)), ('function', function),
                           ('function_available', '\n'.join(FUNCTIONS)), ('enable', '0'), ('name', 'Count'),
                           ('count', str(self.rig.opts.count_offset % (self.ceiling + 1)))):
            _write(os.path.join(path, name), text)

    def close(self) -> None:
        pass

    def state(self) -> dict:
        """What the PWM drives now: pulse (us, None = disabled)."""
        return {'pulse_us': self.pulse_us}

    def remove(self) -> None:
        shutil.rmtree(os.path.join(self.root, 'bus'), ignore_errors=True)
        shutil.rmtree(os.path.join(self.root, 'class'), ignore_errors=True)

    # ------------------------------------------------------------- kernel side
    def _pwm(self) -> None:
        for name, create in (('export', True), ('unexport', False)):
            path = os.path.join(self.chip, name)
            text = _read(path)
            if text:
                with open(path, 'w'):
                    pass
                pwm = os.path.join(self.chip, f'pwm{int(text)}')
                if create and not os.path.isdir(pwm):
                    os.makedirs(pwm)
                    for attr, value in (('period', '0'), ('duty_cycle', '0'), ('enable', '0'),
                                        ('polarity', 'normal')):
                        _write(os.path.join(pwm, attr), value)
                elif not create:
                    shutil.rmtree(pwm, ignore_errors=True)
        self.pulse_us = None
        for entry in sorted(os.listdir(self.chip)):
            if not entry.startswith('pwm') or entry.startswith('pwmchip'):
                continue
            pwm = os.path.join(self.chip, entry)
            try:
                enable = _read(os.path.join(pwm, 'enable'))
                period = int(_read(os.path.join(pwm, 'period')) or 0)
                duty = int(_read(os.path.join(pwm, 'duty_cycle')) or 0)
            except (TypeError, ValueError):
                continue                      # caught the bridge mid-write: keep the last pulse
            if enable == '1' and period > 0 and 0 < duty <= period:
                self.pulse_us = duty / 1000.0
                self.phi_cmd = self.servo.phi(self.pulse_us)
            break

    def step(self, now: float) -> None:
        f = self.faults
        f.tick(now)
        if now >= self._next_kernel:     # PWM and counter settings: a servo takes a new pulse once a
            self._next_kernel = now + KERNEL_POLL_S   # 20 ms frame anyway, so 5 ms polling is plenty
            self._pwm()
            self._function = _read(os.path.join(self.count_dir, 'function'))
            self._enabled = _read(os.path.join(self.count_dir, 'enable')) == '1'
        if self.servo_source is not None:
            self.pulse_us = self.servo_source.pulse_us
            if self.pulse_us:
                self.phi_cmd = self.servo.phi(self.pulse_us)
        if f.pending_jump:
            self.rig.jump += f.pending_jump
            f.pending_jump = 0
        self.rig.frozen = f.frozen()
        self.rig.advance(now, self.phi_cmd)
        count_file = os.path.join(self.count_dir, 'count')
        if f.disconnected(now):
            if os.path.exists(count_file):
                os.unlink(count_file)
                self._last_written = None
            return
        counts_now = self.rig.counts()
        if self._enabled and self._function == 'quadrature x4':
            self._counts += counts_now - self._base
        self._base = counts_now
        text = str(self._counts % (self.ceiling + 1))
        if f.corrupt():
            self.reads_corrupted += 1
            text = 'garbage'
        if text != self._last_written:
            _write(count_file, text)
            self._last_written = text
        if self.wing_dir:
            wing = self.rig.wing_counts() % (self.ceiling + 1)
            _write(os.path.join(self.wing_dir, 'count'), str(wing))
