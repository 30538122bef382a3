"""Valid-CRC logs with one hostile value: a real run log read with mcap's reader, one value changed, written
again with mcap's Writer (so every CRC, index and summary is correct and only the value is wrong)."""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

MISSING = object()  # the key is removed


def set_path(doc: Any, path: tuple, value: Any) -> Any:
    """``doc`` with the value at ``path`` (keys and indexes) replaced; MISSING removes it."""
    target = doc
    for part in path[:-1]:
        target = target[part]
    if value is MISSING:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return doc


def rewrite(src: Path, dst: Path, *, topic: str | None = None, index: int = 0,
            change: Callable[[bytes], bytes] | None = None, metadata: str | None = None,
            change_metadata: Callable[[dict[str, str]], dict[str, str]] | None = None) -> Path:
    """Copy ``src`` to ``dst``, changing the ``index``-th message of ``topic`` (its raw JSON bytes) or the
    metadata record named ``metadata``."""
    seen = 0
    with open(src, "rb") as fh, open(dst, "wb") as out:
        reader = make_reader(fh)
        summary = reader.get_summary()
        writer = Writer(out, compression=CompressionType.ZSTD)
        header = reader.get_header()
        writer.start(profile=header.profile, library=header.library)
        schema_ids = {sid: writer.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()}
        channel_ids = {cid: writer.register_channel(c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0),
                                                    dict(c.metadata)) for cid, c in summary.channels.items()}
        records = list(reader.iter_metadata())
        for record in records:
            if record.name == "run":
                writer.add_metadata(record.name, _meta(record, metadata, change_metadata))
        for _, channel, message in reader.iter_messages(log_time_order=False):
            data = message.data
            if channel.topic == topic:
                if seen == index and change is not None:
                    data = change(data)
                seen += 1
            writer.add_message(channel_ids[channel.id], message.log_time, data, message.publish_time,
                               message.sequence)
        for record in records:
            if record.name != "run":
                writer.add_metadata(record.name, _meta(record, metadata, change_metadata))
        writer.finish()
    if topic is not None and seen <= index:
        raise AssertionError(f"{src} has only {seen} {topic} messages")
    return dst


def _meta(record, name, change) -> dict[str, str]:
    values = dict(record.metadata)
    return change(values) if record.name == name and change is not None else values


def json_change(path: tuple, value: Any) -> Callable[[bytes], bytes]:
    """A message change: decode, set the value at ``path``, encode (NaN and huge numbers as Python writes them)."""
    def change(data: bytes) -> bytes:
        return json.dumps(set_path(json.loads(data), path, value)).encode()
    return change


def raw_change(text: bytes) -> Callable[[bytes], bytes]:
    return lambda data: text
