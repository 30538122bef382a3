"""Reading run logs after the fact: open with a clear word on what is wrong, summarise, read messages.

Everything here works from the MCAP file alone and trusts nothing in it
(:mod:`bench.log.mcap_reader` checks every CRC and bound). ``summarise`` reads
only the summary section and the metadata records it indexes, so its time does
not grow with the file; the message readers check the data section's CRC
before they hand over anything, so a command that reads data never works on
damaged data. ``verify`` and ``recover`` walk the file record by record
(:mod:`bench.log.verify`, :mod:`bench.log.recover`).
"""

from __future__ import annotations

import errno
import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bench.errors import LogError
from bench.log.imu_samples import BATCH_TOPIC, per_sample, sample_publish_ns
from bench.log.imu_samples import TOPICS as IMU_TOPICS
from bench.log.mcap_reader import ChunkBatch, DamagedLog, McapFile, Summary
from bench.log.mcap_records import MAGIC, Op, RecordError
from bench.log.recover import Recovery
from bench.log.recover import recover as recover_file
from bench.log.scan import Walk, chunk_contents
from bench.log.schema import METADATA_CRC_KEY, RESULT_METADATA, RUN_METADATA
from bench.log.values import (
    PERMISSION_DENIED,
    Lookup,
    measurements_from_json,
    named_procedure,
    parse_json,
    validate_message,
    validate_run_metadata,
)
from bench.log.verify import verify as verify_file

# what reading a damaged file can still raise past the checks (kept for the callers that catch it)
READ_ERRORS = (DamagedLog, RecordError, OSError, ValueError, RecursionError, MemoryError)


def check_file(path: Path) -> None:
    """One sentence for a path that is no MCAP log at all, or that this user cannot read."""
    try:
        if not path.exists():
            raise LogError(f"the log file {path} does not exist: check the path")
        if path.is_dir():
            raise LogError(f"{path} is a folder: give the run.mcap inside it")
        if not path.is_file():
            raise LogError(f"{path} is not a regular file (a device, pipe or socket): give a run.mcap")
        size = path.stat().st_size
        with path.open("rb") as fh:
            head = fh.read(len(MAGIC))
    except PermissionError:
        raise LogError(PERMISSION_DENIED.format(path=path)) from None
    except OSError as exc:
        raise LogError(f"cannot read {path} ({exc.strerror or exc}): check the disk and the path") from None
    if size == 0:
        raise LogError(f"{path} is empty (0 bytes): the run that wrote it was stopped before its first second of "
                       "data reached the disk, so there is nothing to read or recover")
    if head != MAGIC[:len(head)]:
        raise LogError(f"{path} is not an MCAP file (it does not start with the MCAP magic bytes)")
    if len(head) < len(MAGIC):
        raise LogError(f"{path} holds only {size} bytes: the run that wrote it was stopped before its first second "
                       "of data reached the disk, so there is nothing to read or recover")


def damaged(path: Path, exc: BaseException) -> LogError:
    """The one sentence for a log that turned out damaged while reading it."""
    if isinstance(exc, OSError) and not isinstance(exc, PermissionError) and exc.errno not in (None, errno.EIO):
        return LogError(f"cannot read {path} ({exc.strerror or exc}): check the disk and the path")
    why = str(exc) or type(exc).__name__
    return LogError(f"{path} is damaged ({why}): run 'bench log verify' on it, and 'bench log recover' to save what "
                    "is whole")


class UnknownTopic(LogError):
    """A topic asked for that the log has no channel of (the command line turns it into a usage error)."""


@dataclass
class TopicSummary:
    topic: str
    messages: int
    rate_hz: float | None


