"""Walking a decompressed chunk's records: one loop of struct calls, or one pass of numpy over its index.

Messages are most of a log, and re-analysis and replay read them all. The
plain walk (:func:`walk_chunk`) follows the records one by one, every bound
checked. The indexed walk (:func:`indexed_walk`) takes the record offsets from
the chunk's message indexes and checks with array operations that they are
exactly the chain of records the plain walk would follow: every indexed offset
a message record whose end is the next one's start, the bytes between them only
schema and channel records, the last one ending at the chunk's end. Message
indexes carry no CRC of their own, so anything short of that (a missing, extra
or misplaced entry, a message outside its chunk's time span) gives None, and
the caller walks the chunk the plain way, which reads the same messages or
gives the same verdict. Either way the result is a :class:`ChunkBatch`, with no
Python object for each message of the channels asked for as columns.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from bench.log.mcap_records import OPCODE_NAMES, RECORD_PREFIX_BYTES, ChunkIndex, Op, RecordError

_PREFIX = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<HIQQ")  # channel, sequence, log time ns, publish time ns
_INDEX_HEAD = struct.Struct("<BQHI")  # opcode, record length, channel, entries' byte length
HEADER_BYTES = RECORD_PREFIX_BYTES + _MESSAGE_HEAD.size
MAX_GAPS = 64  # stretches of schema and channel records between messages: a few per chunk in any run log


@dataclass
class ChunkBatch:
    """One chunk's messages of the channels asked for, each list in file order: those of the channels asked for
    as columns by channel, (log times ns, publish times ns, data), and the others one tuple each."""

    messages: list[tuple[int, int, int, int, bytes]]  # (channel, sequence, log time ns, publish time ns, data)
    columns: dict[int, tuple[list[int], list[int], list[bytes]]]


def walk_chunk(index: ChunkIndex, data: bytes, wanted: set[int], columns: set[int] = frozenset()) -> ChunkBatch:
    """The chunk's records one by one, every bound checked, gathering the messages of ``wanted``; RecordError
    (at the chunk's offset) for what no run log holds."""
    at, first, last = index.chunk_start_offset, index.message_start_time, index.message_end_time
    batch = ChunkBatch([], {channel: ([], [], []) for channel in columns})
    messages, gathered = batch.messages, batch.columns
    prefix, head = _PREFIX.unpack_from, _MESSAGE_HEAD.unpack_from
    pos, end = 0, len(data)
    while pos < end:
        if end - pos < RECORD_PREFIX_BYTES:
            raise RecordError("a chunk ends in the middle of a record header", at)
        opcode, length = prefix(data, pos)
        body = pos + RECORD_PREFIX_BYTES
        pos = body + length
        if pos > end:
            raise RecordError("a record in a chunk runs past the chunk's end", at)
        if opcode == Op.MESSAGE:
            if length < _MESSAGE_HEAD.size:
                raise RecordError("a message record is shorter than its fields", at)
            # the chunk's CRC has vouched for these bytes: only what is handed over is checked further
            if data[body] | data[body + 1] << 8 in wanted:
                channel, sequence, log_time, publish_time = head(data, body)
                if not first <= log_time <= last:
                    raise RecordError("a message's time lies outside its chunk's time span", at)
                column = gathered.get(channel)
                if column is None:
                    messages.append((channel, sequence, log_time, publish_time, data[body + _MESSAGE_HEAD.size:pos]))
                else:
                    column[0].append(log_time)
                    column[1].append(publish_time)
                    column[2].append(data[body + _MESSAGE_HEAD.size:pos])
        elif opcode not in (Op.SCHEMA, Op.CHANNEL):
            raise RecordError(f"a chunk holds a {OPCODE_NAMES.get(opcode, hex(opcode))} record", at)
    return batch


def indexed_offsets(index: ChunkIndex, block: bytes, block_start: int) -> np.ndarray | None:
    """The record offsets (within the chunk's records) that the chunk's message indexes list, sorted; ``block``:
    the file's bytes from ``block_start`` that hold them. None when they are not well-formed records there."""
    found = []
    for channel, offset in index.message_index_offsets.items():
        rel = offset - block_start
        if not 0 <= rel <= len(block) - _INDEX_HEAD.size:
            return None
        opcode, length, named, size = _INDEX_HEAD.unpack_from(block, rel)
        start = rel + _INDEX_HEAD.size
        if opcode != Op.MESSAGE_INDEX or named != channel or size % 16 or length != 6 + size \
                or start + size > len(block):
            return None
        found.append(np.frombuffer(block, dtype="<u8", count=size // 8, offset=start)[1::2])
    return np.sort(np.concatenate(found)) if found else None


def _u64_at(d: np.ndarray, pos: np.ndarray) -> np.ndarray:
    """The little-endian unsigned 64-bit integers at byte offsets ``pos`` of ``d``."""
    return d[pos[:, None] + np.arange(8)].view("<u8").ravel()


def _gaps_hold_no_message(data: bytes, gaps: list[tuple[int, int]]) -> bool:
    """Each stretch between indexed messages holds whole schema and channel records only."""
    for pos, end in gaps:
        while pos < end:
            if end - pos < RECORD_PREFIX_BYTES:
                return False
            opcode, length = _PREFIX.unpack_from(data, pos)
            pos += RECORD_PREFIX_BYTES + length
            if pos > end or opcode not in (Op.SCHEMA, Op.CHANNEL):
                return False
    return True


def indexed_walk(index: ChunkIndex, data: bytes, offsets: np.ndarray, wanted: set[int],
                 columns: set[int] = frozenset()) -> ChunkBatch | None:
    """What :func:`walk_chunk` gives, from the indexed record ``offsets`` checked to be exactly the records it
    would walk; None when they are not (the plain walk then decides)."""
    end = len(data)
    if not len(offsets) or int(offsets[-1]) > end - HEADER_BYTES:
        return None
    d = np.frombuffer(data, dtype=np.uint8)
    off = offsets.astype(np.int64)
    length = _u64_at(d, off + 1)
    if np.any(d[off] != Op.MESSAGE) or np.any(length < _MESSAGE_HEAD.size) or np.any(length > end):
        return None
    stops = off + RECORD_PREFIX_BYTES + length.astype(np.int64)
    starts_next = np.append(off[1:], end)
    broken = np.flatnonzero(stops != starts_next)
    if len(broken) > MAX_GAPS or np.any(stops[broken] > starts_next[broken]):
        return None
    gaps = [(0, int(off[0]))] if off[0] else []
    gaps += [(int(stops[i]), int(starts_next[i])) for i in broken]
    if not _gaps_hold_no_message(data, gaps):
        return None
    channel = d[off + 9].astype(np.int64) | d[off + 10].astype(np.int64) << 8
    mine = np.isin(channel, np.fromiter(wanted, dtype=np.int64, count=len(wanted)))
    off, stops, channel = off[mine], stops[mine], channel[mine]
    log_time = _u64_at(d, off + 15)
    if len(off) and (int(log_time.min()) < index.message_start_time
                     or int(log_time.max()) > index.message_end_time):
        return None
    return _batch(data, d, off, stops, channel, log_time, columns)


def _batch(data: bytes, d: np.ndarray, off: np.ndarray, stops: np.ndarray, channel: np.ndarray,
           log_time: np.ndarray, columns: set[int]) -> ChunkBatch:
    """The checked messages at ``off`` split into the columns' channels and the rest, each in file order."""
    batch = ChunkBatch([], {})
    publish_time = _u64_at(d, off + 23)
    rest = np.ones(len(off), dtype=bool)
    for c in columns:
        mine = channel == c
        rest &= ~mine
        batch.columns[c] = (log_time[mine].tolist(), publish_time[mine].tolist(), _slices(data, off[mine], stops[mine]))
    if rest.any():
        sequence = d[off[rest][:, None] + np.arange(11, 15)].view("<u4").ravel().tolist()
        batch.messages = list(zip(channel[rest].tolist(), sequence, log_time[rest].tolist(),
                                  publish_time[rest].tolist(), _slices(data, off[rest], stops[rest]), strict=True))
    return batch


def _slices(data: bytes, off: np.ndarray, stops: np.ndarray) -> list[bytes]:
    """Each message's data: the bytes after its header to its record's end."""
    return [data[a:b] for a, b in zip((off + HEADER_BYTES).tolist(), stops.tolist(), strict=True)]
