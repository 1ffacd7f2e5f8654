"""MCAP structure and chunk CRC checks, and salvage of the intact parts.  Pure Python.

``scan_mcap(path)`` walks an MCAP file record by record (it does not trust the summary or
the indexes), decompresses every chunk, checks its CRC and its records, and returns the
file's chunks, the Schema/Channel records found anywhere in it, and every problem as a
``Damage`` (file, byte offset, message time range, what is wrong).  The same walk yields
the records of the intact chunks (``iter_chunk_records``), so readers can skip damaged
data on request and ``recover`` can salvage every intact chunk before and after a damaged
one.  Times are ns since the Unix epoch; offsets are bytes from the start of the file.
"""

import io
import mmap
import os
import struct
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Iterator, List, Optional, Tuple

from mcap.data_stream import ReadDataStream
from mcap.records import Attachment, Channel, Message, Metadata, Schema

MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE = 0x01, 0x02, 0x03, 0x04, 0x05
OP_CHUNK, OP_MESSAGE_INDEX, OP_ATTACHMENT, OP_METADATA = 0x06, 0x07, 0x09, 0x0C
OP_DATA_END = 0x0F
KNOWN_OPS = set(range(0x01, 0x11))
_COMPRESSIONS = ('', 'zstd', 'lz4')


@dataclass
class Damage:
    """One damaged or missing part of a file."""

    file: Path
    offset: int
    kind: str                 # 'chunk', 'truncated', 'structure', 'unfinished', 'empty'
    reason: str
    start_ns: int = 0
    end_ns: int = 0
    length: int = 0

    def describe(self) -> str:
        """One sentence: which file, where, which time range, what is wrong."""
        where = f'{self.file} at byte {self.offset}'
        if self.length:
            where += f' ({self.length} bytes)'
        span = ''
        if self.end_ns:
            span = (f', messages logged {_fmt_ns(self.start_ns)} .. {_fmt_ns(self.end_ns)} '
                    f'({(self.end_ns - self.start_ns) / 1e9:.3f} s)')
        label = {'chunk': 'damaged chunk', 'truncated': 'file cut off',
                 'structure': 'damaged MCAP structure', 'unfinished': 'recording not closed',
                 'empty': 'empty file'}.get(self.kind, self.kind)
        return f'{label}: {where}{span}: {self.reason}'


def _fmt_ns(ns: int) -> str:
    import time
    sec, frac = divmod(int(ns), 1_000_000_000)
    return time.strftime('%Y-%m-%d %H:%M:%S', time.gmtime(sec)) + f'.{frac // 1000:06d} UTC'


@dataclass
class ChunkEntry:
    """One chunk found in the file."""

    offset: int
    length: int
    start_ns: int
    end_ns: int
    ok: bool
    # Schema/Channel/Message records (the salvaged ones if not ok)
    records: List[Any] = field(default_factory=list)
    # channel id -> messages, from the MessageIndex records after the chunk
    index_counts: Dict[int, int] = field(default_factory=dict)


@dataclass
class ScanResult:
    """What ``scan_mcap`` found in one file."""

    path: Path
    size: int
    chunks: List[ChunkEntry] = field(default_factory=list)
    schemas: Dict[int, Schema] = field(default_factory=dict)
    channels: Dict[int, Channel] = field(default_factory=dict)
    # Metadata / Attachment records of the data section
    top_records: List[Any] = field(default_factory=list)
    damage: List[Damage] = field(default_factory=list)
    has_summary: bool = False

    @property
    def intact(self) -> bool:
        return not self.damage


def _decompress(compression: str, data: bytes, size: int) -> Tuple[bytes, Optional[str]]:
    """(output, error): the whole output, or the prefix decoded before an error."""
    if compression == '':
        return data, None
    if compression == 'zstd':
        import zstandard
        dobj = zstandard.ZstdDecompressor().decompressobj()
        out = io.BytesIO()
        step = 1 << 14
        try:
            for i in range(0, len(data), step):
                out.write(dobj.decompress(data[i:i + step]))
        except zstandard.ZstdError as exc:
            return out.getvalue(), f'zstd: {exc}'
        result = out.getvalue()
        return result, (None if len(result) == size else
                        f'decompressed {len(result)} of {size} bytes')
    if compression == 'lz4':
        import lz4.frame
        try:
            result = lz4.frame.decompress(data)
        except RuntimeError as exc:
            return b'', f'lz4: {exc}'
        return result, None if len(result) == size else f'decompressed {len(result)} of {size}'
    return b'', f'unknown compression {compression!r}'