@dataclass
class LogSummary:
    path: str
    finished: bool
    size_bytes: int
    run: dict[str, str] = field(default_factory=dict)
    result: dict[str, str] = field(default_factory=dict)
    start_time: float | None = None
    end_time: float | None = None
    message_count: int = 0
    topics: list[TopicSummary] = field(default_factory=list)
    measurements: list[dict[str, Any]] = field(default_factory=list)
    note: str = ""
    sealed: bool = True  # False: written before adcs-bench 0.2.0, without the CRC over its whole data section

    def as_dict(self) -> dict[str, Any]:
        return {"file": self.path, "finished": self.finished, "size_bytes": self.size_bytes,
                "procedure": self.run.get("procedure"), "serial": self.run.get("serial"),
                "station": self.run.get("station"), "software_version": self.run.get("software_version"),
                "outcome": self.result.get("outcome"), "start_time": self.start_time, "end_time": self.end_time,
                "duration_s": None if self.start_time is None else self.end_time - self.start_time,
                "message_count": self.message_count,
                "topics": [t.__dict__ for t in self.topics], "measurements": self.measurements,
                "run_metadata": self.run, "note": self.note}


def _shown(metadata: dict[str, str]) -> dict[str, str]:
    return {k: v for k, v in metadata.items() if k != METADATA_CRC_KEY}


def _measurements(path: Path, result: dict[str, str]) -> list[dict[str, Any]]:
    return measurements_from_json(result.get("measurements", "[]"), f"{path}: the result metadata")


def _hold_unsealed_against_result(mcap: McapFile, summary: Summary, metadata: dict[str, dict[str, str]]) -> None:
    """A log from before the metadata CRC (adcs-bench 0.1.0) has no CRC over its metadata: what ``info`` and
    campaigns show of it is first held against the /result message, whose chunk has one (one chunk read)."""
    result, run = metadata.get(RESULT_METADATA), metadata.get(RUN_METADATA, {})
    if result is None or METADATA_CRC_KEY in result:
        return
    message = mcap.last_message(summary, "/result")
    if message is None:
        raise DamagedLog("the result metadata has no /result message to agree with")
    try:
        doc = json.loads(message.data)
        same = (doc["outcome"] == result.get("outcome") and doc["procedure"] == run.get("procedure")
                and str(doc["dut"]["serial"]) == run.get("serial")
                and json.loads(result.get("measurements", "[]")) == doc["measurements"])
    except (ValueError, RecursionError, KeyError, TypeError):
        same = False
    if not same:
        raise DamagedLog("the result metadata or the run metadata differs from the /result message (this log "
                         "predates the metadata CRC, so one of them was altered)")


def summarise(path: str | Path, lookup: Lookup | None = None) -> LogSummary:
    """What the log is, from its summary and metadata only (each checked, the options as the descriptor
    ``lookup`` gives for the run's procedure declares them); a log without a summary is walked."""
    path = Path(path)
    check_file(path)
    try:
        with McapFile(path) as mcap:
            if not mcap.is_finished():
                return _scan_unfinished(path, mcap.size, lookup)
            summary = mcap.summary()
            metadata = mcap.metadata(summary)
            result = _shown(metadata.get(RESULT_METADATA, {}))
            run = _run_metadata(_shown(metadata.get(RUN_METADATA, {})), path, lookup)
            measurements = _measurements(path, result)
            if not summary.data_section_crc:
                _hold_unsealed_against_result(mcap, summary, metadata)
            size = mcap.size
    except READ_ERRORS as exc:
        raise damaged(path, exc) from None
    stats = summary.statistics
    start, end = stats.message_start_time / 1e9, stats.message_end_time / 1e9
    if not stats.message_count:
        start = end = None
    span = max((end or 0) - (start or 0), 1e-9)
    topics = []
    for cid, channel in sorted(summary.channels.items(), key=lambda kv: kv[1].topic):
        n = stats.channel_message_counts.get(cid, 0)
        topics.append(TopicSummary(channel.topic, n, n / span if n > 1 else None))
    return LogSummary(str(path), True, size, run, result, start, end, stats.message_count, topics, measurements,
                      sealed=bool(summary.data_section_crc))


def _run_metadata(meta: Any, path: Path, lookup: Lookup | None) -> dict[str, str]:
    return validate_run_metadata(meta, f"{path}: the run metadata", named_procedure(lookup, meta))


