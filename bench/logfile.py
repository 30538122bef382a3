"""Reading run logs after the fact: open with a clear word on what is wrong, summarise, verify, recover.

Everything here works from the MCAP file alone. ``summarise`` reads only the
summary section and the metadata records it indexes, so its time does not
grow with the file; the rest read the messages.
"""

from __future__ import annotations

import io
import json
import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import zstandard
from mcap.exceptions import EndOfFile, McapError
from mcap.opcode import Opcode
from mcap.reader import FOOTER_SIZE, make_reader
from mcap.records import Channel, Footer, Message, Metadata, MetadataIndex, Schema, Statistics, SummaryOffset
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from bench.errors import BenchError
from bench.log_schema import RESULT_METADATA, RUN_METADATA

MAGIC = b"\x89MCAP0\r\n"
# what a damaged file can make the MCAP reader (and its decompressors) raise
READ_ERRORS = (McapError, struct.error, ValueError, KeyError, EOFError, OSError, UnicodeDecodeError,
               json.JSONDecodeError, IndexError, TypeError, AttributeError, RuntimeError, zstandard.ZstdError,
               MemoryError, OverflowError)


class LogError(BenchError):
    """A log file that cannot be read as asked (exit 3)."""


def check_file(path: Path) -> None:
    """One sentence for a path that is no MCAP log at all."""
    if not path.exists():
        raise LogError(f"the log file {path} does not exist: check the path")
    if path.is_dir():
        raise LogError(f"{path} is a folder: give the run.mcap inside it")
    size = path.stat().st_size
    if size == 0:
        raise LogError(f"{path} is empty (0 bytes): the run that should have written it never started logging")
    with path.open("rb") as fh:
        head = fh.read(len(MAGIC))
    if head != MAGIC[:len(head)] or len(head) < len(MAGIC):
        raise LogError(f"{path} is not an MCAP file (it does not start with the MCAP magic bytes)")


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

    def as_dict(self) -> dict[str, Any]:
        return {"file": self.path, "finished": self.finished, "size_bytes": self.size_bytes,
                "procedure": self.run.get("procedure"), "serial": self.run.get("serial"),
                "station": self.run.get("station"), "software_version": self.run.get("software_version"),
                "outcome": self.result.get("outcome"), "start_time": self.start_time, "end_time": self.end_time,
                "duration_s": None if self.start_time is None else self.end_time - self.start_time,
                "message_count": self.message_count,
                "topics": [t.__dict__ for t in self.topics], "measurements": self.measurements,
                "run_metadata": self.run, "note": self.note}


def _records(data: bytes) -> list:
    """The records in a slice of a file (the slice's end is where reading stops)."""
    out = []
    try:
        for record in StreamReader(io.BytesIO(data), skip_magic=True).records:
            out.append(record)
    except EndOfFile:
        pass
    return out


def _summary_groups(fh, size: int) -> tuple[dict[int, Channel], Statistics, dict[str, dict[str, str]]] | None:
    """Channels, statistics and metadata through the footer's summary offsets: a few small reads
    whatever the file's length (the chunk indexes, which grow with it, are never read)."""
    if size < len(MAGIC) * 2 + FOOTER_SIZE:
        return None
    fh.seek(size - len(MAGIC) - FOOTER_SIZE)
    footer = next((r for r in _records(fh.read(FOOTER_SIZE)) if isinstance(r, Footer)), None)
    if footer is None or footer.summary_offset_start == 0:
        return None
    fh.seek(footer.summary_offset_start)
    offsets = {r.group_opcode: r for r in _records(fh.read(size - len(MAGIC) - FOOTER_SIZE
                                                           - footer.summary_offset_start))
               if isinstance(r, SummaryOffset)}

    def group(opcode: Opcode) -> list:
        o = offsets.get(opcode)
        if o is None:
            return []
        fh.seek(o.group_start)
        return _records(fh.read(o.group_length))

    channels = {r.id: r for r in group(Opcode.CHANNEL) if isinstance(r, Channel)}
    stats = next((r for r in group(Opcode.STATISTICS) if isinstance(r, Statistics)), None)
    if stats is None:
        return None
    metadata = {}
    for index in group(Opcode.METADATA_INDEX):
        if isinstance(index, MetadataIndex):
            fh.seek(index.offset)
            record = next((r for r in _records(fh.read(index.length)) if isinstance(r, Metadata)), None)
            if record is not None:
                metadata[record.name] = dict(record.metadata)
    return channels, stats, metadata


