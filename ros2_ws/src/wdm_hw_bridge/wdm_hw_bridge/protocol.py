"""The serial protocol between the host and the encoder/servo board (no rclpy).

Specified for the firmware side in ``docs/serial_protocol.md``; this module is the
host side and the emulator's board side.  A packet is

    type (u8) | seq (u8) | payload (0..58 bytes) | crc16 (u16, little-endian)

with the CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, xorout 0)
over type, seq and payload.  The packet is COBS-encoded and terminated by one 0x00
byte.  All multi-byte fields are little-endian.  Times on the board are u32
microseconds (wrapping); pulse widths are u16 microseconds.
"""

from __future__ import annotations

import binascii
import struct
from dataclasses import dataclass
from typing import List, Optional, Tuple, Union

MAX_PACKET = 64          # bytes before COBS, including type, seq and CRC
MAX_FRAME = MAX_PACKET + MAX_PACKET // 254 + 2  # COBS overhead + delimiter

# Message types: host -> board 0x01..0x7F, board -> host 0x81..0xFF.
HEARTBEAT = 0x01
SET_PULSE = 0x02
SET_FAILSAFE = 0x03
SET_STREAM = 0x04
CLEAR_ERRORS = 0x05
HELLO = 0x06
STATUS = 0x81
ENCODER = 0x82
ERROR = 0x83
ACK = 0x84

# ERROR codes (board -> host).
ERR_RX_CRC = 1
ERR_RX_FRAME = 2
ERR_UNKNOWN_TYPE = 3
ERR_FAILSAFE = 4
ERR_QUADRATURE = 5
ERR_PULSE_RANGE = 6
ERR_RX_OVERFLOW = 7
ERR_BAD_LENGTH = 8

# STATUS flags.
ST_OUTPUT_ENABLED = 0x01
ST_FAILSAFE_ACTIVE = 0x02
ST_HAS_INDEX = 0x04
ST_HAS_WING = 0x08

# ENCODER flags.
ENC_INDEX_SEEN = 0x01
ENC_WING_VALID = 0x02
ENC_QUAD_ERROR = 0x04


# ---------------------------------------------------------------- CRC and COBS

