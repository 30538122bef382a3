"""A checking reader of MCAP files: every CRC, every bound, and a summary that must agree with itself.

What each command trusts is checked before it is used: the summary section
against its CRC (which also covers the footer's offsets) and against itself
(counts, times, offsets inside the file, sizes a file of this length can
hold); each chunk against its index, its declared size and its CRC; each
metadata record against its index and, when the bench wrote it, its own CRC
(so that ``bench log info`` can check what it shows without reading the whole
file); and, for the commands that read the messages, the data section's CRC.
A problem raises :class:`DamagedLog`, one sentence that names what is wrong
and where.
"""

from __future__ import annotations

import heapq
import struct
import zlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import BinaryIO

from bench.log.mcap_inflate import inflate
from bench.log.mcap_records import (
    FOOTER_BYTES,
    MAGIC,
    MAX_RECORD_BYTES,
    MIN_MESSAGE_RECORD_BYTES,
    OPCODE_NAMES,
    PARSERS,
    RECORD_PREFIX_BYTES,
    Channel,
    ChunkIndex,
    DataEnd,
    Footer,
    Message,
    Metadata,
    MetadataIndex,
    Op,
    RecordError,
    Schema,
    Statistics,
    SummaryOffset,
    parse,
    split_records,
)
from bench.log.mcap_walk import ChunkBatch, indexed_offsets, indexed_walk, walk_chunk
from bench.log.schema import METADATA_CRC_KEY, metadata_crc_ok

DATA_END_BYTES = RECORD_PREFIX_BYTES + 4
_PREFIX = struct.Struct("<BQ")
_MESSAGE_HEAD = struct.Struct("<HIQQ")
_CHUNK_INDEX_HEAD = struct.Struct("<QQQQI")
_SIZES = struct.Struct("<QQ")
_U16 = struct.Struct("<H")
CRC_BLOCK_BYTES = 1 << 20
MAX_SUMMARY_BYTES = 256 * 1024 * 1024
MAX_INDEX_SLACK_BYTES = 1 << 16  # message indexes: 16 bytes per message of 31 or more, and 15 per channel


class DamagedLog(Exception):
    """The file is not the MCAP log it claims to be; the message says what and where (no path: callers add it)."""


@dataclass
class Summary:
    footer: Footer
    data_end_offset: int  # where the Data End record starts (the data section's CRC covers every byte before it)
    data_section_crc: int  # 0: the writer did not compute one (logs written before adcs-bench 0.2)
    schema_records: list[tuple[int, memoryview]] = field(default_factory=list)  # (file offset, body)
    channels: dict[int, Channel] = field(default_factory=dict)
    statistics: Statistics | None = None
    chunk_index_records: list[tuple[int, memoryview]] = field(default_factory=list)  # (file offset, body)
    metadata_indexes: list[MetadataIndex] = field(default_factory=list)
    attachment_index_count: int = 0
    summary_offsets: list[SummaryOffset] = field(default_factory=list)

    @cached_property
    def schemas(self) -> dict[int, Schema]:
        """Parsed when asked for: the summary-only readers need just their ids."""
        try:
            return {s.id: s for s in (parse(Op.SCHEMA, body, offset) for offset, body in self.schema_records)}
        except RecordError as exc:
            raise _damaged(str(exc), exc.offset) from None

    @cached_property
    def schema_ids(self) -> set[int]:
        if any(len(body) < 2 for _, body in self.schema_records):
            raise _damaged("a schema record is shorter than its fields")
        return {_U16.unpack_from(body, 0)[0] for _, body in self.schema_records}

    @cached_property
    def chunk_indexes(self) -> list[ChunkIndex]:
        """Parsed only when the messages are read: the summary-only readers need just their spans and sizes."""
        try:
            return [parse(Op.CHUNK_INDEX, body, offset) for offset, body in self.chunk_index_records]
        except RecordError as exc:
            raise _damaged(str(exc), exc.offset) from None

    def topic_ids(self, topics: Iterable[str] | None) -> dict[int, str]:
        wanted = None if topics is None else set(topics)
        return {cid: ch.topic for cid, ch in self.channels.items() if wanted is None or ch.topic in wanted}


def _damaged(what: str, offset: int | None = None) -> DamagedLog:
    return DamagedLog(what if offset is None else f"{what} (at byte {offset})")