def summarise(path: str | Path) -> LogSummary:
    """What the log is, from its summary offsets and metadata only; a log without a summary is scanned."""
    path = Path(path)
    check_file(path)
    size = path.stat().st_size
    with path.open("rb") as fh:
        try:
            found = _summary_groups(fh, size)
        except READ_ERRORS:
            found = None
    if found is None:
        return _scan_unfinished(path, size)
    channels, stats, metadata = found
    start, end = stats.message_start_time / 1e9, stats.message_end_time / 1e9
    span = max(end - start, 1e-9)
    topics = []
    for cid, channel in sorted(channels.items(), key=lambda kv: kv[1].topic):
        n = stats.channel_message_counts.get(cid, 0)
        topics.append(TopicSummary(channel.topic, n, n / span if n > 1 else None))
    result = metadata.get(RESULT_METADATA, {})
    try:
        measurements = json.loads(result.get("measurements", "[]"))
    except json.JSONDecodeError:
        measurements = []
    return LogSummary(str(path), True, size, metadata.get(RUN_METADATA, {}), result, start, end,
                      stats.message_count, topics, measurements)


def _scan_unfinished(path: Path, size: int) -> LogSummary:
    counts: dict[str, int] = {}
    topic_of: dict[int, str] = {}
    first = last = None
    run: dict[str, str] = {}
    total = 0
    problem = ""
    with path.open("rb") as fh:
        try:
            for record in StreamReader(fh, skip_magic=False).records:
                if isinstance(record, Metadata) and record.name == RUN_METADATA:
                    run = dict(record.metadata)
                elif isinstance(record, Channel):
                    counts.setdefault(record.topic, 0)
                    topic_of[record.id] = record.topic
                elif isinstance(record, Message):
                    topic = topic_of.get(record.channel_id, "?")
                    counts[topic] = counts.get(topic, 0) + 1
                    total += 1
                    t = record.log_time / 1e9
                    first = t if first is None else min(first, t)
                    last = t if last is None else max(last, t)
        except READ_ERRORS as exc:
            problem = str(exc) or type(exc).__name__
    topics = [TopicSummary(t, n, None) for t, n in sorted(counts.items())]
    note = (f"no summary: the run that wrote it did not finish (crashed or killed); {total} complete messages "
            f"can still be read{f' before the damage ({problem})' if problem else ''}; "
            "'bench log recover' writes them to a finished file")
    return LogSummary(str(path), False, size, run, {}, first, last if last is not None else first, total, topics,
                      [], note)


def iter_topic(path: str | Path, topic: str) -> Iterator[tuple[int, dict[str, Any]]]:
    """(log time ns, decoded message) of one topic, in log-time order."""
    path = Path(path)
    check_file(path)
    with path.open("rb") as fh:
        try:
            reader = make_reader(fh)
            summary = reader.get_summary()
            if summary is None:
                raise LogError(f"{path} has no summary (the run did not finish): run 'bench log recover' first")
            if topic not in {c.topic for c in summary.channels.values()}:
                known = ", ".join(sorted({c.topic for c in summary.channels.values()}))
                raise LogError(f"{path} has no topic {topic!r}: it has {known}")
            for _, _, message in reader.iter_messages(topics=[topic]):
                yield message.log_time, json.loads(message.data)
        except LogError:
            raise
        except READ_ERRORS as exc:
            why = str(exc) or type(exc).__name__
            raise LogError(f"{path} is damaged ({why}): run 'bench log verify' on it") from None


def last_message(path: str | Path, topic: str) -> dict[str, Any] | None:
    found = None
    for _, message in iter_topic(path, topic):
        found = message
    return found


