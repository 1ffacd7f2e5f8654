"""The USB encoder/servo board on a serial port (protocol in ``docs/serial_protocol.md``).

Opening sends HELLO, SET_FAILSAFE, SET_STREAM and CLEAR_ERRORS and waits for the
board's STATUS.  ``poll`` reads what has arrived without blocking, decodes frames,
maps the board's microsecond stamps onto host time and sends the heartbeat.  A lost
port (I/O error, or no frame for ``link_timeout_s``) is reported once and reopened
every ``reconnect_period_s``; a different ``boot_id`` after reopening means the board
restarted (its counts, hence the zero, are not continuous).
"""

from __future__ import annotations

import os
import time
from typing import Dict, Optional

import serial

from .. import protocol as p
from ..mapping import unwrap_delta
from .base import Backend, BackendError, EncoderSample, PollResult

_I32 = 1 << 32


class SerialBackend(Backend):
    name = 'serial'

    def __init__(self, cfg, safe_pulse_us: float) -> None:
        self.cfg = cfg
        self._safe_pulse_us = int(round(safe_pulse_us))
        self._ser: Optional[serial.Serial] = None
        self._tx = bytearray()
        self._reader = p.FrameReader()
        self._tx_seq = p.SeqCounter()
        self._rx_seq = p.SeqTracker()
        self._clock = p.BoardClock()
        self._boot_id: Optional[int] = None
        self._last_rx: Optional[float] = None
        self._last_tx: Optional[float] = None
        self._pulse: Optional[int] = None
        self._next_reconnect: Optional[float] = None
        self._raw: Optional[int] = None
        self._counts = 0
        self._wing_raw: Optional[int] = None
        self._wing_counts = 0
        self._index: Optional[int] = None
        self._pending_reset = False
        self._stats: Dict[str, int] = {'frames_ok': 0, 'frame_errors': 0, 'seq_gaps': 0, 'reconnects': 0,
                                       'write_errors': 0, 'board_errors': 0, 'board_failsafes': 0}

    # ------------------------------------------------------------- link
    def _send(self, msg, now: Optional[float]) -> None:
        """Queue one frame and write what the port takes now (non-blocking; never waits)."""
        if self._ser is None:
            return
        self._tx += p.encode(msg, self._tx_seq.next())
        if now is not None:
            self._last_tx = now
        self._flush_tx()

    def _flush_tx(self) -> None:
        if not self._tx or self._ser is None:
            return
        if len(self._tx) > 512:          # the board has stopped reading: drop, count
            self._stats['write_errors'] += 1
            self._tx.clear()
            return
        try:       # os.write on pyserial's O_NONBLOCK fd: pyserial's own write spins on EAGAIN
            n = os.write(self._ser.fd, bytes(self._tx))   # and raises late timeouts under CPU load
            del self._tx[:n]
        except BlockingIOError:
            pass
        except (serial.SerialException, OSError):
            self._stats['write_errors'] += 1
            self._tx.clear()

    def _connect(self) -> int:
        """Open the port, configure the board, wait for STATUS; return its boot_id."""
        try:
            ser = serial.Serial(self.cfg.serial_port, self.cfg.serial_baud, timeout=0, write_timeout=0)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise BackendError(f'cannot open serial_port {self.cfg.serial_port!r}: {exc}') from exc
        ser.reset_input_buffer()
        self._ser = ser
        self._tx.clear()
        self._reader.reset()
        self._rx_seq.reset()
        self._clock.reset()
        self._pulse = None
        self._send(p.Hello(), None)
        self._send(p.SetFailsafe(int(round(self.cfg.board_failsafe_timeout_s * 1000)), self._safe_pulse_us), None)
        self._send(p.SetStream(int(self.cfg.encoder_period_us)), None)
        self._send(p.ClearErrors(), None)
        for _ in range(100):       # up to about 0.5 s for the board's STATUS
            try:
                data = ser.read(max(ser.in_waiting, 1))
            except (serial.SerialException, OSError) as exc:
                self._drop()
                raise BackendError(f'serial_port {self.cfg.serial_port!r} failed: {exc}') from exc
            for _seq, msg in self._reader.feed(data):
                if isinstance(msg, p.Status):
                    self.has_index = bool(msg.flags & p.ST_HAS_INDEX)
                    self.has_wing = bool(msg.flags & p.ST_HAS_WING)
                    return msg.boot_id
            time.sleep(0.005)
        self._drop()
        raise BackendError(f'no STATUS frame from a board on serial_port {self.cfg.serial_port!r} '
                           '(wrong port, or firmware not speaking docs/serial_protocol.md)')

    def _drop(self) -> None:
        if self._ser is not None:
            try:
                self._ser.close()
            except (serial.SerialException, OSError):
                pass
        self._ser = None

    def open(self, now: float) -> None:
        self._boot_id = self._connect()
        self._last_rx = now
        self._last_tx = now
        self._next_reconnect = None

    def _lose(self, now: float, reason: str, res: PollResult) -> None:
        self._drop()
        res.link_lost = reason
        self._next_reconnect = now + self.cfg.reconnect_period_s

    # ------------------------------------------------------------- poll
    def poll(self, now: float) -> PollResult:
        res = PollResult()
        if self._ser is None:
            if self._next_reconnect is not None and now >= self._next_reconnect:
                try:
                    boot_id = self._connect()
                except BackendError as exc:
                    self._next_reconnect = now + self.cfg.reconnect_period_s
                    res.messages.append(f'reconnect failed: {exc}')
                    return res
                self._stats['reconnects'] += 1
                res.messages.append(f'reconnected to {self.cfg.serial_port}')
                if boot_id != self._boot_id:
                    self._raw = None
                    self._wing_raw = None
                    res.device_reset = True
                    res.messages.append('board restarted (new boot_id): counts and zero lost')
                self._boot_id = boot_id
                self._last_rx = now
                self._next_reconnect = None
            else:
                return res
        self._flush_tx()
        try:
            data = self._ser.read(max(self._ser.in_waiting, 1))
        except (serial.SerialException, OSError) as exc:
            res.read_errors = 1
            self._lose(now, f'serial read failed: {exc}', res)
            return res
        errors_before = self._reader.frame_errors
        for seq, msg in self._reader.feed(data):
            self._last_rx = now
            missed = self._rx_seq.update(seq)
            res.dropped += missed
            self._stats['seq_gaps'] += missed
            self._handle(msg, now, res)
        res.frame_errors = self._reader.frame_errors - errors_before
        self._stats['frame_errors'] += res.frame_errors
        self._stats['frames_ok'] = self._reader.frames_ok
        if self._last_rx is not None and now - self._last_rx > self.cfg.link_timeout_s:
            res.read_errors += 1
            self._lose(now, f'no frame from the board for {now - self._last_rx:.2f} s', res)
            return res
        if self._last_tx is None or now - self._last_tx >= self.cfg.heartbeat_period_s:
            if self._pulse is not None:
                self._send(p.SetPulse(self._pulse, True), now)
            else:
                self._send(p.Heartbeat(int(now * 1000) & 0xFFFFFFFF), now)
        return res

    def _handle(self, msg, now: float, res: PollResult) -> None:
        if isinstance(msg, p.Encoder):
            t = self._clock.to_host(msg.board_us, now)
            if self._raw is None:
                self._counts = msg.counts
            else:
                self._counts += unwrap_delta(msg.counts, self._raw, _I32)
            self._raw = msg.counts
            wing = None
            if msg.flags & p.ENC_WING_VALID:
                if self._wing_raw is None:
                    self._wing_counts = msg.wing_counts
                else:
                    self._wing_counts += unwrap_delta(msg.wing_counts, self._wing_raw, _I32)
                self._wing_raw = msg.wing_counts
                wing = self._wing_counts
            index = None
            if msg.flags & p.ENC_INDEX_SEEN:
                index = self._counts + unwrap_delta(msg.index_counts, msg.counts, _I32)
            if msg.flags & p.ENC_QUAD_ERROR:
                res.read_errors += 1
                res.messages.append('board reports a quadrature error')
            res.samples.append(EncoderSample(t=t, counts=self._counts, wing_counts=wing, index_counts=index))
        elif isinstance(msg, p.Status):
            if self._boot_id is not None and msg.boot_id != self._boot_id:
                res.device_reset = True
                res.messages.append('board restarted (new boot_id): counts and zero lost')
                self._boot_id = msg.boot_id
                self._clock.reset()
                self._raw = None
                self._wing_raw = None
            if msg.flags & p.ST_FAILSAFE_ACTIVE and self._pulse is not None:
                res.messages.append('board failsafe active')
        elif isinstance(msg, p.Error):
            self._stats['board_errors'] += 1
            if msg.code == p.ERR_FAILSAFE:
                self._stats['board_failsafes'] += 1
            if msg.code == p.ERR_RX_CRC:
                res.frame_errors += 1
            res.messages.append(f'board error code {msg.code} (type 0x{msg.ref_type:02x}, detail {msg.detail})')

    # ------------------------------------------------------------- output
    def set_output(self, now: float, pulse_us: Optional[float]) -> None:
        pulse = None if pulse_us is None else int(round(pulse_us))
        if pulse == self._pulse:
            return
        self._pulse = pulse
        self._send(p.SetPulse(pulse or 0, pulse is not None), now)

    def close(self) -> None:
        if self._ser is not None:
            self._send(p.SetPulse(0, False), None)
            for _ in range(20):           # give the last frames up to about 0.1 s to leave
                if not self._tx:
                    break
                time.sleep(0.005)
                self._flush_tx()
        self._drop()
        self._pulse = None

    def stats(self) -> Dict[str, int]:
        return dict(self._stats)