class McapFile:
    """An MCAP file opened for checked reading. Use as a context manager."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._fh: BinaryIO = self.path.open("rb")
        self.size = self._fh.seek(0, 2)

    def __enter__(self) -> McapFile:
        return self

    def __exit__(self, *exc) -> None:
        self._fh.close()

    # ------------------------------------------------------------------ raw access
    def read_at(self, offset: int, length: int) -> bytes:
        if offset < 0 or length < 0 or offset + length > self.size:
            raise _damaged(f"a record claims bytes {offset}..{offset + length} of a {self.size}-byte file")
        self._fh.seek(offset)
        data = self._fh.read(length)
        if len(data) != length:
            raise _damaged(f"the file ended while reading bytes {offset}..{offset + length}")
        return data

    def record_at(self, offset: int, length: int, opcode: int):
        """The record of ``opcode`` that an index says spans ``length`` bytes from ``offset``."""
        if not RECORD_PREFIX_BYTES <= length <= MAX_RECORD_BYTES:
            raise _damaged(f"an index gives a {OPCODE_NAMES[opcode]} record an impossible length {length}", offset)
        raw = self.read_at(offset, length)
        found, (body_length,) = raw[0], struct.unpack_from("<Q", raw, 1)
        if found != opcode or body_length != length - RECORD_PREFIX_BYTES:
            raise _damaged(f"the index points to no {OPCODE_NAMES[opcode]} record", offset)
        try:
            return parse(opcode, memoryview(raw)[RECORD_PREFIX_BYTES:], offset)
        except RecordError as exc:
            raise _damaged(str(exc), exc.offset) from None

    def is_finished(self) -> bool:
        if self.size < 2 * len(MAGIC) + FOOTER_BYTES:
            return False
        return self.read_at(self.size - len(MAGIC), len(MAGIC)) == MAGIC

    def footer(self) -> Footer:
        offset = self.size - len(MAGIC) - FOOTER_BYTES
        raw = self.read_at(offset, FOOTER_BYTES)
        if raw[0] != Op.FOOTER or struct.unpack_from("<Q", raw, 1)[0] != FOOTER_BYTES - RECORD_PREFIX_BYTES:
            raise _damaged("the file ends with the MCAP magic but not with a footer record", offset)
        return parse(Op.FOOTER, memoryview(raw)[RECORD_PREFIX_BYTES:], offset)

    # ------------------------------------------------------------------ summary
    def summary(self) -> Summary:
        """The summary section, checked against its CRC and against itself; DamagedLog when anything is off."""
        if self.size < len(MAGIC) or self.read_at(0, len(MAGIC)) != MAGIC:
            raise _damaged("the file does not start with the MCAP magic bytes")
        footer = self.footer()
        footer_offset = self.size - len(MAGIC) - FOOTER_BYTES
        end = footer.summary_start or footer_offset
        if not len(MAGIC) + DATA_END_BYTES <= end <= footer_offset:
            raise _damaged(f"the footer's summary start {footer.summary_start} lies outside the file")
        summary_bytes = self.read_at(end, footer_offset - end)
        if len(summary_bytes) > MAX_SUMMARY_BYTES:
            raise _damaged(f"the summary section claims {len(summary_bytes)} bytes")
        if footer.summary_crc:
            footer_head = struct.pack("<BQQQ", Op.FOOTER, FOOTER_BYTES - RECORD_PREFIX_BYTES, footer.summary_start,
                                      footer.summary_offset_start)
            if zlib.crc32(footer_head, zlib.crc32(summary_bytes)) != footer.summary_crc:
                raise _damaged("the summary section's CRC does not match its contents")
        data_end = self.read_at(end - DATA_END_BYTES, DATA_END_BYTES)
        if data_end[0] != Op.DATA_END or struct.unpack_from("<Q", data_end, 1)[0] != 4:
            raise _damaged("no Data End record precedes the summary", end - DATA_END_BYTES)
        (data_crc,) = struct.unpack_from("<I", data_end, RECORD_PREFIX_BYTES)
        summary = Summary(footer, end - DATA_END_BYTES, data_crc)
        try:
            _fill(summary, split_records(summary_bytes, end, "the summary section"))
        except RecordError as exc:
            raise _damaged(str(exc), exc.offset) from None
        _check_summary(summary, end, footer_offset)
        return summary

    def data_section_crc_ok(self, summary: Summary) -> bool | None:
        """True/False: the data section matches/does not match its CRC; None: the log was written without one."""
        if not summary.data_section_crc:
            return None
        crc, pos = 0, 0
        self._fh.seek(0)
        while pos < summary.data_end_offset:
            block = self._fh.read(min(CRC_BLOCK_BYTES, summary.data_end_offset - pos))
            if not block:
                return False
            crc = zlib.crc32(block, crc)
            pos += len(block)
        return crc == summary.data_section_crc

    def metadata(self, summary: Summary) -> dict[str, dict[str, str]]:
        """Every metadata record the summary indexes, each checked against its index and its own CRC (or, for a
        record without one, against the data section's CRC when the file has one)."""
        out: dict[str, dict[str, str]] = {}
        unsealed = False  # a record without its CRC entry: an older log's, or one whose entry was damaged
        for index in summary.metadata_indexes:
            record: Metadata = self.record_at(index.offset, index.length, Op.METADATA)
            if record.name != index.name:
                raise _damaged(f"the metadata record {record.name[:40]!r} is indexed as {index.name[:40]!r}",
                               index.offset)
            if not metadata_crc_ok(record.metadata):
                raise _damaged(f"the {record.name[:40]!r} metadata record does not match its CRC", index.offset)
            unsealed = unsealed or METADATA_CRC_KEY not in record.metadata
            out[record.name] = record.metadata
        if unsealed and self.data_section_crc_ok(summary) is False:  # then only the whole data section can tell
            raise _damaged("the metadata records do not match the data section's CRC")
        return out

    def last_message(self, summary: Summary, topic: str) -> Message | None:
        """The last message of ``topic``, from the one chunk that holds it last (its CRC checked)."""
        ids = set(summary.topic_ids({topic}))
        chunks = [c for c in summary.chunk_indexes if ids & set(c.message_index_offsets)]
        if not chunks:
            return None
        found = list(self._chunk_messages(summary, max(chunks, key=lambda c: c.message_end_time), ids))
        return max(found, key=lambda m: m.log_time) if found else None

    # ------------------------------------------------------------------ messages
    def chunk_records(self, index: ChunkIndex) -> bytes:
        """The decompressed records of the chunk ``index`` describes, checked against the index and the CRC."""
        chunk = self.record_at(index.chunk_start_offset, index.chunk_length, Op.CHUNK)
        if (chunk.message_start_time, chunk.message_end_time, chunk.uncompressed_size, chunk.compression,
                len(chunk.payload)) != (index.message_start_time, index.message_end_time, index.uncompressed_size,
                                        index.compression, index.compressed_size):
            raise _damaged("a chunk does not match its index entry", index.chunk_start_offset)
        try:
            return inflate(chunk, index.chunk_start_offset)
        except RecordError as exc:
            raise _damaged(str(exc), exc.offset) from None

    def messages(self, summary: Summary, channel_ids: Iterable[int], log_time_order: bool = True
                 ) -> Iterator[Message]:
        """The messages of these channels, chunk by chunk; in log-time order (ties in file order) or file order."""
        wanted = set(channel_ids) & set(summary.channels)
        indexes = sorted(summary.chunk_indexes, key=(lambda c: (c.message_start_time, c.chunk_start_offset))
                         if log_time_order else (lambda c: c.chunk_start_offset))
        if not log_time_order:
            for index in indexes:
                yield from self._chunk_messages(summary, index, wanted)
            return
        heap: list[tuple[int, int, Message]] = []
        serial = 0
        for index in indexes:
            while heap and heap[0][0] < index.message_start_time:
                yield heapq.heappop(heap)[2]
            for message in self._chunk_messages(summary, index, wanted):
                heapq.heappush(heap, (message.log_time, serial, message))
                serial += 1
        while heap:
            yield heapq.heappop(heap)[2]

    def _chunk_messages(self, summary: Summary, index: ChunkIndex, wanted: set[int]) -> Iterator[Message]:
        """The chunk's messages of the ``wanted`` channels, every bound checked (see :mod:`bench.log.mcap_walk`)."""
        for channel, sequence, log_time, publish_time, data in self._walk(index, wanted, set()).messages:
            yield Message(channel, sequence, log_time, publish_time, data)

    def chunk_batches(self, summary: Summary, channel_ids: Iterable[int], columns: Iterable[int] = ()
                      ) -> Iterator[ChunkBatch]:
        """The messages of these channels chunk by chunk in file order, with the same checks as :meth:`messages`
        and no object for each message of the ``columns`` channels (the bulk of a log: the hot path of
        re-analysis and replay)."""
        wanted = set(channel_ids) & set(summary.channels)
        bulk = set(columns) & wanted
        for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            yield self._walk(index, wanted, bulk)

    def _walk(self, index: ChunkIndex, wanted: set[int], columns: set[int]) -> ChunkBatch:
        """One chunk's messages: by its message indexes when they prove to be its records, else record by record."""
        data = self.chunk_records(index)
        offsets = self._indexed_offsets(index)
        batch = None if offsets is None else indexed_walk(index, data, offsets, wanted, columns)
        try:
            return batch if batch is not None else walk_chunk(index, data, wanted, columns)
        except RecordError as exc:
            raise _damaged(str(exc), exc.offset) from None

    def _indexed_offsets(self, index: ChunkIndex):
        """The record offsets the chunk's message indexes list (None: none there, or not well-formed); these
        bytes carry no CRC of their own, so nothing here is trusted, and nothing here raises."""
        start, size = index.chunk_start_offset + index.chunk_length, index.message_index_length
        if not index.message_index_offsets or size > index.uncompressed_size + MAX_INDEX_SLACK_BYTES \
                or start + size > self.size:
            return None
        return indexed_offsets(index, self.read_at(start, size), start)

def _fill(summary: Summary, records) -> None:
    for offset, opcode, body in records:
        record = None if opcode in (Op.CHUNK_INDEX, Op.SCHEMA) else parse(opcode, body, offset)
        if opcode == Op.SCHEMA:
            summary.schema_records.append((offset, body))
        elif opcode == Op.CHANNEL:
            summary.channels[record.id] = record
        elif opcode == Op.STATISTICS:
            if summary.statistics is not None:
                raise RecordError("the summary holds two statistics records", offset)
            summary.statistics = record
        elif opcode == Op.CHUNK_INDEX:
            summary.chunk_index_records.append((offset, body))
        elif opcode == Op.METADATA_INDEX:
            summary.metadata_indexes.append(record)
        elif opcode == Op.ATTACHMENT_INDEX:
            summary.attachment_index_count += 1
        elif opcode == Op.SUMMARY_OFFSET:
            summary.summary_offsets.append(record)
        elif opcode not in PARSERS or isinstance(record, DataEnd):
            continue
        else:
            raise RecordError(f"the summary holds a {OPCODE_NAMES[opcode]} record", offset)


def _chunk_spans(records: list[tuple[int, memoryview]]) -> list[tuple[int, int, int, int, int, int]]:
    """(start time, end time, offset, length, compressed size, uncompressed size) of each chunk index record,
    with two struct calls each (a long log has thousands; ``bench log info`` must stay fast on it)."""
    spans = []
    for offset, body in records:
        if len(body) < _CHUNK_INDEX_HEAD.size + 16:
            raise _damaged("a chunk index record is shorter than its fields", offset)
        start, end, chunk_offset, length, _ = _CHUNK_INDEX_HEAD.unpack_from(body, 0)
        compressed, uncompressed = _SIZES.unpack_from(body, len(body) - 16)
        spans.append((start, end, chunk_offset, length, compressed, uncompressed))
    return spans


def _check_summary(s: Summary, summary_start: int, footer_offset: int) -> None:
    """The summary must describe a file like this one: the checks a valid CRC cannot make for a forged file."""
    data_end = s.data_end_offset
    for channel in s.channels.values():
        if channel.schema_id and channel.schema_id not in s.schema_ids:
            raise _damaged(f"channel {channel.id} ({channel.topic[:40]!r}) names schema {channel.schema_id}, "
                           "which the summary does not hold")
    spans = _chunk_spans(s.chunk_index_records)
    previous_end = len(MAGIC)
    for start, end, offset, length, compressed, _ in sorted(spans, key=lambda c: c[2]):
        if offset < previous_end or offset + length > data_end:
            raise _damaged("a chunk index entry points outside the data section or into another chunk", offset)
        if start > end or compressed >= length:
            raise _damaged("a chunk index entry's times or sizes contradict each other", offset)
        previous_end = offset + length
    for m in s.metadata_indexes:
        if m.offset < len(MAGIC) or m.offset + m.length > data_end:
            raise _damaged(f"the metadata index entry {m.name[:40]!r} points outside the data section")
    for o in s.summary_offsets:
        if o.group_start < summary_start or o.group_start + o.group_length > footer_offset:
            raise _damaged("a summary offset points outside the summary section")
    stats = s.statistics
    if stats is None:
        raise _damaged("the summary holds no statistics record")
    counted = {"channel": (stats.channel_count, len(s.channels)),
               "schema": (stats.schema_count, len(s.schema_ids)),
               "chunk": (stats.chunk_count, len(spans)),
               "metadata": (stats.metadata_count, len(s.metadata_indexes)),
               "attachment": (stats.attachment_count, s.attachment_index_count)}
    for what, (claimed, indexed) in counted.items():
        if claimed != indexed:
            raise _damaged(f"the statistics count {claimed} {what} records but the summary indexes {indexed}")
    if sum(stats.channel_message_counts.values()) != stats.message_count:
        raise _damaged(f"the statistics count {stats.message_count} messages but their per-channel counts add up "
                       f"to {sum(stats.channel_message_counts.values())}")
    if any(cid not in s.channels for cid in stats.channel_message_counts):
        raise _damaged("the statistics count messages of a channel the log does not have")
    room = sum(c[5] for c in spans) if spans else data_end
    if stats.message_count * MIN_MESSAGE_RECORD_BYTES > room:
        raise _damaged(f"the statistics count {stats.message_count} messages, more than the log's "
                       f"{room} bytes of records can hold")
    if stats.message_count and stats.message_start_time > stats.message_end_time:
        raise _damaged("the statistics say the messages end before they start")
    if spans and stats.message_count and (min(c[0] for c in spans) != stats.message_start_time
                                          or max(c[1] for c in spans) != stats.message_end_time):
        raise _damaged("the statistics' time span differs from the chunks' time spans")
