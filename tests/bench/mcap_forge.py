"""Forging MCAP files for the integrity tests: raw records, rewritten summaries with valid CRCs, bombs.

The attacks these build are the ones a damaged disk or a hostile file makes: a
byte changed anywhere, a summary that lies but carries a correct CRC, a chunk
that inflates to far more than it declares.
"""

from __future__ import annotations

import struct
import zlib

import zstandard

from bench.log.mcap_records import FOOTER_BYTES, MAGIC, RECORD_PREFIX_BYTES, Op, split_records


def record(opcode: int, body: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(body)) + body


def text(s: str) -> bytes:
    raw = s.encode()
    return struct.pack("<I", len(raw)) + raw


def footer_of(data: bytes) -> tuple[int, int, int]:
    offset = len(data) - len(MAGIC) - FOOTER_BYTES
    return struct.unpack_from("<QQI", data, offset + RECORD_PREFIX_BYTES)


def summary_records(data: bytes) -> list[tuple[int, int, bytes]]:
    """(file offset, opcode, body) of each record of the summary section."""
    start, _, _ = footer_of(data)
    end = len(data) - len(MAGIC) - FOOTER_BYTES
    return [(off, op, bytes(body)) for off, op, body in split_records(data[start:end], start, "summary")]


def with_summary_crc(data: bytes) -> bytes:
    """``data`` with its footer's summary CRC computed again over its (altered) summary."""
    start, offset_start, _ = footer_of(data)
    footer_at = len(data) - len(MAGIC) - FOOTER_BYTES
    head = struct.pack("<BQQQ", Op.FOOTER, FOOTER_BYTES - RECORD_PREFIX_BYTES, start, offset_start)
    crc = zlib.crc32(head, zlib.crc32(data[start:footer_at]))
    out = bytearray(data)
    struct.pack_into("<I", out, footer_at + RECORD_PREFIX_BYTES + 16, crc)
    return bytes(out)


def patch_statistics(data: bytes, **changes: int) -> bytes:
    """Change fields of the summary's statistics record in place, and make the summary CRC valid again."""
    fields = ("message_count", "schema_count", "channel_count", "attachment_count", "metadata_count", "chunk_count",
              "message_start_time", "message_end_time")
    layout = "<QHIIIIQQ"
    offset = next(off for off, op, _ in summary_records(data) if op == Op.STATISTICS)
    out = bytearray(data)
    values = dict(zip(fields, struct.unpack_from(layout, out, offset + RECORD_PREFIX_BYTES), strict=True))
    values.update(changes)
    struct.pack_into(layout, out, offset + RECORD_PREFIX_BYTES, *(values[f] for f in fields))
    return with_summary_crc(bytes(out))


def flood_log(megabytes: int) -> bytes:
    """A small MCAP whose one chunk honestly declares ``megabytes`` MiB of the smallest message records (sizes
    true, CRC valid): not a bomb by size, but millions of records for a reader to walk."""
    message = record(Op.MESSAGE, struct.pack("<HIQQ", 1, 0, 1_700_000_000_100_000_000, 0))
    records = message * ((megabytes << 20) // len(message))
    return bomb_log(0, len(records), records=records)


def bomb_log(inflated_bytes: int, declared_bytes: int, records: bytes | None = None) -> bytes:
    """A small, well-formed MCAP whose one chunk inflates to ``inflated_bytes`` while declaring ``declared_bytes``
    (no chunk CRC, summary CRC valid): the decompression bomb. ``records`` replaces the zeros it inflates to."""
    compressor = zstandard.ZstdCompressor(level=1)
    stream = compressor.compressobj()
    zero = bytes(1 << 20)
    if records is not None:
        payload = zstandard.ZstdCompressor(level=19).compress(records)
    else:
        payload = b"".join(stream.compress(zero) for _ in range(inflated_bytes // len(zero))) + stream.flush()
    schema = record(Op.SCHEMA, struct.pack("<H", 1) + text("s") + text("jsonschema") + struct.pack("<I", 2) + b"{}")
    channel = record(Op.CHANNEL, struct.pack("<HH", 1, 1) + text("/imu/sample") + text("json") + struct.pack("<I", 0))
    t0, t1 = 1_700_000_000_000_000_000, 1_700_000_000_500_000_000
    chunk_body = struct.pack("<QQQI", t0, t1, declared_bytes, 0) + text("zstd") + struct.pack("<Q", len(payload)) \
        + payload
    head = MAGIC + record(Op.HEADER, text("") + text("forge"))
    data = head + schema + channel
    chunk_at = len(data)
    data += record(Op.CHUNK, chunk_body)
    chunk_length = len(data) - chunk_at
    data_crc = zlib.crc32(data)
    data += record(Op.DATA_END, struct.pack("<I", data_crc))
    summary_start = len(data)
    index = struct.pack("<QQQQ", t0, t1, chunk_at, chunk_length) + struct.pack("<I", 0) + struct.pack("<Q", 0) \
        + text("zstd") + struct.pack("<QQ", len(payload), declared_bytes)
    stats = struct.pack("<QHIIIIQQ", 1, 1, 1, 0, 0, 1, t0, t1) + struct.pack("<I", 10) + struct.pack("<HQ", 1, 1)
    summary = schema + channel + record(Op.CHUNK_INDEX, index) + record(Op.STATISTICS, stats)
    data += summary
    footer_body = struct.pack("<QQ", summary_start, 0)
    crc = zlib.crc32(struct.pack("<BQ", Op.FOOTER, 20) + footer_body, zlib.crc32(summary))
    return data + record(Op.FOOTER, footer_body + struct.pack("<I", crc)) + MAGIC
