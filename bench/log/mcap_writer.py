"""An MCAP writer for the run log that takes messages in batches, at a few struct packs per message.

The ``mcap`` package's ``Writer`` builds a record object and a dozen small
writes for every message; at 1 kHz with every sensor and bus transaction logged
that was a third of an emulated recording's time. This writer lays the file out
as that one does, record for record (MCAP specification version 0,
https://mcap.dev/spec): the magic and the header; schemas and channels in the
first chunk; zstd chunks, each followed by its message indexes; metadata
records between chunks; the data end record with the data section's CRC; a
summary of schemas, channels, statistics, chunk indexes, attachment and
metadata indexes, summary offsets; and the footer with the summary's CRC. Any
MCAP reader reads it, and the bench's own checks (:mod:`bench.log.mcap_reader`,
``bench log verify``) hold it to every CRC and index.
"""

from __future__ import annotations

import struct
import zlib
from typing import BinaryIO

import zstandard

from bench.log.mcap_records import MAGIC, Op

_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode, record length, channel, sequence, log time, publish time
_MESSAGE_FIXED = 2 + 4 + 8 + 8
_MESSAGE_HEAD_BYTES = _MESSAGE_HEAD.size  # a message record's bytes before its payload
_PREFIX = struct.Struct("<BQ")
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")
# zstd level 1, not the library's default 3: a run log's JSON compresses almost as well (7.8:1 against 7.9:1 on a
# recording's messages) in two thirds of the time, and compressing a 1 kHz recording's 0.8 MB/s was a tenth of
# its CPU; any zstd decoder reads either
ZSTD_LEVEL = 1
_NO_LOW, _NO_HIGH = 2 ** 64, -1  # the log-time span (ns) of no message: any message's time widens both


def _string(text: str) -> bytes:
    data = text.encode()
    return _U32.pack(len(data)) + data


def _string_map(pairs: dict[str, str]) -> bytes:
    body = b"".join(_string(k) + _string(v) for k, v in pairs.items())
    return _U32.pack(len(body)) + body


def _record(opcode: int, body: bytes) -> bytes:
    return _PREFIX.pack(opcode, len(body)) + body


class _Chunk:
    """The records of the chunk being filled, with its message indexes and time span."""

    def __init__(self) -> None:
        self.parts: list[bytes] = []
        self.size = 0
        self.messages = 0
        self.start_ns = self.end_ns = 0
        self.index: dict[int, list[int]] = {}  # channel -> [log time, offset in the chunk, ...]

    def add_record(self, record: bytes) -> None:
        self.parts.append(record)
        self.size += len(record)