def _read_one(opcode: int, body: bytes) -> Any:
    """One record from its content bytes (Schema, Channel, Message, Metadata, Attachment)."""
    stream = ReadDataStream(io.BytesIO(body))
    if opcode == OP_MESSAGE:
        return Message.read(stream, len(body))
    if opcode == OP_CHANNEL:
        return Channel.read(stream)
    if opcode == OP_SCHEMA:
        return Schema.read(stream)
    if opcode == OP_METADATA:
        return Metadata.read(stream)
    if opcode == OP_ATTACHMENT:
        return Attachment.read(stream)
    raise ValueError(f'unexpected record opcode 0x{opcode:02x}')


def _parse_records(data: bytes, start_ns: int, end_ns: int,
                   channels: Dict[int, Channel]) -> Tuple[List[Any], Optional[str]]:
    """Records of a chunk's (decompressed) data, up to the first one that does not parse or
    does not fit (a message outside the chunk's time range or on an unknown channel)."""
    out: List[Any] = []
    local = dict(channels)
    pos, n = 0, len(data)
    while pos < n:
        if n - pos < 9:
            return out, f'{n - pos} bytes left, less than a record header'
        op = data[pos]
        (length,) = struct.unpack_from('<Q', data, pos + 1)
        if pos + 9 + length > n:
            return out, f'a record at {pos} runs past the chunk end'
        if op not in (OP_SCHEMA, OP_CHANNEL, OP_MESSAGE):
            return out, f'unexpected record opcode 0x{op:02x} inside a chunk'
        try:
            rec = _read_one(op, data[pos + 9:pos + 9 + length])
        except Exception as exc:  # noqa: BLE001 - any parse error ends the readable part
            return out, f'record at {pos}: {exc.__class__.__name__}: {exc}'
        if isinstance(rec, Channel):
            local[rec.id] = rec
        elif isinstance(rec, Message):
            if rec.channel_id not in local:
                return out, f'message on unknown channel {rec.channel_id}'
            if not start_ns <= rec.log_time <= end_ns:
                return out, 'message time outside the chunk time range'
        out.append(rec)
        pos += 9 + length
    return out, None


def _check_records(data: bytes, start_ns: int, end_ns: int,
                   channels: Dict[int, Channel]) -> Tuple[List[Any], Optional[str]]:
    """Like _parse_records, for a chunk whose CRC matched: walks the record headers and
    checks each message's channel and time, but builds only the Schema/Channel records."""
    out: List[Any] = []
    known = set(channels)
    pos, n = 0, len(data)
    unpack = struct.unpack_from
    while pos < n:
        if n - pos < 9:
            return out, f'{n - pos} bytes left, less than a record header'
        op = data[pos]
        (length,) = unpack('<Q', data, pos + 1)
        nxt = pos + 9 + length
        if nxt > n:
            return out, f'a record at {pos} runs past the chunk end'
        if op == OP_MESSAGE:
            if length < 22:
                return out, f'message record at {pos} too short'
            cid, _seq, log_time = unpack('<HIQ', data, pos + 9)
            if cid not in known:
                return out, f'message on unknown channel {cid}'
            if not start_ns <= log_time <= end_ns:
                return out, 'message time outside the chunk time range'
        elif op in (OP_SCHEMA, OP_CHANNEL):
            try:
                rec = _read_one(op, data[pos + 9:nxt])
            except Exception as exc:  # noqa: BLE001
                return out, f'record at {pos}: {exc.__class__.__name__}: {exc}'
            if isinstance(rec, Channel):
                known.add(rec.id)
            out.append(rec)
        else:
            return out, f'unexpected record opcode 0x{op:02x} inside a chunk'
        pos = nxt
    return out, None


def _chunk_header(buf, pos: int, end: int) -> Optional[Tuple[int, int, int, int, str, int, int]]:
    """(start, end, uncompressed size, crc, compression, data offset, data length) of the
    chunk record whose content starts at pos and ends at end; None if it does not fit."""
    if end - pos < 8 * 3 + 4 + 4 + 8:
        return None
    start_ns, end_ns, usize, crc = struct.unpack_from('<QQQI', buf, pos)
    (clen,) = struct.unpack_from('<I', buf, pos + 28)
    if clen > 8 or pos + 32 + clen + 8 > end:
        return None
    try:
        comp = bytes(buf[pos + 32:pos + 32 + clen]).decode()
    except UnicodeDecodeError:
        return None
    (rlen,) = struct.unpack_from('<Q', buf, pos + 32 + clen)
    data_at = pos + 32 + clen + 8
    if comp not in _COMPRESSIONS or start_ns > end_ns or usize > (1 << 34):
        return None
    return start_ns, end_ns, usize, crc, comp, data_at, rlen