def _scan_unfinished(path: Path, size: int, lookup: Lookup | None = None) -> LogSummary:
    """A log without a summary: walk it and count what is whole, saying where the damage begins."""
    counts: dict[str, int] = {}
    topic_of: dict[int, str] = {}
    first = last = None
    run: dict[str, str] = {}
    total = 0
    problem = ""
    with path.open("rb") as fh:
        walk = Walk(fh, size)
        for item in walk.records():
            records = [(item.opcode, item.record)]
            if item.opcode in (Op.DATA_END, Op.FOOTER):  # the run finished writing: the end itself is damaged
                record = "footer" if item.opcode == Op.FOOTER else "data end"
                raise LogError(f"{path} is damaged: it was finished (its {record} record is there) but its last "
                               "bytes are not the MCAP closing magic; 'bench log recover' saves what is whole")
            if item.opcode == Op.CHUNK:
                try:
                    records = [(op, r) for _, op, r in chunk_contents(item.record, item.offset).records]
                except RecordError as exc:
                    raise damaged(path, RecordError(f"the chunk at byte {item.offset}: {exc}")) from None
            for opcode, record in records:
                if opcode == Op.METADATA and record.name == RUN_METADATA:
                    run = _run_metadata(_shown(record.metadata), path, lookup)
                elif opcode == Op.CHANNEL:
                    counts.setdefault(record.topic, 0)
                    topic_of[record.id] = record.topic
                elif opcode == Op.MESSAGE:
                    topic = topic_of.get(record.channel_id, "?")
                    counts[topic] = counts.get(topic, 0) + 1
                    total += 1
                    t = record.log_time / 1e9
                    first = t if first is None else min(first, t)
                    last = t if last is None else max(last, t)
        if walk.problem and "did not finish" not in walk.problem and "closing magic" not in walk.problem:
            problem = problem or walk.problem
    topics = [TopicSummary(t, n, None) for t, n in sorted(counts.items())]
    if total == 0:
        note = ("no summary and no complete message: the run that wrote it was stopped (crashed or killed) before "
                "its first second of data reached the disk")
    else:
        note = (f"no summary: the run that wrote it did not finish (crashed or killed); {total} complete messages "
                f"can still be read{f' before the damage ({problem})' if problem else ''}; "
                "'bench log recover' writes them to a finished file")
    return LogSummary(str(path), False, size, run, {}, first, last if last is not None else first, total, topics,
                      [], note)


def open_messages(path: Path, topics: set[str] | None) -> tuple[McapFile, Summary, dict[int, str]]:
    """A finished log opened for its messages: summary checked, data section checked against its CRC."""
    check_file(path)
    mcap = McapFile(path)
    try:
        if not mcap.is_finished():
            raise LogError(f"{path} has no summary (the run did not finish): run 'bench log recover' first")
        summary = mcap.summary()
        crc_ok = mcap.data_section_crc_ok(summary)
        if crc_ok is False:
            raise DamagedLog("the data section does not match its CRC")
        if crc_ok is None and any(METADATA_CRC_KEY in m for m in mcap.metadata(summary).values()):
            raise DamagedLog("the data section's CRC is zero, but the log was written with every CRC on (its "
                             "metadata is sealed): the file was altered")
        return mcap, summary, summary.topic_ids(topics)
    except LogError:
        mcap.__exit__()
        raise
    except READ_ERRORS as exc:
        mcap.__exit__()
        raise damaged(path, exc) from None


def iter_topic(path: str | Path, topic: str) -> Iterator[tuple[int, dict[str, Any]]]:
    """(log time ns, decoded message) of one topic, in log-time order."""
    for log_time, _, message in iter_topic_times(path, topic):
        yield log_time, message


def iter_topic_times(path: str | Path, topic: str, sample_order: bool = False
                     ) -> Iterator[tuple[int, int, dict[str, Any]]]:
    """(log time ns, publish time ns, decoded message) of one topic, in log-time order (streamed) or, with
    ``sample_order``, in publish-time order (ties in log-time order; the topic is held to sort it). The
    publish time is the sample's time in every log; the log time is when the bench received it in a log
    written since issue 13, and the sample's time too in one written before."""
    path = Path(path)
    imu = topic in IMU_TOPICS  # either name reads the log's IMU samples, in whichever layout it holds them
    mcap, summary, ids = open_messages(path, set(IMU_TOPICS) if imu else {topic})
    with mcap:
        if not ids:
            known = ", ".join(sorted({c.topic for c in summary.channels.values()}))
            raise UnknownTopic(f"{path} has no topic {topic!r}: it has {known}")
        try:
            numbered = enumerate(mcap.messages(summary, ids), start=1)
            batches = {cid for cid, name in ids.items() if name == BATCH_TOPIC}
            if batches:
                rows = _imu_sample_rows(path, ((m.log_time, m.publish_time, m.channel_id in batches,
                                                parse_json(m.data, f"{path}: {ids[m.channel_id]} message {n}"))
                                               for n, m in numbered))
            else:
                rows = ((m.log_time, m.publish_time, parse_json(m.data, f"{path}: {topic} message {n}"))
                        for n, m in numbered)
            yield from sorted(rows, key=lambda row: row[1]) if sample_order else rows
        except READ_ERRORS as exc:
            raise damaged(path, exc) from None


