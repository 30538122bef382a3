"""The MCAP run log: everything a run observed, written as it happens.

Times (the MCAP time contract): each message's ``publish_time`` is the time it is of (a sensor's sample
time, an event's moment), and its ``log_time`` the run clock's time when the bench wrote it, never earlier
than the message before it: ``log_time`` never goes backwards in a file, whatever order the samples come in
(a FIFO read hands over samples taken before the transaction that read them). Readers that want a sample's
time take ``publish_time``, which logs written before this contract also hold.

Chunked by size (about :data:`CHUNK_BYTES` uncompressed, zstd-compressed; the TypeScript reader needs
chunks), and for crash safety the open chunk is finished and the file flushed at least once a second of
wall time (:data:`FLUSH_INTERVAL_S`), so that a crash loses at most the last second of a live run.

Only the channels given are registered: the framework's and those the procedure declares
(:func:`bench.log.specs.run_channels`), with the Foxglove twins (:mod:`bench.log.foxglove`) of the topics
that have one.
"""

from __future__ import annotations

import functools
import json
import time
from pathlib import Path
from time import monotonic as _monotonic
from typing import Any

import numpy as np

from bench.log.foxglove import Twin
from bench.log.json_bytes import json_bytes
from bench.log.mcap_writer import McapWriter
from bench.log.schema import ALL_TOPICS, RESULT_METADATA, RUN_METADATA, Topic, with_metadata_crc
from bench.log.writer_process import RemoteWriter, WriterBug, WriterGone, WriterUnavailable
from bench.safe_files import OutputError, output_error
from bench.signals import signals_blocked
from bench.text_safety import terminal_safe

FLUSH_INTERVAL_S = 1.0  # wall time between flushes at most (a crash loses no more than this)
CHUNK_BYTES = 1024 * 1024  # uncompressed bytes of a chunk before it is finished
QUEUE_MESSAGES = 512  # messages waiting before they go into the open chunk (a few ms of a recording)
PROFILE = ""  # no ROS profile: plain JSON channels


LOG_THEN = "run again (what was logged before can be salvaged with 'bench log recover')"


def _guarded(method):
    """Run a RunLog method that writes to the file so that neither a signal nor the disk can leave it half done.

    A stop signal waits until the record is written (see :mod:`bench.signals`). An OSError (a full disk, an
    I/O error) becomes an :class:`OutputError` sentence naming the folder and the file; the log stops writing
    from then on (``failure`` says why), keeping what reached the disk for ``bench log recover``. A separate
    writer's :class:`WriterBug` (a bench software bug) stops the log too (``bug``), the file finished by the
    writer with what came before, and is raised on: the run ends as a bug does, with its traceback.
    """

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        if getattr(self, "failure", None) is not None or getattr(self, "bug", None) is not None:
            return None
        with signals_blocked():
            try:
                return method(self, *args, **kwargs)
            except OSError as exc:
                raise self._failed(exc) from None
            except WriterBug as exc:
                self._bugged(exc)
                raise

    return wrapper