def _resync(buf, pos: int, size: int) -> int:
    """Offset of the next plausible chunk record after a damaged region (size if none)."""
    while True:
        pos = buf.find(b'\x06', pos, size)
        if pos < 0 or pos + 9 > size:
            return size
        (length,) = struct.unpack_from('<Q', buf, pos + 1)
        end = pos + 9 + length
        hdr = _chunk_header(buf, pos + 9, min(end, size)) if end <= size else None
        if hdr is not None and hdr[5] + hdr[6] == end:
            return pos
        pos += 1


def scan_mcap(path: Path, keep_records: bool = True) -> ScanResult:
    """Walk one MCAP file; see the module docstring.  Raises OSError only if unreadable."""
    path = Path(path)
    size = os.path.getsize(path)
    res = ScanResult(path=path, size=size)
    if size == 0:
        res.damage.append(Damage(path, 0, 'empty', 'the file is empty (0 bytes): nothing '
                                 'was recorded, or the recorder died before its first write'))
        return res
    with open(path, 'rb') as handle:
        buf = mmap.mmap(handle.fileno(), 0, access=mmap.ACCESS_READ)
        try:
            _walk(buf, size, res, keep_records)
        finally:
            buf.close()
    return res


def _walk(buf, size: int, res: ScanResult, keep_records: bool) -> None:
    path = res.path
    if size < len(MAGIC) or bytes(buf[:len(MAGIC)]) != MAGIC:
        res.damage.append(Damage(path, 0, 'structure', 'no MCAP magic at the start: this is '
                                 'not an MCAP file (or its first bytes are damaged)'))
        return
    pos = len(MAGIC)
    last_chunk: Optional[ChunkEntry] = None
    ended = False
    while pos < size:
        if pos + 9 > size:
            res.damage.append(Damage(path, pos, 'truncated', f'the file ends {size - pos} '
                                     f'bytes into a record header'))
            return
        op = buf[pos]
        (length,) = struct.unpack_from('<Q', buf, pos + 1)
        end = pos + 9 + length
        if op not in KNOWN_OPS:
            nxt = _resync(buf, pos + 1, size)
            res.damage.append(Damage(path, pos, 'structure', f'unknown record opcode '
                                     f'0x{op:02x}; {nxt - pos} bytes skipped to the next '
                                     f'readable chunk', length=nxt - pos))
            pos, last_chunk = nxt, None
            continue
        if op == OP_CHUNK:
            entry = _read_chunk(buf, pos, end, size, res, keep_records)
            if entry is None:   # header unreadable: resynchronize on the next chunk
                nxt = _resync(buf, pos + 1, size)
                if nxt >= size and end > size:
                    res.damage.append(Damage(path, pos, 'truncated', f'the file ends inside '
                                             f'a chunk record ({size - pos} of {length + 9} '
                                             f'bytes present)', length=size - pos))
                    return
                res.damage.append(Damage(path, pos, 'structure', f'unreadable chunk header; '
                                         f'{nxt - pos} bytes skipped to the next readable '
                                         f'chunk', length=nxt - pos))
                pos, last_chunk = nxt, None
                continue
            res.chunks.append(entry)
            last_chunk = entry
            if end > size:
                return
            pos = end
            continue
        if end > size:
            res.damage.append(Damage(path, pos, 'truncated', f'the file ends inside a record '
                                     f'(opcode 0x{op:02x}, {size - pos} of {length + 9} '
                                     f'bytes present)', length=size - pos))
            return
        if op == OP_MESSAGE_INDEX and last_chunk is not None:
            if length >= 6:
                (cid,) = struct.unpack_from('<H', buf, pos + 9)
                (rlen,) = struct.unpack_from('<I', buf, pos + 11)
                if rlen % 16 == 0 and 15 + rlen <= end - pos:
                    last_chunk.index_counts[cid] = rlen // 16
        elif op in (OP_SCHEMA, OP_CHANNEL, OP_ATTACHMENT, OP_METADATA):
            try:
                recs = [_read_one(op, bytes(buf[pos + 9:end]))]
            except Exception as exc:  # noqa: BLE001
                res.damage.append(Damage(path, pos, 'structure', f'unreadable record '
                                         f'(opcode 0x{op:02x}): {exc.__class__.__name__}',
                                         length=end - pos))
                recs = []
            for rec in recs:
                if isinstance(rec, Schema):
                    res.schemas.setdefault(rec.id, rec)
                elif isinstance(rec, Channel):
                    res.channels.setdefault(rec.id, rec)
                elif not ended:
                    res.top_records.append(rec)
        elif op == OP_DATA_END:
            ended = True
            res.has_summary = True
        elif op == OP_FOOTER:
            if bytes(buf[end:end + len(MAGIC)]) != MAGIC:
                res.damage.append(Damage(path, end, 'structure', 'no MCAP magic after the '
                                         'footer (the file end is damaged)'))
            return
        pos = end
    res.damage.append(Damage(path, size, 'unfinished', 'the file has no summary and footer '
                             '(the recorder was stopped without closing the bag)'))