@dataclass
class Recovery:
    messages: int
    metadata: int
    damage_offset: int | None  # byte where the first unreadable record starts (None: no damage)
    size_bytes: int
    problem: str


def recover(path: str | Path, out: str | Path) -> Recovery:
    """Write a finished, indexed MCAP holding every complete record of a damaged one."""
    path, out = Path(path), Path(out)
    check_file(path)
    if out.resolve() == path.resolve():
        raise LogError("recover writes a new file: give -o another path than the damaged log")
    size = path.stat().st_size
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    messages = metadata = 0
    damage, problem = None, ""
    with path.open("rb") as fh, out.open("wb") as target:
        writer = Writer(target, compression=CompressionType.ZSTD)
        writer.start(profile="", library="adcs-bench recover")
        stream = StreamReader(fh, skip_magic=False, emit_chunks=False)
        offset = 0
        try:
            for record in stream.records:
                offset = fh.tell()
                if isinstance(record, Schema):
                    schemas[record.id] = writer.register_schema(record.name, record.encoding, record.data)
                elif isinstance(record, Channel):
                    channels[record.id] = writer.register_channel(record.topic, record.message_encoding,
                                                                   schemas.get(record.schema_id, 0),
                                                                   dict(record.metadata))
                elif isinstance(record, Message) and record.channel_id in channels:
                    writer.add_message(channels[record.channel_id], record.log_time, record.data,
                                       record.publish_time, record.sequence)
                    messages += 1
                elif isinstance(record, Metadata):
                    writer.add_metadata(record.name, dict(record.metadata))
                    metadata += 1
        except READ_ERRORS as exc:
            damage, problem = offset, str(exc) or type(exc).__name__
        writer.finish()
    if damage is None and messages == 0 and size > len(MAGIC):
        damage = len(MAGIC)
    return Recovery(messages, metadata, damage, size, problem)


def is_log(path: Path) -> bool:
    return path.is_file() and path.suffix == ".mcap" and os.path.getsize(path) > 0


def verify(path: str | Path) -> list[str]:
    """Every problem found, one sentence each; an empty list means the log is whole and consistent."""
    from mcap.records import Footer

    from bench.records import Measurement, Outcome, RunRecord, StepRecord, decide_outcome

    path = Path(path)
    check_file(path)
    problems: list[str] = []
    last = None
    topic_of: dict[int, str] = {}
    measurements: list[dict] = []
    result_message = None
    kind = None
    counts: dict[str, int] = {}
    with path.open("rb") as fh:
        try:
            for record in StreamReader(fh, skip_magic=False, validate_crcs=True).records:
                last = record
                if isinstance(record, Channel):
                    topic_of[record.id] = record.topic
                elif isinstance(record, Metadata) and record.name == RUN_METADATA:
                    kind = record.metadata.get("kind")
                elif isinstance(record, Message):
                    topic = topic_of.get(record.channel_id)
                    counts[topic] = counts.get(topic, 0) + 1
                    if topic == "/measurement":
                        measurements.append(json.loads(record.data))
                    elif topic == "/result":
                        result_message = json.loads(record.data)
        except READ_ERRORS as exc:
            problems.append(f"the file is damaged near byte {fh.tell()} ({str(exc) or type(exc).__name__}): "
                            "'bench log recover' saves what comes before")
    if not problems and not isinstance(last, Footer):
        problems.append("the file was not finished (no footer): the run crashed or was killed")
    if kind == "simulation":  # a simulation has no measurements or outcome to re-derive
        if not counts.get("/sim/estimate"):
            problems.append("the simulation log holds no /sim/estimate message: the simulation did not run")
        return problems
    if result_message is None:
        problems.append("the log holds no /result message: the run did not end normally")
        return problems
    metadata = {}
    if not problems:
        try:
            with path.open("rb") as fh:
                metadata = {m.name: dict(m.metadata) for m in make_reader(fh).iter_metadata()}
        except READ_ERRORS as exc:
            problems.append(f"the metadata cannot be read ({exc})")
    logged = metadata.get(RESULT_METADATA, {}).get("outcome")
    if logged is not None and logged != result_message.get("outcome"):
        problems.append(f"the result metadata says {logged} but the /result message says "
                        f"{result_message.get('outcome')}")
    record = RunRecord(result_message.get("procedure", ""), "", "", "", 0.0)
    record.steps = [StepRecord(s["name"], s.get("title", ""), Outcome(s["outcome"]))
                    for s in result_message.get("steps", [])]
    record.measurements = [Measurement.from_dict({**m, "outcome": _judge(m)}) for m in measurements]
    record.error, record.aborted = result_message.get("error"), result_message.get("aborted")
    recomputed = decide_outcome(record).value
    if recomputed != result_message.get("outcome"):
        problems.append(f"the logged measurements give {recomputed}, but the logged result is "
                        f"{result_message.get('outcome')}")
    for m in measurements:
        spec_outcome = _judge(m)
        if spec_outcome != m.get("outcome"):
            problems.append(f"measurement {m.get('name')} = {m.get('value')} against {m.get('low')}..{m.get('high')} "
                            f"is {spec_outcome}, but the log says {m.get('outcome')}")
    if len(measurements) != len(result_message.get("measurements", [])):
        problems.append(f"{len(measurements)} /measurement messages but the result lists "
                        f"{len(result_message.get('measurements', []))}")
    return problems