class McapWriter:
    """Writes one MCAP file to ``stream`` (opened for writing at its start); ``chunk_size`` in uncompressed bytes."""

    def __init__(self, stream: BinaryIO, chunk_size: int = 1024 * 1024):
        self._stream = stream
        self._chunk_size = chunk_size
        self._offset = 0
        self._crc = 0
        self._chunk = _Chunk()
        self._compressor = zstandard.ZstdCompressor(level=ZSTD_LEVEL)  # one per writer: it is not thread-safe
        self._schemas: list[bytes] = []
        self._channels: list[bytes] = []
        self._chunk_indexes: list[bytes] = []
        self._metadata_indexes: list[bytes] = []
        self._counts: dict[int, int] = {}  # channel -> messages, in the order channels first had one
        self._messages = 0
        self._metadata = 0
        self._chunks = 0
        self._start_ns = self._end_ns = 0

    def _write(self, data: bytes) -> None:
        self._stream.write(data)
        self._crc = zlib.crc32(data, self._crc)
        self._offset += len(data)

    def start(self, profile: str, library: str) -> None:
        self._write(MAGIC)
        self._write(_record(Op.HEADER, _string(profile) + _string(library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        schema_id = len(self._schemas) + 1
        record = _record(Op.SCHEMA, _U16.pack(schema_id) + _string(name) + _string(encoding)
                         + _U32.pack(len(data)) + data)
        self._schemas.append(record)
        self._chunk.add_record(record)
        return schema_id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int) -> int:
        channel_id = len(self._channels) + 1
        record = _record(Op.CHANNEL, _U16.pack(channel_id) + _U16.pack(schema_id) + _string(topic)
                         + _string(message_encoding) + _string_map({}))
        self._channels.append(record)
        self._chunk.add_record(record)
        return channel_id

    def add_messages(self, channel_id: int, first_sequence: int, times_ns: list[int], payloads: list[bytes],
                     publish_times_ns: list[int] | None = None) -> None:
        """Messages on one channel, numbered from ``first_sequence``, logged at ``times_ns`` and published at
        ``publish_times_ns`` (default: the log times); the indexes and the chunks' spans are in log time."""
        published = times_ns if publish_times_ns is None else publish_times_ns
        self.add_batches([(channel_id, times_ns, published, payloads)], {channel_id: first_sequence})

    def add_batches(self, batches: list[tuple], sequences: dict[int, int]) -> None:
        """Messages in the file in the order given, each entry one message ``(channel, log time ns, publish time
        ns, payload)`` (its log time an ``int``) or a batch of them ``(channel, [log times ns], [publish times
        ns], [payloads])``; each channel's numbered on from ``sequences[channel]`` (which is moved on past them).

        One call for a run log's whole queue, most of whose entries are one bus transaction each: the writer's
        per-call work (binding its state, the spans) is then paid once per queue, and a lone message costs no
        loop of its own; a chunk is still finished after the entry (message or batch) that takes it past the
        chunk size, so a batch of one writes the file one message writes."""
        chunk = self._chunk
        parts, index_of, size, head, opcode, counts, most = (chunk.parts, chunk.index, chunk.size,
                                                             _MESSAGE_HEAD.pack, Op.MESSAGE, self._counts,
                                                             self._chunk_size)
        added, low, high = 0, _NO_LOW, _NO_HIGH  # messages put into ``chunk`` by this call, and their log-time span
        for channel_id, t, p, data in batches:
            if type(t) is int:  # one message: the hot path, inline
                try:
                    index = index_of[channel_id]
                except KeyError:
                    index = self._new_index(chunk, channel_id)
                seq = sequences[channel_id]
                sequences[channel_id] = seq + 1
                counts[channel_id] += 1
                length = len(data)
                index += (t, size)
                parts += (head(opcode, _MESSAGE_FIXED + length, channel_id, seq, t, p), data)
                size += _MESSAGE_HEAD_BYTES + length
                added += 1
                if t < low:
                    low = t
                if t > high:
                    high = t
            elif data:
                size, n, low, high = self._add_batch(chunk, channel_id, t, p, data, sequences, size, low, high)
                added += n
            else:
                continue
            if size > most:
                self._spanned(chunk, size, added, low, high)
                self._finish_chunk()
                chunk = self._chunk
                parts, index_of, size, added, low, high = chunk.parts, chunk.index, chunk.size, 0, _NO_LOW, _NO_HIGH
        if added:
            self._spanned(chunk, size, added, low, high)

    def _new_index(self, chunk: _Chunk, channel_id: int) -> list[int]:
        """The message index of ``channel_id`` in ``chunk``, new; the channel counted from its first message in
        the file on (the statistics list the channels in that order)."""
        if channel_id not in self._counts:
            self._counts[channel_id] = 0
        index = chunk.index[channel_id] = []
        return index

    def _add_batch(self, chunk: _Chunk, channel_id: int, times_ns: list[int], published: list[int],
                   payloads: list[bytes], sequences: dict[int, int], size: int, low: int,
                   high: int) -> tuple[int, int, int, int]:
        """One batch's records into ``chunk`` (``size`` bytes so far, ``low`` .. ``high`` the log-time span of
        what this call of add_batches put in it): its new size, the messages added, and the span widened."""
        parts, head, opcode = chunk.parts, _MESSAGE_HEAD.pack, Op.MESSAGE
        index = chunk.index.get(channel_id)
        if index is None:
            index = self._new_index(chunk, channel_id)
        first = seq = sequences[channel_id]
        for t, p, data in zip(times_ns, published, payloads, strict=True):  # the hot loop: constants bound once
            length = len(data)
            index += (t, size)
            parts += (head(opcode, _MESSAGE_FIXED + length, channel_id, seq, t, p), data)
            size += _MESSAGE_HEAD_BYTES + length
            seq += 1
            if t < low:
                low = t
            if t > high:
                high = t
        sequences[channel_id] = seq
        self._counts[channel_id] += seq - first
        return size, seq - first, low, high

    def _spanned(self, chunk: _Chunk, size: int, added: int, low: int, high: int) -> None:
        """``chunk`` now ``size`` bytes with ``added`` more messages logged from ``low`` to ``high`` ns: its span,
        the file's and the counts widened to take them."""
        if chunk.messages:
            chunk.start_ns, chunk.end_ns = min(chunk.start_ns, low), max(chunk.end_ns, high)
        else:
            chunk.start_ns, chunk.end_ns = low, high
        if self._messages:
            self._start_ns, self._end_ns = min(self._start_ns, low), max(self._end_ns, high)
        else:
            self._start_ns, self._end_ns = low, high
        chunk.size = size
        chunk.messages += added
        self._messages += added

    def add_metadata(self, name: str, metadata: dict[str, str]) -> None:
        record = _record(Op.METADATA, _string(name) + _string_map(metadata))
        self._metadata_indexes.append(_record(Op.METADATA_INDEX, _U64.pack(self._offset) + _U64.pack(len(record))
                                              + _string(name)))
        self._metadata += 1
        self._write(record)

    def _finish_chunk(self) -> None:
        """Write the chunk being filled, if it holds a message, and its message indexes."""
        chunk = self._chunk
        if not chunk.messages:
            return
        data = b"".join(chunk.parts)
        compressed = self._compressor.compress(data)
        body = (_U64.pack(chunk.start_ns) + _U64.pack(chunk.end_ns) + _U64.pack(len(data))
                + _U32.pack(zlib.crc32(data)) + _string("zstd") + _U64.pack(len(compressed)))
        chunk_start = self._offset
        chunk_length = _PREFIX.size + len(body) + len(compressed)
        self._write(_PREFIX.pack(Op.CHUNK, len(body) + len(compressed)) + body)
        self._write(compressed)
        index_start = self._offset
        offsets, indexes = [], []
        for channel_id, entries in chunk.index.items():
            offsets.append(_U16.pack(channel_id) + _U64.pack(index_start + sum(map(len, indexes))))
            indexes.append(_record(Op.MESSAGE_INDEX, _U16.pack(channel_id) + _U32.pack(8 * len(entries))
                                   + struct.pack(f"<{len(entries)}Q", *entries)))
        self._write(b"".join(indexes))
        offset_map = b"".join(offsets)
        self._chunk_indexes.append(_record(Op.CHUNK_INDEX, _U64.pack(chunk.start_ns) + _U64.pack(chunk.end_ns)
                                           + _U64.pack(chunk_start) + _U64.pack(chunk_length)
                                           + _U32.pack(len(offset_map)) + offset_map
                                           + _U64.pack(sum(map(len, indexes))) + _string("zstd")
                                           + _U64.pack(len(compressed)) + _U64.pack(len(data))))
        self._chunks += 1
        self._chunk = _Chunk()

    def flush(self) -> None:
        """Finish the chunk being filled and hand everything to the operating system."""
        self._finish_chunk()
        self._stream.flush()

    def _statistics(self) -> bytes:
        counts = b"".join(_U16.pack(c) + _U64.pack(n) for c, n in self._counts.items())
        return _record(Op.STATISTICS, _U64.pack(self._messages) + _U16.pack(len(self._schemas))
                       + _U32.pack(len(self._channels)) + _U32.pack(0) + _U32.pack(self._metadata)
                       + _U32.pack(self._chunks) + _U64.pack(self._start_ns) + _U64.pack(self._end_ns)
                       + _U32.pack(len(counts)) + counts)

    def finish(self) -> None:
        """The last chunk, the data end, the summary and the footer (the stream is left open)."""
        self._finish_chunk()
        self._write(_record(Op.DATA_END, _U32.pack(self._crc)))
        summary_start = self._offset
        groups = ((Op.SCHEMA, self._schemas), (Op.CHANNEL, self._channels), (Op.STATISTICS, [self._statistics()]),
                  (Op.CHUNK_INDEX, self._chunk_indexes), (Op.ATTACHMENT_INDEX, []),
                  (Op.METADATA_INDEX, self._metadata_indexes))
        summary, offsets = b"", b""
        for opcode, records in groups:
            group = b"".join(records)
            if not group:  # an offset for an empty group points at nothing (pymcap-cli doctor: an error)
                continue
            offsets += _record(Op.SUMMARY_OFFSET, struct.pack("<BQQ", opcode, summary_start + len(summary),
                                                              len(group)))
            summary += group
        summary_offset_start = summary_start + len(summary)
        summary += offsets
        footer_head = _PREFIX.pack(Op.FOOTER, 8 + 8 + 4) + _U64.pack(summary_start) + _U64.pack(summary_offset_start)
        summary_crc = zlib.crc32(footer_head, zlib.crc32(summary))
        self._stream.write(summary + footer_head + _U32.pack(summary_crc) + MAGIC)
        self._stream.flush()
