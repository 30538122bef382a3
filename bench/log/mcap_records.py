"""MCAP records parsed with bounds, for reading logs that may be damaged or forged.

The ``mcap`` package's reader trusts what it reads: a length field sends it
reading past the end of a record, a chunk's compressed payload is inflated to
whatever it expands to (a 33 KB file took gigabytes), and the summary's CRC is
never checked. Here every length is checked against what holds it before
anything is allocated, a chunk is inflated to at most the size its own header
declares (and never beyond :data:`MAX_CHUNK_BYTES`: :mod:`bench.log.mcap_inflate`),
and every malformed field raises :class:`RecordError` with the byte where it happened.

Layouts follow the MCAP specification (https://mcap.dev/spec), version 0.
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass, field

MAGIC = b"\x89MCAP0\r\n"
RECORD_PREFIX_BYTES = 9  # opcode (1) + record length (8)
FOOTER_BYTES = RECORD_PREFIX_BYTES + 8 + 8 + 4
MESSAGE_PREFIX_BYTES = 2 + 4 + 8 + 8  # channel id, sequence, log time, publish time
MIN_MESSAGE_RECORD_BYTES = RECORD_PREFIX_BYTES + MESSAGE_PREFIX_BYTES
MAX_CHUNK_BYTES = 32 * 1024 * 1024  # uncompressed; the run log writes chunks of about 0.5 MiB, recover of 1 MiB
# Run logs compress 6- to 35-fold, but a message repeated word for word compresses far better (one warning
# repeated 5,714 times in a result went past 200-fold): a chunk claiming more than this is built to exhaust a
# reader; memory is bounded by MAX_CHUNK_BYTES anyway, this bounds the work a small file can demand.
MAX_COMPRESSION_RATIO = 2000
MAX_RECORD_BYTES = 256 * 1024 * 1024  # any other record


class Op:
    HEADER = 0x01
    FOOTER = 0x02
    SCHEMA = 0x03
    CHANNEL = 0x04
    MESSAGE = 0x05
    CHUNK = 0x06
    MESSAGE_INDEX = 0x07
    CHUNK_INDEX = 0x08
    ATTACHMENT = 0x09
    ATTACHMENT_INDEX = 0x0A
    STATISTICS = 0x0B
    METADATA = 0x0C
    METADATA_INDEX = 0x0D
    SUMMARY_OFFSET = 0x0E
    DATA_END = 0x0F


OPCODE_NAMES = {v: k.lower().replace("_", " ") for k, v in vars(Op).items() if not k.startswith("_")}


class RecordError(Exception):
    """A record that cannot be what it claims to be; ``offset`` is the file byte where it starts."""

    def __init__(self, message: str, offset: int | None = None):
        super().__init__(message)
        self.offset = offset


_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")


class Fields:
    """Reads the fields of one record's body in order, never past its end (every summary reader parses a few
    hundred of these per log, so each field is one bounds check and one struct call)."""

    def __init__(self, body: bytes | memoryview, offset: int, what: str):
        self.body, self.pos, self.size, self.offset, self.what = body, 0, len(body), offset, what

    def _short(self) -> RecordError:
        return RecordError(f"the {self.what} record is shorter than its fields", self.offset)

    def _span(self, n: int) -> tuple[int, int]:
        start, end = self.pos, self.pos + n
        if n < 0 or end > self.size:
            raise self._short()
        self.pos = end
        return start, end

    def _take(self, n: int) -> bytes:
        start, end = self._span(n)
        return bytes(self.body[start:end])

    def _number(self, layout: struct.Struct) -> int:
        start, _ = self._span(layout.size)
        return layout.unpack_from(self.body, start)[0]

    def u8(self) -> int:
        start, _ = self._span(1)
        return self.body[start]

    def u16(self) -> int:
        return self._number(_U16)

    def u32(self) -> int:
        return self._number(_U32)

    def u64(self) -> int:
        return self._number(_U64)

    def text(self) -> str:
        start, end = self._span(self._number(_U32))
        try:
            return str(self.body[start:end], "utf-8")
        except UnicodeDecodeError:
            raise RecordError(f"a text field of the {self.what} record is not UTF-8", self.offset) from None

    def blob32(self) -> bytes:
        return self._take(self._number(_U32))

    def blob64(self) -> bytes:
        return self._take(self._number(_U64))

    def rest(self) -> bytes:
        return self._take(self.size - self.pos)

    def block(self) -> Fields:
        """A uint32-length-prefixed block (a map or an array) as a reader of its own."""
        start, end = self._span(self._number(_U32))
        return Fields(self.body[start:end], self.offset, self.what)

    def at_end(self) -> bool:
        return self.pos >= self.size

    def text_map(self) -> dict[str, str]:
        block, out = self.block(), {}
        while not block.at_end():
            key = block.text()
            out[key] = block.text()
        return out


@dataclass(frozen=True)
class Footer:
    summary_start: int
    summary_offset_start: int
    summary_crc: int


@dataclass(frozen=True)
class Schema:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class Channel:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


@dataclass(frozen=True)
class Message:
    channel_id: int
    sequence: int
    log_time: int  # ns
    publish_time: int  # ns
    data: bytes


@dataclass(frozen=True)
class ChunkHeader:
    message_start_time: int
    message_end_time: int
    uncompressed_size: int
    uncompressed_crc: int
    compression: str
    payload: bytes


@dataclass(frozen=True)
class ChunkIndex:
    message_start_time: int
    message_end_time: int
    chunk_start_offset: int
    chunk_length: int
    message_index_offsets: dict[int, int]
    message_index_length: int
    compression: str
    compressed_size: int
    uncompressed_size: int


@dataclass(frozen=True)
class MessageIndex:
    channel_id: int
    entries: list[tuple[int, int]]  # (log time ns, offset in the uncompressed chunk)


@dataclass(frozen=True)
class Statistics:
    message_count: int
    schema_count: int
    channel_count: int
    attachment_count: int
    metadata_count: int
    chunk_count: int
    message_start_time: int
    message_end_time: int
    channel_message_counts: dict[int, int] = field(default_factory=dict)


@dataclass(frozen=True)
class Metadata:
    name: str
    metadata: dict[str, str]


@dataclass(frozen=True)
class MetadataIndex:
    offset: int
    length: int
    name: str


@dataclass(frozen=True)
class SummaryOffset:
    group_opcode: int
    group_start: int
    group_length: int


@dataclass(frozen=True)
class Attachment:
    crc_ok: bool
    name: str


@dataclass(frozen=True)
class DataEnd:
    data_section_crc: int


def _schema(f: Fields) -> Schema:
    return Schema(f.u16(), f.text(), f.text(), f.blob32())


def _channel(f: Fields) -> Channel:
    return Channel(f.u16(), f.u16(), f.text(), f.text(), f.text_map())


_MESSAGE_HEAD = struct.Struct("<HIQQ")
_CHUNK_INDEX_HEAD = struct.Struct("<QQQQI")
_CHUNK_INDEX_TAIL = struct.Struct("<QQ")


def _message(f: Fields) -> Message:
    """Messages are most of a log: read with one struct call (the hot path of every message reader)."""
    body = f.body
    if len(body) < _MESSAGE_HEAD.size:
        raise RecordError("the message record is shorter than its fields", f.offset)
    return Message(*_MESSAGE_HEAD.unpack_from(body, 0), bytes(body[_MESSAGE_HEAD.size:]))


def _chunk(f: Fields) -> ChunkHeader:
    return ChunkHeader(f.u64(), f.u64(), f.u64(), f.u32(), f.text(), f.blob64())


def _chunk_index(f: Fields) -> ChunkIndex:
    """One per chunk in the summary, read by every summary reader: struct calls rather than field by field."""
    body, size = f.body, len(f.body)
    if size < _CHUNK_INDEX_HEAD.size:
        raise RecordError("the chunk index record is shorter than its fields", f.offset)
    start, end, offset, length, map_bytes = _CHUNK_INDEX_HEAD.unpack_from(body, 0)
    pos = _CHUNK_INDEX_HEAD.size
    if map_bytes % 10 or pos + map_bytes + 12 > size:
        raise RecordError("the chunk index record's message index map does not fit it", f.offset)
    offsets = dict(struct.iter_unpack("<HQ", body[pos:pos + map_bytes])) if map_bytes else {}
    pos += map_bytes
    (index_length, n) = struct.unpack_from("<QI", body, pos)
    pos += 12
    if pos + n + _CHUNK_INDEX_TAIL.size > size:
        raise RecordError("the chunk index record is shorter than its fields", f.offset)
    try:
        compression = bytes(body[pos:pos + n]).decode("utf-8")
    except UnicodeDecodeError:
        raise RecordError("the chunk index record's compression is not UTF-8", f.offset) from None
    compressed, uncompressed = _CHUNK_INDEX_TAIL.unpack_from(body, pos + n)
    return ChunkIndex(start, end, offset, length, offsets, index_length, compression, compressed, uncompressed)


def _message_index(f: Fields) -> MessageIndex:
    channel = f.u16()
    block, entries = f.block(), []
    while not block.at_end():
        entries.append((block.u64(), block.u64()))
    return MessageIndex(channel, entries)


def _statistics(f: Fields) -> Statistics:
    head = (f.u64(), f.u16(), f.u32(), f.u32(), f.u32(), f.u32(), f.u64(), f.u64())
    block, counts = f.block(), {}
    while not block.at_end():
        channel = block.u16()
        counts[channel] = block.u64()
    return Statistics(*head, channel_message_counts=counts)


def _attachment(f: Fields) -> Attachment:
    start = f.pos
    f.u64(), f.u64()
    name = f.text()
    f.text(), f.blob64()
    covered = bytes(f.body[start:f.pos])
    crc = f.u32()
    return Attachment(crc == 0 or zlib.crc32(covered) == crc, name)


PARSERS = {
    Op.FOOTER: lambda f: Footer(f.u64(), f.u64(), f.u32()),
    Op.SCHEMA: _schema,
    Op.CHANNEL: _channel,
    Op.MESSAGE: _message,
    Op.CHUNK: _chunk,
    Op.MESSAGE_INDEX: _message_index,
    Op.CHUNK_INDEX: _chunk_index,
    Op.ATTACHMENT: _attachment,
    Op.STATISTICS: _statistics,
    Op.METADATA: lambda f: Metadata(f.text(), f.text_map()),
    Op.METADATA_INDEX: lambda f: MetadataIndex(f.u64(), f.u64(), f.text()),
    Op.SUMMARY_OFFSET: lambda f: SummaryOffset(f.u8(), f.u64(), f.u64()),
    Op.DATA_END: lambda f: DataEnd(f.u32()),
    Op.HEADER: lambda f: (f.text(), f.text()),
}


def parse(opcode: int, body: bytes | memoryview, offset: int):
    """The record of ``opcode`` in ``body``; None for an opcode this version does not know (skipped, as the
    specification asks)."""
    parser = PARSERS.get(opcode)
    if parser is None:
        return None
    return parser(Fields(body, offset, OPCODE_NAMES.get(opcode, f"0x{opcode:02x}")))


def split_records(data: bytes | memoryview, base_offset: int, what: str):
    """(offset, opcode, body) of each record in ``data`` (a chunk's records or a read slice), strictly:
    a record that runs past the end of ``data`` is an error, not the end."""
    pos, end = 0, len(data)
    while pos < end:
        if end - pos < RECORD_PREFIX_BYTES:
            raise RecordError(f"{what} ends in the middle of a record header", base_offset + pos)
        opcode = data[pos]
        (length,) = struct.unpack_from("<Q", data, pos + 1)
        body_start = pos + RECORD_PREFIX_BYTES
        if length > end - body_start:
            raise RecordError(f"a {OPCODE_NAMES.get(opcode, f'0x{opcode:02x}')} record in {what} claims "
                              f"{length} bytes but only {end - body_start} remain", base_offset + pos)
        yield base_offset + pos, opcode, memoryview(data)[body_start:body_start + length]
        pos = body_start + length
