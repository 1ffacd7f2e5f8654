"""The servo on a Pololu Maestro servo controller (compact protocol), with the encoder from another backend.

Compact protocol (Maestro user's guide, "Serial Servo Commands"): Set Target
``0x84, channel, target & 0x7F, (target >> 7) & 0x7F`` with the target in quarter-microseconds
(0 = stop the pulses); Get Errors ``0xA1`` -> two bytes (error bits, low byte first; reading
clears them).  The Maestro has no host-settable failsafe: set its "Serial timeout" and the
channel's "Home" (e.g. the neutral pulse) in the Maestro Control Center, and the host here
repeats the target every ``heartbeat_period_s`` so that timeout only fires when the host is gone.
"""

from __future__ import annotations

import os
import time
from typing import Dict, Optional

import serial

from .base import Backend, BackendError, PollResult

SET_TARGET = 0x84
GET_ERRORS = 0xA1


def set_target_bytes(channel: int, pulse_us: Optional[float]) -> bytes:
    """Set Target command for ``pulse_us`` (us; None = pulses off)."""
    target = 0 if pulse_us is None else int(round(pulse_us * 4))
    return bytes([SET_TARGET, channel & 0x7F, target & 0x7F, (target >> 7) & 0x7F])


class MaestroServo(Backend):
    """Encoder from ``encoder_backend``; the servo pulses from the Maestro."""

    def __init__(self, cfg, encoder_backend: Backend) -> None:
        self.cfg = cfg
        self.inner = encoder_backend
        self.name = f'{encoder_backend.name}+maestro'
        self.has_index = encoder_backend.has_index
        self.has_wing = encoder_backend.has_wing
        self._ser: Optional[serial.Serial] = None
        self._rx = bytearray()
        self._pulse: Optional[float] = None
        self._last_tx: Optional[float] = None
        self._stats: Dict[str, int] = {'maestro_write_errors': 0, 'maestro_errors': 0}

    def open(self, now: float) -> None:
        try:
            ser = serial.Serial(self.cfg.maestro_port, self.cfg.serial_baud, timeout=0, write_timeout=0)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise BackendError(f'cannot open maestro_port {self.cfg.maestro_port!r}: {exc}') from exc
        ser.reset_input_buffer()
        try:
            os.write(ser.fd, bytes([GET_ERRORS]) + set_target_bytes(self.cfg.maestro_channel, None))
            reply = b''
            for _ in range(100):             # up to about 0.5 s for the two-byte reply
                reply += ser.read(2 - len(reply))
                if len(reply) == 2:
                    break
                time.sleep(0.005)
        except (serial.SerialException, OSError) as exc:
            ser.close()
            raise BackendError(f'maestro_port {self.cfg.maestro_port!r} failed: {exc}') from exc
        if len(reply) != 2:
            ser.close()
            raise BackendError(f'no reply to Get Errors on maestro_port {self.cfg.maestro_port!r} '
                               '(not a Maestro command port, or serial mode not "USB Dual Port"/"USB Chained")')
        self._ser = ser
        try:
            self.inner.open(now)
        except BackendError:
            self.close()
            raise
        self.inner.set_output(now, None)   # the encoder device's own servo output stays off

    def poll(self, now: float) -> PollResult:
        res = self.inner.poll(now)
        if self._ser is not None:
            try:
                self._rx += self._ser.read(max(self._ser.in_waiting, 1))
            except (serial.SerialException, OSError):
                self._rx.clear()
            while len(self._rx) >= 2:          # Get Errors replies: two bytes each
                bits = self._rx[0] | self._rx[1] << 8
                del self._rx[:2]
                if bits:
                    self._stats['maestro_errors'] += 1
                    res.messages.append(f'maestro error bits 0x{bits:04x}')
            if self._last_tx is None or now - self._last_tx >= self.cfg.heartbeat_period_s:
                self._write(now, self._pulse)
                if self._last_tx is not None and self._pulse is not None:
                    self._ser_write(bytes([GET_ERRORS]))
        return res

    def _ser_write(self, data: bytes) -> None:
        try:
            os.write(self._ser.fd, data)
        except BlockingIOError:
            self._stats['maestro_write_errors'] += 1
        except (serial.SerialException, OSError):
            self._stats['maestro_write_errors'] += 1

    def _write(self, now: float, pulse_us: Optional[float]) -> None:
        if self._ser is not None:
            self._ser_write(set_target_bytes(self.cfg.maestro_channel, pulse_us))
            self._last_tx = now

    def set_output(self, now: float, pulse_us: Optional[float]) -> None:
        if pulse_us != self._pulse:
            self._pulse = pulse_us
            self._write(now, pulse_us)

    def close(self) -> None:
        if self._ser is not None:
            self._ser_write(set_target_bytes(self.cfg.maestro_channel, None))
            self._ser.close()
        self._ser = None
        self._pulse = None
        self.inner.close()

    def stats(self) -> Dict[str, int]:
        out = dict(self.inner.stats())
        out.update(self._stats)
        out['write_errors'] = out.get('write_errors', 0) + self._stats['maestro_write_errors']
        return out