def crc16_ccitt_false(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (check value of b'123456789' is 0x29B1).

    The standard library's ``binascii.crc_hqx`` is this CRC (poly 0x1021, MSB
    first, no reflection, xorout 0); CCITT-FALSE is it with the initial value
    0xFFFF.  ``crc`` continues a running CRC over several chunks.
    """
    return binascii.crc_hqx(data, crc)


def cobs_encode(data: bytes) -> bytes:
    """COBS-encode ``data`` (the result contains no 0x00; the delimiter is not added)."""
    out = bytearray()
    block = bytearray()
    for byte in data:
        if byte == 0:
            out.append(len(block) + 1)
            out += block
            block = bytearray()
        else:
            block.append(byte)
            if len(block) == 254:
                out.append(255)
                out += block
                block = bytearray()
    out.append(len(block) + 1)
    out += block
    return bytes(out)


class FrameError(ValueError):
    """A frame that fails COBS decoding, the CRC check or the length check."""


def cobs_decode(data: bytes) -> bytes:
    """Decode one COBS frame (without its 0x00 delimiter); raises FrameError if malformed."""
    out = bytearray()
    i = 0
    n = len(data)
    while i < n:
        code = data[i]
        if code == 0:
            raise FrameError('zero byte inside a COBS frame')
        end = i + code
        if end > n:
            raise FrameError('COBS block runs past the frame end')
        out += data[i + 1:end]
        i = end
        if code != 255 and i < n:
            out.append(0)
    return bytes(out)


# ---------------------------------------------------------------- messages

@dataclass(frozen=True)
class Heartbeat:
    host_ms: int = 0


@dataclass(frozen=True)
class SetPulse:
    pulse_us: int      # us; ignored when enable is False
    enable: bool


@dataclass(frozen=True)
class SetFailsafe:
    timeout_ms: int    # ms without a valid SET_PULSE or HEARTBEAT before the failsafe; 0 = off
    safe_pulse_us: int  # us output in failsafe; 0 = stop the pulses


@dataclass(frozen=True)
class SetStream:
    period_us: int     # encoder frame period in us; 0 = stop streaming


@dataclass(frozen=True)
class ClearErrors:
    pass


@dataclass(frozen=True)
class Hello:
    pass


@dataclass(frozen=True)
class Status:
    board_us: int
    pulse_us: int
    flags: int
    failsafe_timeout_ms: int
    error_flags: int
    rx_crc_errors: int
    rx_seq_gaps: int
    boot_id: int


@dataclass(frozen=True)
class Encoder:
    board_us: int
    counts: int
    index_counts: int
    flags: int
    wing_counts: int


@dataclass(frozen=True)
class Error:
    code: int
    ref_type: int
    detail: int


@dataclass(frozen=True)
class Ack:
    acked_type: int
    acked_seq: int


Message = Union[Heartbeat, SetPulse, SetFailsafe, SetStream, ClearErrors, Hello,
                Status, Encoder, Error, Ack]

# type code -> (class, struct format of the payload)
_LAYOUT = {
    HEARTBEAT: (Heartbeat, '<I'),
    SET_PULSE: (SetPulse, '<HB'),
    SET_FAILSAFE: (SetFailsafe, '<HH'),
    SET_STREAM: (SetStream, '<I'),
    CLEAR_ERRORS: (ClearErrors, '<'),
    HELLO: (Hello, '<'),
    STATUS: (Status, '<IHBHHHHI'),
    ENCODER: (Encoder, '<IiiBi'),
    ERROR: (Error, '<BBH'),
    ACK: (Ack, '<BB'),
}
_TYPE_OF = {cls: code for code, (cls, _) in _LAYOUT.items()}


def payload_size(msg_type: int) -> int:
    """Payload length in bytes of a message type (KeyError if unknown)."""
    return struct.calcsize(_LAYOUT[msg_type][1])


def encode_packet(msg_type: int, seq: int, payload: bytes) -> bytes:
    """Build one wire frame: COBS(type, seq, payload, crc16 LE) + 0x00."""
    body = bytes([msg_type & 0xFF, seq & 0xFF]) + payload
    crc = crc16_ccitt_false(body)
    return cobs_encode(body + struct.pack('<H', crc)) + b'\x00'


def encode(msg: Message, seq: int) -> bytes:
    """Encode a message object with sequence number ``seq`` (0..255) into a wire frame."""
    code = _TYPE_OF[type(msg)]
    fmt = _LAYOUT[code][1]
    values = []
    for value in vars(msg).values():
        values.append(int(value))
    return encode_packet(code, seq, struct.pack(fmt, *values))


def decode_packet(frame: bytes) -> Tuple[int, int, bytes]:
    """Decode one frame without its delimiter into (type, seq, payload); FrameError if bad."""
    raw = cobs_decode(frame)
    if len(raw) < 4 or len(raw) > MAX_PACKET:
        raise FrameError(f'bad packet length {len(raw)}')
    (crc,) = struct.unpack('<H', raw[-2:])
    if crc16_ccitt_false(raw[:-2]) != crc:
        raise FrameError('CRC mismatch')
    return raw[0], raw[1], raw[2:-2]


def decode(frame: bytes) -> Tuple[int, Message]:
    """Decode a frame (no delimiter) into (seq, message); FrameError on any defect."""
    msg_type, seq, payload = decode_packet(frame)
    if msg_type not in _LAYOUT:
        raise FrameError(f'unknown message type 0x{msg_type:02x}')
    cls, fmt = _LAYOUT[msg_type]
    if len(payload) != struct.calcsize(fmt):
        raise FrameError(f'bad payload length {len(payload)} for type 0x{msg_type:02x}')
    fields = struct.unpack(fmt, payload)
    if cls is SetPulse:
        fields = (fields[0], bool(fields[1]))
    return seq, cls(*fields)


class FrameReader:
    """Splits a byte stream at 0x00 delimiters and decodes the frames.

    ``feed(data)`` returns a list of ``(seq, message)`` for good frames; bad frames
    are counted in ``frame_errors`` (COBS, length, CRC, unknown type) and skipped.
    Over-long garbage without a delimiter is discarded and counted once.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self.frame_errors = 0
        self.frames_ok = 0
        self._overflow = False

    def feed(self, data: bytes) -> List[Tuple[int, Message]]:
        out: List[Tuple[int, Message]] = []
        for byte in data:
            if byte == 0:
                if self._overflow:
                    self._overflow = False
                elif self._buf:
                    try:
                        out.append(decode(bytes(self._buf)))
                        self.frames_ok += 1
                    except FrameError:
                        self.frame_errors += 1
                self._buf.clear()
            elif not self._overflow:
                self._buf.append(byte)
                if len(self._buf) > MAX_FRAME:
                    self._buf.clear()
                    self._overflow = True
                    self.frame_errors += 1
        return out

    def reset(self) -> None:
        self._buf.clear()
        self._overflow = False