class RunLog:
    """The run's MCAP log. Messages wait in a short queue (:meth:`write`, :meth:`write_encoded` and
    :meth:`write_one` only append to it) and go into the open chunk in batches, with the signals blocked once
    per batch rather than once per message; the queue is emptied when it holds :data:`QUEUE_MESSAGES`,
    whenever a second of wall time has passed (then the chunk is finished and the file flushed), at every
    flush and at the close."""

    failure: OutputError | None = None  # why the log stopped writing (the disk), if it did
    bug: WriterBug | None = None  # or the bug that stopped its separate writer
    writer_fallback = ""  # why a separate writer was asked for and the log is written here instead

    @_guarded
    def __init__(self, path: str | Path, clock, metadata: dict[str, str], topics=ALL_TOPICS,
                 twins: tuple[Twin, ...] = (), separate_process: bool = False):
        self.path = Path(path)
        self.clock = clock
        self._now = clock.now  # bound once: every message asks it
        self._file = self.path.open("wb")
        # every CRC on: each chunk's, the summary's and the data section's (``bench log verify`` checks each byte);
        # separate_process: the same writer, in a process of its own (bench.log.writer_process), which also
        # encodes the messages given to write_later
        self._remote = False
        self._writer = McapWriter(self._file, chunk_size=CHUNK_BYTES)
        if separate_process:
            try:
                self._writer, self._remote = RemoteWriter(self._file, CHUNK_BYTES), True
            except WriterUnavailable as exc:  # nothing written yet: the log is written here, as it can be
                self.writer_fallback = exc.strerror or str(exc)
                self._file.seek(0)
                self._file.truncate()
        self._writer.start(profile=PROFILE, library="adcs-bench")
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        self._twins: dict[str, list[Twin]] = {}
        for topic in topics:
            self._register(topic)
        for twin in twins:
            if twin.source in self._channels:  # a twin of a topic this run cannot write has nothing to follow
                self._twins.setdefault(twin.source, []).append(twin)
                if twin.topic.name not in self._channels:
                    self._register(twin.topic)
        self._writer.add_metadata(RUN_METADATA, with_metadata_crc({k: str(v) for k, v in metadata.items()}))
        # one message (channel, log ns, publish ns, data), or a batch of them (channel, [log ns], [publish ns], [data])
        self._queue: list[tuple] = []
        self._drain_at = QUEUE_MESSAGES  # the message_count at which the queue is drained
        self._log_ns = 0  # the last log time written: the next is never earlier
        self._flush_at = time.monotonic() + FLUSH_INTERVAL_S  # the wall time (monotonic s) of the next flush
        self.closed = False
        self.message_count = 0  # set last: _failed takes its absence for a failure while opening

    def _register(self, topic: Topic) -> None:
        schema_id = self._writer.register_schema(
            name=topic.schema_name, encoding="jsonschema", data=json.dumps(topic.schema).encode())
        channel = self._writer.register_channel(topic=topic.name, message_encoding="json", schema_id=schema_id)
        self._channels[topic.name] = channel
        self._sequence[channel] = 0

    @property
    def topics(self) -> tuple[str, ...]:
        """The topics this log has channels for, in the order they were registered."""
        return tuple(self._channels)

    def _channel(self, topic: Topic) -> int:
        channel = self._channels.get(topic.name)
        if channel is None:
            raise ValueError(f"{topic.name} is not one of this run's topics: the procedure's log_specs must "
                             f"declare it")
        return channel

    def _received_ns(self, now_ns: int | None = None) -> int:
        """The log time of what is written now: the clock's, held back from going below the last one."""
        self._log_ns = max(self._log_ns, int(round(self.clock.now() * 1e9)) if now_ns is None else now_ns)
        return self._log_ns

    def write(self, topic: Topic, message: dict[str, Any], at: float | None = None) -> None:
        """Log ``message`` on ``topic``, of time ``at`` (seconds; default: the clock's now), and its twins."""
        if self.closed:
            return
        channel = self._channel(topic)
        now_ns = int(round(self.clock.now() * 1e9))
        log_ns = self._received_ns(now_ns)
        t_ns = now_ns if at is None else int(round(at * 1e9))
        data = json_bytes(message)
        self._queue.append((channel, log_ns, t_ns, data))  # one message, one tuple (as write_one queues it)
        self.message_count += 1
        self._queued()
        for twin in self._twins.get(topic.name, ()):
            made = [json_bytes(m) for m in twin.make(message)]
            if made:
                self._enqueue(self._channels[twin.topic.name], [log_ns] * len(made), [t_ns] * len(made), made)

    def write_encoded(self, topic: Topic, times_s: list[float], payloads: list[bytes]) -> None:
        """Log many messages already encoded as JSON, of ``times_s`` (the hot path for sensor samples and bus
        transactions; such topics have no twins)."""
        if self.closed or not payloads:
            return
        if len(times_s) != len(payloads):
            raise ValueError(f"{len(times_s)} times for {len(payloads)} messages")
        if len(payloads) == 1:  # a magnetometer sample, a calibrated sample: no lists to build
            self.write_one(topic, times_s[0], payloads[0])
            return
        channel = self._channel(topic)
        log_ns = round(self.clock.now() * 1e9)  # _received_ns, inline on the hot path
        if log_ns < self._log_ns:
            log_ns = self._log_ns
        self._log_ns = log_ns
        # a drain's samples: rounded to ns together (np.rint rounds half to even, as round() does, and the
        # products are the same floats, so the integers are those round() gives one by one)
        publish_ns = np.rint(np.asarray(times_s, dtype=float) * 1e9).astype(np.int64).tolist()
        self._queue.append((channel, [log_ns] * len(payloads), publish_ns, payloads))
        self.message_count += len(payloads)
        self._queued()

    def write_one(self, topic: Topic, time_s: float, payload: bytes) -> None:
        """Log one message already encoded as JSON, of ``time_s``: what ``write_encoded(topic, [time_s],
        [payload])`` logs, byte for byte, without its lists (the hot path of every bus transaction, a few
        hundred a second: the queue holds the message as one tuple, not a batch of one)."""
        if self.closed:
            return
        channel = self._channels.get(topic.name)
        if channel is None:
            channel = self._channel(topic)  # says which topic the procedure did not declare
        log_ns = round(self.clock.now() * 1e9)  # _received_ns, inline (round of a float is an int)
        if log_ns < self._log_ns:
            log_ns = self._log_ns
        self._log_ns = log_ns
        self._queue.append((channel, log_ns, round(time_s * 1e9), payload))
        self.message_count += 1
        if self.message_count >= self._drain_at or time.monotonic() >= self._flush_at:
            self._queued()

    def handle_for(self, encoder):
        """The handle :meth:`write_later` takes for ``encoder`` (an object whose ``encode(*args)`` gives a message's
        JSON bytes, picklable with its configuration): the number a separate writer process knows its copy by,
        or the encoder itself (an inline writer, or a log that has stopped writing)."""
        if self._remote and not self.closed:
            handle = self._add_encoder(encoder)
            if handle is not None:
                return handle
        return encoder

    @_guarded
    def _add_encoder(self, encoder) -> int:
        return self._writer.add_encoder(encoder)

    def write_later(self, topic: Topic, time_s: float, encoder, args: tuple) -> None:
        """Log the message ``encode(*args)`` of the encoder whose handle (:meth:`handle_for`) is ``encoder``, of
        ``time_s``: encoded now, or by the separate writer process (``args`` then plain values: numbers, text,
        bytes, which pickle quickly), logged at the time of this call either way. (The hot path of every
        transaction and sample: write_one's steps, inline, with the entry's encoding, and its times' rounding
        to ns, left to the writer.)"""
        if self.closed:
            return
        if not self._remote:
            self.write_one(topic, time_s, encoder.encode(*args))
            return
        channel = self._channels.get(topic.name)
        if channel is None:
            channel = self._channel(topic)
        # the clock's time and the message's as they are: the writer process makes their ns and holds the log
        # times monotonic in the queue's order, for every entry (bench.log.writer_child.Serving.add), which is
        # what this process would have made of them (floats pickle in a fraction of what ns-sized ints take)
        self._queue.append((channel, self._now(), time_s, encoder, args))
        count = self.message_count = self.message_count + 1
        if count >= self._drain_at or _monotonic() >= self._flush_at:
            self._queued()

    def writer_cpu_time_s(self) -> float | None:
        """The CPU time (s) of the separate writer process: so far (it has written what it was sent, which this
        waits for), or its whole once the log is closed; None for an inline writer (its time is the run
        process's own) and for a log that stopped writing."""
        if not self._remote or self.failure is not None or self.bug is not None:
            return None
        if self.closed:
            return self._writer.cpu_s
        self._drain()
        return self._cpu_time_s()

    @_guarded
    def _cpu_time_s(self) -> float:
        return self._writer.cpu_time_s()

    def _enqueue(self, channel: int, log_ns: list[int], publish_ns: list[int], payloads: list[bytes]) -> None:
        self._queue.append((channel, log_ns, publish_ns, payloads))
        self.message_count += len(payloads)
        self._queued()

    def _queued(self) -> None:
        """After messages were queued: drained once it holds QUEUE_MESSAGES, all flushed once a second is up."""
        if self.message_count >= self._drain_at:
            self._drain()
        if time.monotonic() >= self._flush_at:
            self.flush()

    @_guarded
    def _drain(self) -> None:
        """Move the queue into the open chunk (the writer finishes a chunk once it holds CHUNK_BYTES)."""
        queue, self._queue, self._drain_at = self._queue, [], self.message_count + QUEUE_MESSAGES
        self._writer.add_batches(queue, self._sequence)  # moves each channel's sequence number on

    @_guarded
    def flush(self) -> None:
        """Everything written so far into the file: the queue, and the open chunk finished (by a separate writer
        once it has written what came before: it is never more than about two flushes behind)."""
        if not self.closed:
            self._drain()
            self._writer.flush()
            self._flush_at = time.monotonic() + FLUSH_INTERVAL_S

    @_guarded
    def close(self, result_metadata: dict[str, str] | None = None) -> None:
        """Finish the file (summary, index, footer). Safe to call twice."""
        if self.closed:
            return
        self._drain()
        if result_metadata is not None:
            self._writer.add_metadata(RESULT_METADATA,
                                     with_metadata_crc({k: str(v) for k, v in result_metadata.items()}))
        self._writer.finish()
        self._file.close()
        self.closed = True

    def _bugged(self, bug: WriterBug) -> None:
        """Stop writing after a separate writer's bug: it has finished the file, or will at the end of its pipe."""
        self.bug = bug
        self.closed = True
        self._writer.close()

    def _failed(self, exc: OSError) -> OutputError:
        """Stop writing after ``exc``: close the file without finishing it (that would write again)."""
        opening = getattr(self, "message_count", None) is None  # failed while opening: nothing was recorded
        if isinstance(exc, WriterGone):  # not the disk: the writer process, gone while writing
            self.failure = OutputError(f"{exc.strerror} while writing {terminal_safe(self.path.name)} in "
                                       f"{terminal_safe(str(self.path.parent))}: {LOG_THEN}")
        else:
            self.failure = output_error(exc, self.path, "run again" if opening else LOG_THEN)
        self.closed = True
        writer = getattr(self, "_writer", None)
        if isinstance(writer, RemoteWriter):
            writer.close()  # the end of its pipe: a writer that has not failed finishes what it has
        handle = getattr(self, "_file", None)
        if handle is not None:
            try:
                handle.close()
            except OSError:  # its buffer cannot reach the disk either
                pass
        if opening:
            self.path.unlink(missing_ok=True)
        return self.failure
