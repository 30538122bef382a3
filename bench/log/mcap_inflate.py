"""A chunk's records decompressed with bounds: never past the size the chunk declares, nor past a ceiling.

A forged chunk can declare a small size and inflate to gigabytes (a 33 KB file did), or declare a huge one:
both stop here, streaming, before the memory is taken (the ceilings are in :mod:`bench.log.mcap_records`).
"""

from __future__ import annotations

import zlib

import zstandard

from bench.log.mcap_records import MAX_CHUNK_BYTES, MAX_COMPRESSION_RATIO, ChunkHeader, RecordError


def inflate(chunk: ChunkHeader, offset: int, limit: int = MAX_CHUNK_BYTES) -> bytes:
    """The chunk's records, decompressed to at most the size it declares, and checked against its CRC."""
    declared = chunk.uncompressed_size
    if declared > limit:
        raise RecordError(f"a chunk declares {declared} uncompressed bytes, more than the {limit} a run log "
                          "can hold in one chunk", offset)
    if declared > MAX_COMPRESSION_RATIO * max(len(chunk.payload), 1024):
        raise RecordError(f"a chunk of {len(chunk.payload)} bytes declares {declared} uncompressed, more than "
                          f"{MAX_COMPRESSION_RATIO} times its size: no run log compresses so well", offset)
    if chunk.compression == "":
        data = chunk.payload
    elif chunk.compression == "zstd":
        data = _bounded_zstd(chunk.payload, declared, offset)
    elif chunk.compression == "lz4":
        data = _lz4(chunk.payload, declared, offset)
    else:
        raise RecordError(f"a chunk uses an unknown compression {chunk.compression[:20]!r}", offset)
    if len(data) != declared:
        raise RecordError(f"a chunk holds {len(data)} bytes but declares {declared}", offset)
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
        raise RecordError("a chunk's CRC does not match its contents", offset)
    return data


def _bounded_zstd(payload: bytes, declared: int, offset: int) -> bytes:
    """Stream-decompress, stopping as soon as the output would pass the declared size (a bomb stops here)."""
    out = bytearray()
    reader = zstandard.ZstdDecompressor().stream_reader(payload, read_across_frames=True)
    try:
        while True:  # never asks for more than one byte past the declared size
            block = reader.read(declared - len(out) + 1)
            if not block:
                break
            out += block
            if len(out) > declared:
                raise RecordError(f"a chunk decompresses to more than the {declared} bytes it declares", offset)
    except zstandard.ZstdError as exc:
        raise RecordError(f"a chunk's zstd data cannot be decompressed ({exc})", offset) from None
    return bytes(out)


def _lz4(payload: bytes, declared: int, offset: int) -> bytes:
    try:
        import lz4.frame  # optional: only third-party logs use LZ4, and the bench does not depend on it
    except ImportError:
        raise RecordError("a chunk is LZ4-compressed and the lz4 package is not installed", offset) from None
    try:
        decompressor = lz4.frame.LZ4FrameDecompressor()
        data = decompressor.decompress(payload, max_length=declared + 1)
    except RuntimeError as exc:
        raise RecordError(f"a chunk's LZ4 data cannot be decompressed ({exc})", offset) from None
    if len(data) > declared:
        raise RecordError(f"a chunk decompresses to more than the {declared} bytes it declares", offset)
    return data
