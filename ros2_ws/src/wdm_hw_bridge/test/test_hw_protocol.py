"""Protocol: CRC-16/CCITT-FALSE, COBS, message round trips, framing errors, sequence gaps, board clock."""

import os
import random

import pytest

from wdm_hw_bridge import protocol as p


def test_crc_check_value():
    assert p.crc16_ccitt_false(b'123456789') == 0x29B1
    assert p.crc16_ccitt_false(b'') == 0xFFFF


def _crc_firmware_reference(data: bytes) -> int:
    """docs/serial_protocol.md's C crc16_ccitt_false, bit by bit (the firmware's side of the wire)."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def test_crc_matches_the_documented_firmware_reference():
    # binascii.crc_hqx (the host's CRC) against the spec's bitwise C routine, byte for byte
    rng = random.Random(13)
    cases = [b'', b'\x00', b'\xff' * 64, bytes(range(256))] + [rng.randbytes(rng.randrange(1, 65))
                                                            for _ in range(500)]
    for data in cases:
        assert p.crc16_ccitt_false(data) == _crc_firmware_reference(data), data.hex()
    # a running CRC over chunks equals the CRC of the whole
    data = rng.randbytes(60)
    assert p.crc16_ccitt_false(data[20:], p.crc16_ccitt_false(data[:20])) == p.crc16_ccitt_false(data)


@pytest.mark.parametrize('data', [b'', b'\x00', b'\x00\x00', b'\x11\x22\x00\x33', bytes(range(1, 255)),
                                  bytes(range(256)) * 2, b'\x01' * 600])
def test_cobs_round_trip(data):
    enc = p.cobs_encode(data)
    assert 0 not in enc
    assert p.cobs_decode(enc) == data


def test_cobs_known_vectors():
    assert p.cobs_encode(b'\x00') == b'\x01\x01'
    assert p.cobs_encode(b'\x11\x22\x00\x33') == b'\x03\x11\x22\x02\x33'
    assert p.cobs_encode(b'\x11\x00\x00\x00') == b'\x02\x11\x01\x01\x01'


MESSAGES = [p.Heartbeat(123456), p.SetPulse(1500, True), p.SetPulse(0, False), p.SetFailsafe(250, 1500),
            p.SetStream(4000), p.ClearErrors(), p.Hello(),
            p.Status(0xFFFFFFFF, 1600, 0x0F, 250, 0x12, 3, 4, 0xDEADBEEF),
            p.Encoder(42, -2 ** 31, 2 ** 31 - 1, 3, -5), p.Error(p.ERR_RX_CRC, 0x02, 7), p.Ack(0x03, 200)]


@pytest.mark.parametrize('msg', MESSAGES)
def test_message_round_trip(msg):
    frame = p.encode(msg, 77)
    assert frame.endswith(b'\x00') and 0 not in frame[:-1]
    assert len(frame) <= p.MAX_FRAME
    assert p.decode(frame[:-1]) == (77, msg)


def test_frame_layout_is_the_documented_one():
    # SET_PULSE 1500 us enabled, seq 5: type 02, seq 05, DC 05 01 (LE), CRC LE, then COBS and 00
    frame = p.encode(p.SetPulse(1500, True), 5)
    raw = p.cobs_decode(frame[:-1])
    assert raw[:5] == bytes([0x02, 0x05, 0xDC, 0x05, 0x01])
    assert int.from_bytes(raw[5:], 'little') == p.crc16_ccitt_false(raw[:5])


def test_reader_splits_stream_and_counts_bad_frames():
    rng = random.Random(1)
    stream = b''.join(p.encode(m, i) for i, m in enumerate(MESSAGES))
    bad = bytearray(p.encode(p.Encoder(1, 2, 3, 0, 4), 9))
    bad[3] ^= 0x10  # corrupt one byte: CRC must catch it
    stream = stream[:20] + b'' + stream[20:] + bytes(bad) + p.encode(p.Hello(), 10)
    reader = p.FrameReader()
    out = []
    i = 0
    while i < len(stream):      # arbitrary chunking
        n = rng.randint(1, 7)
        out += reader.feed(stream[i:i + n])
        i += n
    assert [m for _, m in out] == MESSAGES + [p.Hello()]
    assert reader.frame_errors == 1


def test_reader_drops_overlong_garbage():
    reader = p.FrameReader()
    assert reader.feed(b'\x05' * 500) == []
    assert reader.feed(b'\x00' + p.encode(p.Hello(), 1)) == [(1, p.Hello())]
    assert reader.frame_errors == 1


def test_unknown_type_and_bad_length_rejected():
    with pytest.raises(p.FrameError):
        p.decode(p.encode_packet(0x55, 0, b'')[:-1])
    with pytest.raises(p.FrameError):
        p.decode(p.encode_packet(p.SET_PULSE, 0, b'\x01')[:-1])


def test_sequence_gaps_wrap():
    tx = p.SeqCounter()
    seqs = [tx.next() for _ in range(300)]
    assert seqs[255] == 255 and seqs[256] == 0
    rx = p.SeqTracker()
    kept = [s for i, s in enumerate(seqs) if i not in (10, 11, 254, 255, 256)]
    assert sum(rx.update(s) for s in kept) == 5 and rx.gaps == 5


def test_board_clock_monotonic_after_a_delayed_start():
    clock = p.BoardClock()
    out = []
    for k in range(100):        # the first 10 frames were buffered for 80 ms, then 0.5 ms delay
        delay = 0.08 - 0.008 * k if k < 10 else 0.0005
        out.append(clock.to_host(k * 4000, 50.0 + k * 0.004 + delay))
    assert all(b > a for a, b in zip(out, out[1:]))
    assert out[-1] == pytest.approx(50.0 + 99 * 0.004 + 0.0005, abs=1e-4)


def test_board_clock_unwraps_and_takes_lowest_delay():
    clock = p.BoardClock()
    host0 = 1000.0
    board0 = 2 ** 32 - 500_000          # wraps 0.5 s in
    t_prev = None
    for k in range(200):
        board_us = (board0 + k * 10_000) & 0xFFFFFFFF
        delay = 0.002 if k % 7 else 0.0005
        t = clock.to_host(board_us, host0 + k * 0.01 + delay)
        if t_prev is not None:
            assert t - t_prev == pytest.approx(0.01, abs=2e-3)
        t_prev = t
    assert t_prev == pytest.approx(host0 + 199 * 0.01 + 0.0005, abs=3e-4)


DOC = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..', '..', '..', 'docs', 'serial_protocol.md')
VECTORS = {   # the rows of the spec's test-vector table, by their first column
    'SET_PULSE 1500 us, on': (p.SetPulse(1500, True), 5),
    'HEARTBEAT 0': (p.Heartbeat(0), 0),
    'SET_FAILSAFE 250 ms, 1500 us': (p.SetFailsafe(250, 1500), 1),
    'SET_STREAM 4000 us': (p.SetStream(4000), 2),
    'HELLO': (p.Hello(), 3),
    'ACK (SET_FAILSAFE, seq 1)': (p.Ack(p.SET_FAILSAFE, 1), 4),
    'ENCODER t=1 s, counts -1234': (p.Encoder(1_000_000, -1234, 0, 0, 0), 17),
    'STATUS t=2 s, 1500 us, flags 0x05, 250 ms, boot_id 0x12345678': (p.Status(2_000_000, 1500, 0x05, 250, 0, 0, 0,
                                                                                0x12345678), 9),
}


@pytest.mark.skipif(not os.path.exists(DOC), reason='docs/serial_protocol.md not in this checkout')
def test_spec_test_vectors_match_the_code():
    rows = {}
    for line in open(DOC, encoding='utf-8'):
        cells = [c.strip() for c in line.strip().strip('|').split('|')]
        if len(cells) == 4 and cells[0] in VECTORS:
            rows[cells[0]] = (int(cells[1]), bytes.fromhex(cells[2].strip('`')), bytes.fromhex(cells[3].strip('`')))
    assert set(rows) == set(VECTORS)
    for name, (msg, seq) in VECTORS.items():
        doc_seq, packet, wire = rows[name]
        assert doc_seq == seq, name
        assert p.encode(msg, seq) == wire, name
        assert p.cobs_decode(wire[:-1]) == packet, name
        assert p.decode(wire[:-1]) == (seq, msg), name
