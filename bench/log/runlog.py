"""The MCAP run log: everything a run observed, written as it happens.

Chunked and zstd-compressed (the TypeScript reader needs chunks). No chunk
spans a second or more of log time (the chunk is finished before a message
that would stretch it that far), and the file is flushed at least once a second
of wall time too, so that a crash loses at most the last second. Message
times come from the run's clock.
"""

from __future__ import annotations

import functools
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from mcap.writer import CompressionType, Writer

from bench.log.schema import ALL_TOPICS, RESULT_METADATA, RUN_METADATA, Topic, with_metadata_crc
from bench.safe_files import OutputError, output_error
from bench.signals import signals_blocked

FLUSH_INTERVAL_S = 1.0
PROFILE = ""  # no ROS profile: plain JSON channels


def _plain(value: Any) -> Any:
    """numpy scalars and arrays as the JSON numbers, booleans and lists they stand for (a field computed with
    numpy must not be able to stop a run from being logged)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"a {type(value).__name__} cannot go into the run log as JSON")


LOG_THEN = "run again (what was logged before can be salvaged with 'bench log recover')"


def _guarded(method):
    """Run a RunLog method that writes to the file so that neither a signal nor the disk can leave it half done.

    A stop signal waits until the record is written (see :mod:`bench.signals`). An OSError (a full disk, an
    I/O error) becomes an :class:`OutputError` sentence naming the folder and the file; the log stops writing
    from then on (``failure`` says why), keeping what reached the disk for ``bench log recover``.
    """

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        if getattr(self, "failure", None) is not None:
            return None
        with signals_blocked():
            try:
                return method(self, *args, **kwargs)
            except OSError as exc:
                raise self._failed(exc) from None

    return wrapper


class RunLog:
    failure: OutputError | None = None  # why the log stopped writing (the disk), if it did

    @_guarded
    def __init__(self, path: str | Path, clock, metadata: dict[str, str], topics=ALL_TOPICS):
        self.path = Path(path)
        self.clock = clock
        self._file = self.path.open("wb")
        # every CRC on: each chunk's, the summary's and the data section's (``bench log verify`` checks each byte)
        self._writer = Writer(self._file, compression=CompressionType.ZSTD, chunk_size=512 * 1024,
                              enable_crcs=True, enable_data_crcs=True)
        self._writer.start(profile=PROFILE, library="adcs-bench")
        self._channels: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        for topic in topics:
            self._register(topic)
        self._writer.add_metadata(RUN_METADATA, with_metadata_crc({k: str(v) for k, v in metadata.items()}))
        self._chunk_first_ns: int | None = None  # earliest and latest log time in the open chunk
        self._chunk_last_ns: int | None = None
        self._last_flush_wall = time.monotonic()
        self.closed = False
        self.message_count = 0

    def _register(self, topic: Topic) -> None:
        schema_id = self._writer.register_schema(
            name=topic.schema_name, encoding="jsonschema", data=json.dumps(topic.schema).encode())
        self._channels[topic.name] = self._writer.register_channel(
            topic=topic.name, message_encoding="json", schema_id=schema_id)
        self._sequence[topic.name] = 0

    @_guarded
    def write(self, topic: Topic, message: dict[str, Any], at: float | None = None) -> None:
        """Log ``message`` on ``topic`` at time ``at`` (seconds; default: the clock's now)."""
        if self.closed:
            return
        t_ns = int(round((self.clock.now() if at is None else at) * 1e9))
        self._before(t_ns)
        seq = self._sequence[topic.name]
        self._sequence[topic.name] = seq + 1
        self._writer.add_message(channel_id=self._channels[topic.name], log_time=t_ns, publish_time=t_ns,
                                 sequence=seq, data=json.dumps(message, separators=(",", ":"),
                                                               default=_plain).encode())
        self.message_count += 1
        self._after()

    @_guarded
    def write_encoded(self, topic: Topic, times_s: list[float], payloads: list[bytes]) -> None:
        """Log many messages already encoded as JSON (the hot path for sensor samples)."""
        if self.closed or not payloads:
            return
        channel = self._channels[topic.name]
        seq = self._sequence[topic.name]
        add = self._writer.add_message
        for t, data in zip(times_s, payloads, strict=True):
            t_ns = int(round(t * 1e9))
            self._before(t_ns)
            add(channel_id=channel, log_time=t_ns, publish_time=t_ns, sequence=seq, data=data)
            seq += 1
        self._sequence[topic.name] = seq
        self.message_count += len(payloads)
        self._after()

    def _before(self, t_ns: int) -> None:
        """Finish the open chunk first if this message would make it span a second or more."""
        first, last = self._chunk_first_ns, self._chunk_last_ns
        if first is not None and max(last, t_ns) - min(first, t_ns) >= FLUSH_INTERVAL_S * 1e9:
            self.flush()
            first = last = None
        self._chunk_first_ns = t_ns if first is None else min(first, t_ns)
        self._chunk_last_ns = t_ns if last is None else max(last, t_ns)

    def _after(self) -> None:
        if time.monotonic() - self._last_flush_wall >= FLUSH_INTERVAL_S:
            self.flush()

    @_guarded
    def flush(self) -> None:
        if not self.closed:
            self._writer.flush()
            self._chunk_first_ns = self._chunk_last_ns = None
            self._last_flush_wall = time.monotonic()

    @_guarded
    def close(self, result_metadata: dict[str, str] | None = None) -> None:
        """Finish the file (summary, index, footer). Safe to call twice."""
        if self.closed:
            return
        if result_metadata is not None:
            self._writer.add_metadata(RESULT_METADATA,
                                     with_metadata_crc({k: str(v) for k, v in result_metadata.items()}))
        self._writer.finish()
        self._file.close()
        self.closed = True

    def _failed(self, exc: OSError) -> OutputError:
        """Stop writing after ``exc``: close the file without finishing it (that would write again)."""
        opening = getattr(self, "message_count", None) is None  # failed while opening: nothing was recorded
        self.failure = output_error(exc, self.path, "run again" if opening else LOG_THEN)
        self.closed = True
        handle = getattr(self, "_file", None)
        if handle is not None:
            try:
                handle.close()
            except OSError:  # its buffer cannot reach the disk either
                pass
        if opening:
            self.path.unlink(missing_ok=True)
        return self.failure
