"""The encoder/servo board's firmware, emulated on a pseudo-terminal (no rclpy, no clock).

``step(now)`` (now = s since start) does one pass of the firmware loop of
``docs/serial_protocol.md``: read host frames, run the failsafe, move the plant
under the servo's pulse, stream ENCODER frames, send STATUS every 100 ms.  The
bridge opens ``link`` (a symlink to the pty's slave side, like a udev by-id link);
a disconnect closes the pty and a new one appears behind the same link.  Unlike a real board
(which samples in an interrupt), this Python loop can be late on a loaded machine; it then
moves the plant to each missed sample time in turn and sends those ENCODER frames (at most 5).
"""

from __future__ import annotations

import errno
import os
import random
import tty
from typing import Optional

from .. import protocol as p
from ..mapping import ServoMap
from .faults import Faults
from .rig import Rig

STATUS_PERIOD_S = 0.1
_I32 = 1 << 32


def _i32(value: int) -> int:
    value &= _I32 - 1
    return value - _I32 if value >= _I32 // 2 else value


class SerialBoard:
    def __init__(self, rig: Rig, servo: ServoMap, link: str, faults: Faults,
                 index_angle: Optional[float] = None, has_wing: bool = False) -> None:
        self.rig = rig
        self.servo = servo
        self.link = link
        self.faults = faults
        self.index_angle = index_angle
        self.has_wing = has_wing
        self.servo_source = None        # an object with .pulse_us (e.g. MaestroEmulator) drives the servo
        self.master: Optional[int] = None
        self.slave: Optional[int] = None
        self.reader = p.FrameReader()
        self.seq = p.SeqCounter()
        self.rx_seq = p.SeqTracker()
        self._boot(0.0)
        self._open_pty()
        self.frames_sent = 0
        self.frames_dropped = 0
        self.frames_corrupted = 0

    def _boot(self, now: float) -> None:
        self.boot_id = random.getrandbits(32)
        self.boot_t = now
        self.pulse_us = 0
        self.enabled = False
        self.failsafe_ms = 0
        self.safe_pulse_us = 0
        self.failsafe_active = False
        self.period_us = 0
        self.next_enc = now
        self.next_status = now
        self.last_host_rx = now
        self.error_flags = 0
        self.rx_crc_errors = 0
        self.count_base = self.rig.opts.count_offset - self.rig.counts()   # a booted board counts from the offset
        self.index_raw: Optional[int] = None
        self._prev_theta: Optional[float] = None
        if not hasattr(self, 'phi_cmd'):
            self.phi_cmd = self.rig.phi     # the servo holds where it is (also across a reboot)

    # ------------------------------------------------------------- pty
    def _open_pty(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        tmp = self.link + '.tmp'
        if os.path.lexists(tmp):
            os.unlink(tmp)
        os.symlink(os.ttyname(self.slave), tmp)
        os.replace(tmp, self.link)
        self.reader.reset()
        self.rx_seq.reset()

    def _close_pty(self) -> None:
        for fd in (self.master, self.slave):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self.master = self.slave = None
        if os.path.lexists(self.link):
            os.unlink(self.link)

    def close(self) -> None:
        self._close_pty()

    def state(self) -> dict:
        """What the board drives now: pulse (us, None = no pulses), failsafe, the rig's angles (deg)."""
        pulse = self.safe_pulse_us if self.failsafe_active else (self.pulse_us if self.enabled else None)
        if self.servo_source is not None:
            pulse = self.servo_source.pulse_us
        return {'pulse_us': pulse or None, 'failsafe': self.failsafe_active, 'connected': self.master is not None,
                'boot_id': self.boot_id, 'frames_sent': self.frames_sent}

    # ------------------------------------------------------------- i/o
    def _send(self, msg, now: float) -> None:
        frame = p.encode(msg, self.seq.next())
        if self.master is None or self.faults.silent(now):
            return
        if self.faults.drop():
            self.frames_dropped += 1
            return
        if self.faults.corrupt():
            self.frames_corrupted += 1
            frame = self.faults.corrupt_bytes(frame)
        try:
            os.write(self.master, frame)
            self.frames_sent += 1
        except OSError as exc:          # nobody reading: the USB buffer is full, drop
            if exc.errno not in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EIO):
                raise

    def _board_us(self, now: float) -> int:
        return int((now - self.boot_t) * 1e6) & 0xFFFFFFFF

    def _status(self, now: float) -> p.Status:
        flags = (p.ST_OUTPUT_ENABLED if self.enabled else 0) | (p.ST_FAILSAFE_ACTIVE if self.failsafe_active else 0)
        flags |= (p.ST_HAS_INDEX if self.index_angle is not None else 0) | (p.ST_HAS_WING if self.has_wing else 0)
        return p.Status(self._board_us(now), self.pulse_us if self.enabled else 0, flags, self.failsafe_ms,
                        self.error_flags, self.rx_crc_errors & 0xFFFF, self.rx_seq.gaps & 0xFFFF, self.boot_id)

    def _receive(self, now: float) -> None:
        if self.master is None:
            return
        try:
            data = os.read(self.master, 4096)
        except OSError as exc:
            if exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK, errno.EIO):
                return
            raise
        errors_before = self.reader.frame_errors
        for seq, msg in self.reader.feed(data):
            self.rx_seq.update(seq)
            self.last_host_rx = now
            if isinstance(msg, p.SetPulse):
                self.enabled = msg.enable
                if msg.enable:
                    if not self.servo.min_us - 500 <= msg.pulse_us <= self.servo.max_us + 500:
                        self._send(p.Error(p.ERR_PULSE_RANGE, p.SET_PULSE, msg.pulse_us), now)
                    self.pulse_us = min(max(msg.pulse_us, 500), 2500)
                self.failsafe_active = False
            elif isinstance(msg, p.SetFailsafe):
                self.failsafe_ms, self.safe_pulse_us = msg.timeout_ms, msg.safe_pulse_us
                self._send(p.Ack(p.SET_FAILSAFE, seq), now)
            elif isinstance(msg, p.SetStream):
                self.period_us = msg.period_us
                self.next_enc = now
                self._send(p.Ack(p.SET_STREAM, seq), now)
            elif isinstance(msg, p.ClearErrors):
                self.error_flags = 0
                self._send(p.Ack(p.CLEAR_ERRORS, seq), now)
            elif isinstance(msg, p.Hello):
                self._send(self._status(now), now)
        for _ in range(self.reader.frame_errors - errors_before):
            self.rx_crc_errors += 1
            self.error_flags |= 1 << p.ERR_RX_CRC
            self._send(p.Error(p.ERR_RX_CRC, 0, self.rx_crc_errors & 0xFFFF), now)

    # ------------------------------------------------------------- firmware loop
    def _index(self, counts: int) -> None:
        if self.index_angle is not None:
            theta = self.rig.theta
            if self._prev_theta is not None and self.index_raw is None and self._prev_theta != theta \
                    and (self._prev_theta - self.index_angle) * (theta - self.index_angle) <= 0:
                self.index_raw = counts
            self._prev_theta = theta

    def _sample_and_send(self, t_sample: float, now: float) -> None:
        counts = self.rig.counts() + self.count_base
        self._index(counts)
        flags = (p.ENC_INDEX_SEEN if self.index_raw is not None else 0) | (p.ENC_WING_VALID if self.has_wing else 0)
        self._send(p.Encoder(self._board_us(t_sample), _i32(counts), _i32(self.index_raw or 0), flags,
                             _i32(self.rig.wing_counts()) if self.has_wing else 0), now)

    def step(self, now: float) -> None:
        f = self.faults
        f.tick(now)
        if f.pending_reboot:
            f.pending_reboot = False
            self._boot(now)
        if f.disconnected(now):
            if self.master is not None:
                self._close_pty()
        elif self.master is None:
            self._boot(now)          # bus-powered: unplugging restarts the board
            self._open_pty()
        self._receive(now)
        if self.enabled and self.failsafe_ms and not self.failsafe_active \
                and now - self.last_host_rx > self.failsafe_ms * 1e-3:
            self.failsafe_active = True
            self.error_flags |= 1 << p.ERR_FAILSAFE
            self._send(p.Error(p.ERR_FAILSAFE, 0, self.failsafe_ms), now)
        if self.servo_source is not None:       # the servo hangs on another controller (Maestro)
            if self.servo_source.pulse_us:
                self.phi_cmd = self.servo.phi(self.servo_source.pulse_us)
        elif self.failsafe_active:
            if self.safe_pulse_us:
                self.phi_cmd = self.servo.phi(self.safe_pulse_us)
        elif self.enabled:
            self.phi_cmd = self.servo.phi(self.pulse_us)
        if f.pending_jump:
            self.rig.jump += f.pending_jump
            f.pending_jump = 0
        self.rig.frozen = f.frozen()
        if self.period_us and self.next_enc < now - 5 * self.period_us * 1e-6:
            self.next_enc = now - 5 * self.period_us * 1e-6      # more than 5 periods late: resync
        while self.period_us and now >= self.next_enc:           # catch up: sample the rig on schedule
            self.rig.advance(self.next_enc, self.phi_cmd)
            self._sample_and_send(self.next_enc, now)
            self.next_enc += self.period_us * 1e-6
        self.rig.advance(now, self.phi_cmd)
        self._index(self.rig.counts() + self.count_base)
        if now >= self.next_status:
            self._send(self._status(now), now)
            self.next_status = now + STATUS_PERIOD_S