def _judge(m: dict) -> str:
    from bench.records import MeasurementSpec

    value = m.get("value")
    spec = MeasurementSpec(m.get("name", ""), m.get("unit", ""), "", m.get("low"), m.get("high"))
    return spec.judge(float("nan") if value is None else value, "").outcome.value


def fast_messages(path: str | Path, topics: set[str]) -> Iterator[tuple[str, int, bytes]]:
    """(topic, log time ns, data) of the given topics, chunk by chunk in file order.

    Walks each chunk's records with ``struct`` directly and skips the messages
    of other channels without building objects for them: several times faster
    than the general reader on logs of many small messages. Finished logs only.
    """
    import struct as st

    path = Path(path)
    check_file(path)
    with path.open("rb") as fh:
        try:
            summary = make_reader(fh).get_summary()
        except READ_ERRORS as exc:
            raise LogError(f"{path} cannot be read ({str(exc) or type(exc).__name__})") from None
        if summary is None:
            raise LogError(f"{path} has no summary (the run did not finish): run 'bench log recover' first")
        wanted = {cid: ch.topic for cid, ch in summary.channels.items() if ch.topic in topics}
        decompress = zstandard.ZstdDecompressor()
        for index in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
            fh.seek(index.chunk_start_offset)
            raw = fh.read(index.chunk_length)
            try:
                pos = 9  # opcode and record length
                _, _, uncompressed_size, _ = st.unpack_from("<QQQI", raw, pos)
                pos += 28
                (n,) = st.unpack_from("<I", raw, pos)
                compression = raw[pos + 4:pos + 4 + n].decode()
                pos += 4 + n
                (length,) = st.unpack_from("<Q", raw, pos)
                payload = raw[pos + 8:pos + 8 + length]
                if compression == "zstd":
                    data = decompress.decompress(payload, max_output_size=uncompressed_size)
                elif compression == "lz4":
                    import lz4.frame
                    data = lz4.frame.decompress(payload)
                else:
                    data = payload
            except READ_ERRORS as exc:
                raise LogError(f"{path} has a damaged chunk at byte {index.chunk_start_offset} "
                               f"({str(exc) or type(exc).__name__}): run 'bench log verify' on it") from None
            view, pos, end = memoryview(data), 0, len(data)
            while pos < end:
                opcode, length = data[pos], st.unpack_from("<Q", data, pos + 1)[0]
                body = pos + 9
                if opcode == Opcode.MESSAGE:
                    (channel_id,) = st.unpack_from("<H", data, body)
                    topic = wanted.get(channel_id)
                    if topic is not None:
                        (log_time,) = st.unpack_from("<Q", data, body + 6)
                        yield topic, log_time, bytes(view[body + 22:body + length])
                pos = body + length