def _read_chunk(buf, pos: int, end: int, size: int, res: ScanResult,
                keep_records: bool) -> Optional[ChunkEntry]:
    hdr = _chunk_header(buf, pos + 9, min(end, size))
    if hdr is None:
        return None
    start_ns, end_ns, usize, crc, comp, data_at, rlen = hdr
    if data_at + rlen != end:
        return None
    present = min(end, size) - data_at
    data = bytes(buf[data_at:data_at + present])
    out, err = _decompress(comp, data, usize)
    problem = None
    if end > size:
        problem = (f'the file ends inside this chunk ({size - pos} of {end - pos} bytes '
                   f'present)')
    elif err:
        problem = f'the chunk does not decompress ({err})'
    elif crc and zlib.crc32(out) != crc:
        problem = (f'CRC mismatch (stored 0x{crc:08x}, computed 0x{zlib.crc32(out):08x}): '
                   f'the chunk\'s bytes changed after writing')
    entry = ChunkEntry(offset=pos, length=end - pos, start_ns=start_ns, end_ns=end_ns,
                       ok=problem is None)
    if problem is None:
        parse = _parse_records if keep_records else _check_records
        recs, perr = parse(out, start_ns, end_ns, res.channels)
        if perr:
            problem = f'its records do not parse ({perr})'
            entry.ok = False
    elif err or end > size:
        # The decoded prefix is what was written before the damage / the cut.
        recs, _ = _parse_records(out, start_ns, end_ns, res.channels)
    else:
        # CRC mismatch on fully decoded data: the damage cannot be located; keep only the
        # Schema/Channel records (needed by later chunks), no message of this chunk.
        recs = [r for r in _parse_records(out, start_ns, end_ns, res.channels)[0]
                if not isinstance(r, Message)]
    for rec in recs:
        if isinstance(rec, Schema):
            res.schemas.setdefault(rec.id, rec)
        elif isinstance(rec, Channel):
            res.channels.setdefault(rec.id, rec)
    if keep_records or not entry.ok:
        entry.records = recs if keep_records else []
    if problem is not None:
        res.damage.append(Damage(res.path, pos, 'chunk', problem, start_ns, end_ns,
                                 end - pos))
    return entry


def chunk_records(path: Path, chunk: ChunkEntry, channels: Dict[int, Channel]) -> List[Any]:
    """The salvageable records of one chunk found by scan_mcap (read again from the file)."""
    size = os.path.getsize(path)
    res = ScanResult(path=Path(path), size=size, channels=dict(channels))
    with open(path, 'rb') as handle:
        buf = mmap.mmap(handle.fileno(), 0, access=mmap.ACCESS_READ)
        try:
            entry = _read_chunk(buf, chunk.offset, chunk.offset + chunk.length, size, res, True)
        finally:
            buf.close()
    return entry.records if entry is not None else []


def iter_chunk_records(scan: ScanResult, include_damaged: bool = True) -> Iterator[
        Tuple[ChunkEntry, Any]]:
    """(chunk, record) of every salvaged record, chunk by chunk in file order."""
    for chunk in scan.chunks:
        if not chunk.ok and not include_damaged:
            continue
        for rec in chunk.records:
            yield chunk, rec


def message_counts(scan: ScanResult) -> Dict[int, int]:
    """Messages per channel id in the salvaged records."""
    counts: Dict[int, int] = {}
    for _chunk, rec in iter_chunk_records(scan):
        if isinstance(rec, Message):
            counts[rec.channel_id] = counts.get(rec.channel_id, 0) + 1
    return counts


def summary_of(damage: List[Damage]) -> str:
    """The damage as lines for an error message."""
    return '\n'.join('  - ' + d.describe() for d in damage)


__all__ = ['Damage', 'ChunkEntry', 'ScanResult', 'scan_mcap', 'iter_chunk_records',
           'message_counts', 'summary_of', 'chunk_records']
