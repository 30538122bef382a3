"""The indexed walk of a chunk (message indexes checked with numpy) gives exactly what the record-by-record walk
gives, and gives up (None: the plain walk decides) on any index that is not exactly the chunk's records."""

from __future__ import annotations

import struct
from dataclasses import replace

import numpy as np
import pytest

from bench.log.mcap_reader import McapFile
from bench.log.mcap_records import OPCODE_NAMES, ChunkIndex, Op, RecordError
from bench.log.mcap_walk import indexed_offsets, indexed_walk, walk_chunk
from tests.conftest import DATA

LOGS = sorted((DATA / "logs").glob("*.mcap"))
T0 = 1_800_000_000_000_000_000


def record(opcode: int, body: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(body)) + body


def message(channel: int, sequence: int, log_ns: int, publish_ns: int, data: bytes) -> bytes:
    return record(Op.MESSAGE, struct.pack("<HIQQ", channel, sequence, log_ns, publish_ns) + data)


def chunk(*records: bytes) -> tuple[bytes, np.ndarray, ChunkIndex]:
    """The records as a chunk's data, the offsets of its message records, and an index entry for it."""
    data, offsets, at = b"".join(records), [], 0
    for r in records:
        if r[0] == Op.MESSAGE:
            offsets.append(at)
        at += len(r)
    index = ChunkIndex(T0, T0 + 10**9, 4096, 0, {}, 0, "", 0, len(data))
    return data, np.array(offsets, dtype=np.uint64), index


CHANNEL = record(Op.CHANNEL, struct.pack("<HH", 1, 1) + b"\0" * 12)
MESSAGES = [message(1 + i % 2, i, T0 + 1000 * i, T0 + 1000 * i - 7, b'{"n":%d}' % i) for i in range(6)]


@pytest.mark.parametrize("columns", [set(), {1}, {1, 2}])
def test_a_well_indexed_chunk_reads_as_the_plain_walk_reads_it(columns):
    data, offsets, index = chunk(CHANNEL, *MESSAGES[:3], CHANNEL, *MESSAGES[3:])
    fast = indexed_walk(index, data, offsets, {1, 2}, columns)
    assert fast is not None and fast == walk_chunk(index, data, {1, 2}, columns)
    assert sum(len(c[2]) for c in fast.columns.values()) + len(fast.messages) == 6
    only_one = indexed_walk(index, data, offsets, {2}, set())
    assert [m[1] for m in only_one.messages] == [1, 3, 5] and only_one.messages[0][3] == T0 + 1000 - 7


@pytest.mark.parametrize("tamper", [
    lambda o: o[1:],  # an entry missing: a message in a gap
    lambda o: o[:-1],  # the last message not indexed: the chain ends early
    lambda o: np.append(o, o[2]),  # an entry twice
    lambda o: o + np.uint64(1),  # every offset one byte late
    lambda o: np.append(o, np.uint64(10**6)),  # an offset past the chunk
    lambda o: np.where(o == o[3], o[3] - np.uint64(len(CHANNEL)), o),  # pointing at the channel record
])
def test_an_index_that_is_not_exactly_the_records_gives_way_to_the_plain_walk(tamper):
    data, offsets, index = chunk(CHANNEL, *MESSAGES[:3], CHANNEL, *MESSAGES[3:])
    assert indexed_walk(index, data, np.sort(tamper(offsets)), {1, 2}, {1}) is None


def test_records_no_run_log_holds_are_left_to_the_plain_walk_and_its_verdict():
    attachment = record(Op.ATTACHMENT, b"\0" * 40)
    data, offsets, index = chunk(CHANNEL, MESSAGES[0], attachment, MESSAGES[1])
    assert indexed_walk(index, data, offsets, {1, 2}) is None
    with pytest.raises(RecordError, match=f"a chunk holds a {OPCODE_NAMES[Op.ATTACHMENT]} record"):
        walk_chunk(index, data, {1, 2})
    long = MESSAGES[0][:1] + struct.pack("<Q", 2**64 - 1) + MESSAGES[0][9:]  # a length that wraps past 2**63
    data, offsets, index = chunk(long, MESSAGES[1])
    assert indexed_walk(index, data, np.array([0, len(long)], dtype=np.uint64), {1, 2}) is None
    with pytest.raises(RecordError, match="runs past the chunk's end"):
        walk_chunk(index, data, {1, 2})


def test_a_message_outside_its_chunks_time_span_is_refused_as_before():
    data, offsets, index = chunk(*MESSAGES)
    late = replace(index, message_end_time=T0 + 4000)
    assert indexed_walk(late, data, offsets, {1}) is not None  # message 5 (after the span) is not wanted
    assert indexed_walk(late, data, offsets, {2}) is None
    with pytest.raises(RecordError, match="time lies outside its chunk's time span"):
        walk_chunk(late, data, {2})


def test_message_indexes_are_read_only_when_well_formed():
    entries = struct.pack("<4Q", T0, 0, T0 + 1, 40)
    block = record(Op.MESSAGE_INDEX, struct.pack("<HI", 3, len(entries)) + entries)
    index = ChunkIndex(T0, T0 + 1, 0, 100, {3: 100}, len(block), "", 0, 0)
    assert indexed_offsets(index, block, 100).tolist() == [0, 40]
    assert indexed_offsets(replace(index, message_index_offsets={4: 100}), block, 100) is None  # another channel
    assert indexed_offsets(replace(index, message_index_offsets={3: 101}), block, 100) is None
    assert indexed_offsets(index, block[:-1], 100) is None
    assert indexed_offsets(index, bytes([Op.CHUNK]) + block[1:], 100) is None


@pytest.mark.parametrize("log", LOGS, ids=[p.name for p in LOGS])
def test_every_chunk_of_the_recorded_logs_is_read_by_its_index_to_the_plain_walks_result(log):
    with McapFile(log) as mcap:
        summary = mcap.summary()
        wanted = set(summary.channels)
        bulk = {cid for cid, c in summary.channels.items() if c.topic == "/imu/sample"} or {min(wanted)}
        for index in summary.chunk_indexes:
            data = mcap.chunk_records(index)
            offsets = mcap._indexed_offsets(index)
            assert offsets is not None
            fast = indexed_walk(index, data, offsets, wanted, bulk)
            assert fast is not None and fast == walk_chunk(index, data, wanted, bulk)


def test_a_forged_index_in_a_real_log_changes_nothing_read(monkeypatch):
    log = DATA / "logs" / "six_position_emulated_crc.mcap"
    with McapFile(log) as mcap:
        summary = mcap.summary()
        plain = [walk_chunk(i, mcap.chunk_records(i), set(summary.channels), {1})
                 for i in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)]
        real = McapFile._indexed_offsets
        monkeypatch.setattr(McapFile, "_indexed_offsets", lambda self, index: real(self, index)[::2])
        assert list(mcap.chunk_batches(summary, summary.channels, {1})) == plain
        monkeypatch.setattr(McapFile, "_indexed_offsets", lambda self, index: None)
        assert list(mcap.chunk_batches(summary, summary.channels, {1})) == plain


def test_a_damaged_chunk_is_named_as_before():
    data, _, index = chunk(*MESSAGES)
    with pytest.raises(RecordError) as plain:
        walk_chunk(index, data[:-3], {1, 2})
    assert str(plain.value) == "a record in a chunk runs past the chunk's end"