def _imu_sample_rows(path: Path, rows: Iterator[tuple[int, int, bool, Any]]
                     ) -> Iterator[tuple[int, int, dict[str, Any]]]:
    """The samples of a log's /imu/samples messages (each checked) one by one, in the shape of the /imu/sample
    messages of older logs, each at its own sample time: so ``bench log export`` and ``plot`` of either topic
    give a row or a point per sample, whatever the log's age."""
    number = 0
    for log_time, publish_time, batched, message in rows:
        if not batched:  # an /imu/sample message (a log holding both layouts was not written by the bench)
            yield log_time, publish_time, message
            continue
        number += 1
        where = f"{path}: {BATCH_TOPIC} message {number}"
        for sample in per_sample(validate_message(BATCH_TOPIC, message, where)):
            yield log_time, sample_publish_ns(sample["sample_time"]), sample


def last_message(path: str | Path, topic: str) -> dict[str, Any] | None:
    found = None
    for _, message in iter_topic(path, topic):
        found = message
    return found


def message_batches(path: str | Path, topics: set[str], columns: set[str] = frozenset()
                    ) -> Iterator[tuple[dict[int, str], ChunkBatch]]:
    """(channel id -> topic, one chunk's messages of ``topics``) chunk by chunk in file order, undecoded; the
    messages of the ``columns`` topics as columns (see :meth:`McapFile.chunk_batches`)."""
    path = Path(path)
    mcap, summary, ids = open_messages(path, topics)
    bulk = [cid for cid, topic in ids.items() if topic in columns]
    with mcap:
        try:
            for batch in mcap.chunk_batches(summary, ids, bulk):
                yield ids, batch
        except READ_ERRORS as exc:
            raise damaged(path, exc) from None


def fast_messages(path: str | Path, topics: set[str]) -> Iterator[tuple[str, int, bytes]]:
    """(topic, publish time ns, data) of the given topics, chunk by chunk in file order, undecoded (the publish
    time: the sample's time in every log, see :func:`iter_topic_times`)."""
    for ids, batch in message_batches(path, topics):
        for channel, _, _, publish_time, data in batch.messages:
            yield ids[channel], publish_time, data


def read_metadata(path: str | Path) -> dict[str, dict[str, str]]:
    """Every metadata record of a finished log (checked against its index and CRC), without the CRC entries."""
    path = Path(path)
    check_file(path)
    try:
        with McapFile(path) as mcap:
            if not mcap.is_finished():
                raise LogError(f"{path} has no summary (the run did not finish): run 'bench log recover' first")
            return {name: _shown(m) for name, m in mcap.metadata(mcap.summary()).items()}
    except READ_ERRORS as exc:
        raise damaged(path, exc) from None


def is_log(path: Path) -> bool:
    return path.is_file() and path.suffix == ".mcap" and path.stat().st_size > 0


def verify(path: str | Path, lookup: Lookup | None = None) -> list[str]:
    """Every problem found, one sentence each; an empty list means the log is whole and consistent (``lookup``:
    the procedures whose result data is checked too)."""
    path = Path(path)
    check_file(path)
    try:
        return verify_file(path, lookup)
    except OSError as exc:
        raise damaged(path, exc) from None


def recover(path: str | Path, out: str | Path) -> Recovery:
    """Write a finished, indexed MCAP holding every complete record of a damaged one (see bench.log.recover)."""
    path = Path(path)
    check_file(path)
    return recover_file(path, Path(out))