class SeqCounter:
    """Sender side: the next sequence number (u8, wraps 255 -> 0)."""

    def __init__(self) -> None:
        self._next = 0

    def next(self) -> int:
        seq = self._next
        self._next = (self._next + 1) & 0xFF
        return seq


class SeqTracker:
    """Receiver side: counts frames missing between consecutive sequence numbers."""

    def __init__(self) -> None:
        self._last: Optional[int] = None
        self.gaps = 0

    def update(self, seq: int) -> int:
        """Record ``seq``; return how many frames were missed just before it."""
        missed = 0
        if self._last is not None:
            missed = (seq - self._last - 1) & 0xFF
        self._last = seq
        self.gaps += missed
        return missed

    def reset(self) -> None:
        self._last = None


class BoardClock:
    """Maps the board's u32 microsecond time to the host's monotonic time (s).

    Unwraps the 32-bit counter and keeps an offset host - board estimated from the
    lowest transport delay seen: a new offset lower than the estimate replaces it
    (slewed, see ``to_host``), a higher one pulls it up slowly (``drift_gain`` per
    sample), so a delayed frame does not shift the stamps but clock drift is followed.
    """

    WRAP = 1 << 32

    def __init__(self, drift_gain: float = 0.002) -> None:
        self._drift_gain = drift_gain
        self._last_raw: Optional[int] = None
        self._wraps = 0
        self._offset: Optional[float] = None
        self._last_t = 0.0

    def reset(self) -> None:
        self._last_raw = None
        self._wraps = 0
        self._offset = None

    def board_seconds(self, board_us: int) -> float:
        """Unwrapped board time in s for a raw u32 microsecond value."""
        if self._last_raw is not None and board_us < self._last_raw \
                and self._last_raw - board_us > self.WRAP // 2:
            self._wraps += 1
        self._last_raw = board_us
        return (self._wraps * self.WRAP + board_us) * 1e-6

    def to_host(self, board_us: int, host_rx_s: float) -> float:
        """Host monotonic time (s) at which the board took the sample stamped ``board_us``.

        ``host_rx_s``: host monotonic time (s) at which the frame was received.  The result
        increases strictly with the board time: a lower offset is taken in at most half the
        elapsed board time (stamps then run at half speed until caught up), never by a jump back.
        """
        t_board = self.board_seconds(board_us)
        offset = host_rx_s - t_board
        if self._offset is None:
            self._offset = offset
        elif offset < self._offset:
            self._offset = max(offset, self._offset - 0.5 * max(t_board - self._last_t, 0.0))
        else:
            self._offset += (offset - self._offset) * self._drift_gain
        self._last_t = t_board
        return t_board + self._offset
