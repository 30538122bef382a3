"""Walking an MCAP file record by record from its first byte, for the commands that must see everything.

``bench log verify`` walks the whole file to check every record and every
CRC and to hold the summary against what the records really are; ``recover``
and the summary of an unfinished log walk it to save or count what is whole.
The walk reads one record at a time (never more than the file holds), keeps
the data section's CRC as it goes, and stops at the first record that cannot
be framed, saying where.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import BinaryIO

from bench.log.mcap_inflate import inflate
from bench.log.mcap_records import (
    MAGIC,
    MAX_RECORD_BYTES,
    OPCODE_NAMES,
    RECORD_PREFIX_BYTES,
    ChunkHeader,
    Message,
    Op,
    RecordError,
    parse,
    split_records,
)


@dataclass
class Item:
    offset: int  # file byte where the record starts
    opcode: int
    length: int  # whole record, prefix included
    record: object
    data_crc_before: int  # CRC of every byte before this record (what a Data End record holds)


@dataclass
class ChunkContents:
    """What one chunk really holds."""

    records: list[tuple[int, int, object]] = field(default_factory=list)  # (offset in chunk, opcode, record)
    messages: dict[int, list[tuple[int, int]]] = field(default_factory=dict)  # channel -> [(log time, offset)]

    @property
    def message_records(self) -> Iterator[Message]:
        return (r for _, opcode, r in self.records if opcode == Op.MESSAGE)


class Walk:
    """Iterate :meth:`records`; afterwards ``problem`` and ``problem_offset`` say why it stopped early (if it did)."""

    def __init__(self, fh: BinaryIO, size: int):
        self.fh, self.size = fh, size
        self.problem = ""
        self.problem_offset: int | None = None
        self.ended_cleanly = False  # the footer and the closing magic were read

    def _fail(self, message: str, offset: int) -> None:
        self.problem, self.problem_offset = message, offset

    def records(self) -> Iterator[Item]:
        fh, size = self.fh, self.size
        fh.seek(0)
        if fh.read(len(MAGIC)) != MAGIC:
            self._fail("the file does not start with the MCAP magic bytes", 0)
            return
        crc, pos = zlib.crc32(MAGIC), len(MAGIC)
        while pos < size:
            if size - pos == len(MAGIC):
                tail = fh.read(len(MAGIC))
                if tail == MAGIC:
                    self.ended_cleanly = True
                    return
                fh.seek(pos)
            prefix = fh.read(RECORD_PREFIX_BYTES)
            if len(prefix) < RECORD_PREFIX_BYTES:
                self._fail(f"the file ends in the middle of a record header ({size - pos} bytes left)", pos)
                return
            opcode, (length,) = prefix[0], struct.unpack_from("<Q", prefix, 1)
            name = OPCODE_NAMES.get(opcode, f"0x{opcode:02x}")
            if length > size - pos - RECORD_PREFIX_BYTES or length > MAX_RECORD_BYTES:
                self._fail(f"a {name} record claims {length} bytes but the file holds "
                           f"{size - pos - RECORD_PREFIX_BYTES} more (cut short or damaged)", pos)
                return
            body = fh.read(length)
            try:
                record = parse(opcode, body, pos)
            except RecordError as exc:
                self._fail(str(exc), pos)
                return
            yield Item(pos, opcode, RECORD_PREFIX_BYTES + length, record, crc)
            crc = zlib.crc32(body, zlib.crc32(prefix, crc))
            pos += RECORD_PREFIX_BYTES + length
        if not self.ended_cleanly and not self.problem:
            self._fail("the file ends without its closing magic bytes (the run did not finish)", pos)


def chunk_contents(chunk: ChunkHeader, offset: int) -> ChunkContents:
    """The records of a chunk, decompressed with bounds and CRC-checked; RecordError when anything is off."""
    data = inflate(chunk, offset)
    contents = ChunkContents()
    for record_offset, opcode, body in split_records(data, 0, "a chunk"):
        if opcode not in (Op.MESSAGE, Op.SCHEMA, Op.CHANNEL):
            raise RecordError(f"a chunk holds a {OPCODE_NAMES.get(opcode, hex(opcode))} record", offset)
        record = parse(opcode, body, offset)
        contents.records.append((record_offset, opcode, record))
        if opcode == Op.MESSAGE:
            if not chunk.message_start_time <= record.log_time <= chunk.message_end_time:
                raise RecordError("a message's time lies outside its chunk's time span", offset)
            contents.messages.setdefault(record.channel_id, []).append((record.log_time, record_offset))
    return contents
