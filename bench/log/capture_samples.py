"""The IMU samples of one phase of a log (a six-position "capture", the noise run's "noise"), read for
re-analysis in batches and handed on as columns, from either of the log's layouts.

Since adcs-bench 0.3 a log holds one /imu/samples message per FIFO drain, the drain's samples as columns
(:mod:`bench.log.imu_samples`): each is decoded and checked in full, and its columns handed on as they are.
Older logs hold one /imu/sample message per sample, which the rest of this module reads fast.
Re-analysis needs a few fields of each /imu/sample message of its phase (sample time, accel and gyro
counts, position), and those messages are most of a log. Kept as dicts they took about ten times the log's
size, and the garbage collector's passes over them made re-analysis slow down as captures grew. Here the
messages are parsed a batch at a time by one regular expression that accepts only the layout the bench
writes (anything else, or any value out of range, sends the batch to the per-message reader, which decodes
what is not plain JSON in full and names what is wrong), and handed to a sink as typed arrays: by default
:class:`CaptureSamples` keeps them (about 40 bytes a sample, and no Python object per sample); the noise
procedure's sink streams them into its Allan deviation instead and keeps none. Each sample keeps its
message's publish time, the sensor's sample time in every log, by which :class:`CaptureSamples` puts them
in order (a log written since issue 13 has the time the bench received the sample as its log time).
"""

from __future__ import annotations

import json
import re
from array import array
from functools import lru_cache
from pathlib import Path
from typing import Any, NamedTuple, Protocol

import numpy as np

from bench.log.drain_layout import Drain, phase_of, read_drain
from bench.log.imu_samples import BATCH_TOPIC, PER_SAMPLE_TOPIC, TOPICS, sample_publish_ns
from bench.log.logfile import message_batches
from bench.log.specs import EPOCH_HIGH_S, EPOCH_LOW_S, MAX_NAME
from bench.log.values import LogValueError, fields_validator, parse_json, validate_message

CAPTURE_PHASE = b'"phase":"capture"'  # in every message of a capture (the reader skips the others undecoded)
BATCH_MESSAGES = 4096

_KEYS = (b'"sample_time":', b'"accel_counts":[', b'"position":"', b'"gyro_counts":[')
_FIELDS = ("sample_time", "accel_counts", "position")
_validators = {False: fields_validator("/imu/sample", _FIELDS),
               True: fields_validator("/imu/sample", _FIELDS + ("gyro_counts",))}
_TRIPLE = rb"(-?[0-9]{1,6}+,-?[0-9]{1,6}+,-?[0-9]{1,6}+)"


def phase_marker(phase: str) -> bytes:
    """``"phase":"<phase>"`` as the bench writes it (json.dumps, ASCII): in every message of that phase."""
    return json.dumps({"phase": phase}, separators=(",", ":"))[1:-1].encode()


@lru_cache(maxsize=8)
def _layout(phase: str) -> re.Pattern[bytes]:
    """The layout ImuStream writes, field for field, for messages of ``phase``: no quote between the keys, so the
    position found is the message's first "position" (as capture_sample reads it), and one message a line (none
    holds a raw newline). Every repeat is possessive (*+): none can give back a character the next part would
    take, so it is the same pattern, spared the bookkeeping of backtracking."""
    return re.compile(
        rb'^\{"sample_time":([0-9][0-9.eE+-]{0,30}+),"source":"fifo","accel_counts":\[' + _TRIPLE +
        rb'\],"gyro_counts":\[' + _TRIPLE + rb'\],"temperature_counts":-?[0-9]{1,6}+,"accel_g":\[[^]"\n]*+\],'
        rb'"gyro_dps":\[[^]"\n]*+\],"temperature_c":[^,"\n]*+,"position":"([^"\n]*+)",'
        + re.escape(phase_marker(phase)) + rb'\}$', re.MULTILINE)


class SampleColumns(NamedTuple):
    """One batch of samples as columns, in file order."""

    times: np.ndarray  # (n,) sample_time, s since the epoch
    accel: np.ndarray  # (n, 3) int16 accel counts
    gyro: np.ndarray | None  # (n, 3) int16 gyro counts (None when not asked for and not in the bench's layout)
    positions: list[str]  # the positions named
    which: np.ndarray  # (n,) each sample's index into positions


def _in_range(counts: list[int]) -> bool:
    return len(counts) == 3 and all(-32768 <= c <= 32767 for c in counts)


def capture_sample(data: bytes, path: Path | str = "the log", number: int = 0, phase: str = "capture",
                   gyro: bool = False) -> dict[str, Any]:
    """The fields the fit needs from one /imu/sample message of ``phase`` (sample time, accel counts, position,
    and the gyro counts when ``gyro``), read without a full JSON decode and range-checked; any other layout, or
    a value out of range, is decoded as JSON and checked in full, which names what is wrong."""
    try:
        t0, a0, p0 = (data.index(key) + len(key) for key in _KEYS[:3])
        sample_time = float(data[t0:data.index(b",", t0)])
        accel = [int(v) for v in data[a0:data.index(b"]", a0)].split(b",")]
        position = data[p0:data.index(b'"', p0)].decode()
        sample = {"sample_time": sample_time, "accel_counts": accel, "position": position, "phase": phase}
        if gyro:
            g0 = data.index(_KEYS[3]) + len(_KEYS[3])
            sample["gyro_counts"] = [int(v) for v in data[g0:data.index(b"]", g0)].split(b",")]
        if (EPOCH_LOW_S <= sample_time <= EPOCH_HIGH_S and _in_range(accel) and len(position) <= MAX_NAME
                and (not gyro or _in_range(sample["gyro_counts"]))):
            return sample
    except (ValueError, UnicodeDecodeError):
        pass
    where = f"{path}: /imu/sample message {number}"
    return _validators[gyro](parse_json(data, where), where)


def parse_batch(payloads: list[bytes], phase: str = "capture") -> SampleColumns | None:
    """The columns of messages of ``phase`` all in the bench's own layout with every value in range, the same
    values :func:`capture_sample` reads (the same ``float`` and ``int`` of the same bytes); None when any is
    not."""
    # a message holding a newline breaks the one message a line (one find of a byte is faster than a count)
    if not payloads or b"".join(payloads).find(b"\n") != -1:
        return None
    found = _layout(phase).findall(b"\n".join(payloads))
    if len(found) != len(payloads):
        return None
    times_text, accel_text, gyro_text, names = zip(*found, strict=True)
    try:
        times = np.fromiter(map(float, times_text), dtype=np.float64, count=len(found))
        # the layout lets through only three -?[0-9]{1,6} each, which numpy reads as int() does
        accel, gyro = (np.fromstring(b",".join(text), dtype=np.int64, sep=",").reshape(len(found), 3)
                       for text in (accel_text, gyro_text))
        codes = {name: code for code, name in enumerate(dict.fromkeys(names))}
        positions = [name.decode() for name in codes]
    except (ValueError, UnicodeDecodeError):
        return None
    if not (np.all((times >= EPOCH_LOW_S) & (times <= EPOCH_HIGH_S)) and all(len(p) <= MAX_NAME for p in positions)
            and all(np.all(c >= -32768) and np.all(c <= 32767) for c in (accel, gyro))):
        return None
    which = np.fromiter(map(codes.__getitem__, names), dtype=np.intp, count=len(names))
    return SampleColumns(times, accel.astype(np.int16), gyro.astype(np.int16), positions, which)


def columns_of(samples: list[dict[str, Any]], gyro: bool) -> SampleColumns:
    """Checked samples (as :func:`capture_sample` gives them) as columns; the gyro's only when ``gyro``."""
    codes: dict[str, int] = {}
    which = np.array([codes.setdefault(s["position"], len(codes)) for s in samples], dtype=np.intp)
    return SampleColumns(np.array([float(s["sample_time"]) for s in samples], dtype=np.float64),
                         np.array([s["accel_counts"] for s in samples], dtype=np.int16).reshape(-1, 3),
                         np.array([s["gyro_counts"] for s in samples], dtype=np.int16).reshape(-1, 3) if gyro
                         else None, list(codes), which)


class SampleSink(Protocol):
    """Where a :class:`CaptureReader` hands its samples: batch by batch, in file order."""

    def add_columns(self, publish_times_ns: list[int], columns: SampleColumns) -> None: ...


class CaptureSamples:
    """The /imu/sample messages of phase "capture", as the three columns the fit reads, and each message's
    publish time (the sensor's sample time, by which they are put in order)."""

    def __init__(self) -> None:
        self._publish_ns = array("q")
        self._times = array("d")  # sample_time, s since the epoch
        self._accel = array("h")  # accel_counts, three per sample
        self._position = array("H")  # index into _names
        self._names: dict[str, int] = {}

    def __len__(self) -> int:
        return len(self._times)

    def add(self, publish_time_ns: int, sample: dict[str, Any]) -> None:
        """One checked sample (as :func:`capture_sample` gives it); a sample of another phase is left out."""
        if sample.get("phase") != "capture":
            return
        self._publish_ns.append(publish_time_ns)
        self._times.append(sample["sample_time"])
        self._accel.extend(int(v) for v in sample["accel_counts"])  # checked: three integers within int16
        self._position.append(self._code(sample["position"]))

    def add_columns(self, publish_times_ns: list[int], columns: SampleColumns) -> None:
        """Checked samples in bulk, as :func:`parse_batch` gives them (their gyro counts are not kept)."""
        self._publish_ns.extend(publish_times_ns)
        self._times.frombytes(columns.times.astype(np.float64).tobytes())
        self._accel.frombytes(columns.accel.astype(np.int16).tobytes())
        codes = np.array([self._code(p) for p in columns.positions], dtype=np.uint16)
        self._position.frombytes(codes[columns.which].tobytes())

    def _code(self, position: str) -> int:
        return self._names.setdefault(position, len(self._names))

    def in_sample_order(self) -> CaptureSamples:
        """The same samples sorted by publish time, ties in file order. The publish time is the sample's time in
        every log (before issue 13 the log time was too; since, it is when the bench received the sample)."""
        order = np.argsort(np.frombuffer(self._publish_ns, dtype=np.int64), kind="stable")
        if np.all(order[1:] > order[:-1]):
            return self
        out = CaptureSamples()
        out._names = self._names
        out._publish_ns = array("q", np.frombuffer(self._publish_ns, dtype=np.int64)[order].tobytes())
        out._times = array("d", np.frombuffer(self._times, dtype=np.float64)[order].tobytes())
        out._accel = array("h", np.frombuffer(self._accel, dtype=np.int16).reshape(-1, 3)[order].tobytes())
        out._position = array("H", np.frombuffer(self._position, dtype=np.uint16)[order].tobytes())
        return out

    def at(self, position: str) -> tuple[np.ndarray, np.ndarray]:
        """(sample times (n,) s, accel counts (n, 3)) of the samples logged at ``position``, in order."""
        if position not in self._names or not len(self):
            return np.empty(0), np.empty((0, 3), dtype=np.int16)
        mine = np.frombuffer(self._position, dtype=np.uint16) == self._names[position]
        return (np.frombuffer(self._times, dtype=np.float64)[mine],
                np.frombuffer(self._accel, dtype=np.int16).reshape(-1, 3)[mine])


class KeptColumns:
    """A sink that keeps every batch's times and counts, in file order, for a capture read back whole (a
    self-test's, an imu-calibration's, a magnetometer calibration's accelerometer: minutes at most)."""

    def __init__(self) -> None:
        self._times: list[np.ndarray] = []
        self._accel: list[np.ndarray] = []
        self._gyro: list[np.ndarray] = []

    def add_columns(self, publish_times_ns: list[int], columns: SampleColumns) -> None:
        self._times.append(np.asarray(columns.times, dtype=float))
        self._accel.append(np.asarray(columns.accel, dtype=np.int64).reshape(-1, 3))
        if columns.gyro is not None:
            self._gyro.append(np.asarray(columns.gyro, dtype=np.int64).reshape(-1, 3))

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(sample times (n,) s, accel counts (n, 3), gyro counts (n, 3), empty (0, 3) unless read with the gyro)."""
        def joined(parts: list[np.ndarray], shape: tuple[int, ...], dtype) -> np.ndarray:
            return np.concatenate(parts) if parts else np.zeros(shape, dtype=dtype)
        return (joined(self._times, (0,), float), joined(self._accel, (0, 3), np.int64),
                joined(self._gyro, (0, 3), np.int64))


class CaptureReader:
    """Gathers the messages of ``phase`` as the log is read and parses them a batch at a time into ``samples``
    (a :class:`CaptureSamples` unless another sink is given); ``gyro``: the gyro counts are needed too."""

    def __init__(self, path: Path | str, phase: str = "capture", sink: SampleSink | None = None, gyro: bool = False):
        self.path = path
        self.phase, self.gyro = phase, gyro
        self.samples = CaptureSamples() if sink is None else sink
        self._marker = phase_marker(phase)
        self._end = b"," + self._marker + b"}"  # how the bench's messages of the phase end: found without a search
        self._publish_ns: list[int] = []
        self._payloads: list[bytes] = []
        self._numbers: list[int] = []  # each message's number among the topic's, for the error sentence

    def add_chunk(self, topics: dict[int, str], batch, counts: dict[str, int]) -> None:
        """One chunk's IMU messages as :func:`bench.log.logfile.message_batches` gives them (the per-sample topic
        as columns), ``counts`` the messages of each topic before it (moved on past this chunk's); other
        topics' messages are left to the caller."""
        for channel, (_, publish_times, payloads) in batch.columns.items():
            if topics[channel] == PER_SAMPLE_TOPIC:
                self.add_many(publish_times, payloads, counts[PER_SAMPLE_TOPIC] + 1)
                counts[PER_SAMPLE_TOPIC] += len(payloads)
        for channel, _, _, publish_time, data in batch.messages:
            topic = topics[channel]
            if topic in TOPICS:
                counts[topic] += 1
                if topic == BATCH_TOPIC:
                    self.add_batch(data, counts[topic])
                else:
                    self.add(publish_time, data, counts[topic])

    def add(self, publish_time_ns: int, data: bytes, number: int) -> None:
        self._publish_ns.append(publish_time_ns)
        self._payloads.append(data)
        self._numbers.append(number)
        if len(self._payloads) >= BATCH_MESSAGES:
            self.finish()

    def add_many(self, publish_times_ns: list[int], payloads: list[bytes], first_number: int) -> None:
        """Consecutive /imu/sample messages, numbered from ``first_number``: those of the phase are kept (the
        others go undecoded), parsed once a batch is full."""
        mine = [data.endswith(self._end) for data in payloads]
        if all(mine):
            self._publish_ns += publish_times_ns
            self._payloads += payloads
            self._numbers += range(first_number, first_number + len(payloads))
        else:
            others = [data for data, c in zip(payloads, mine, strict=True) if not c]
            if self._marker in b"\n".join(others):  # one search over all the others; only then each
                mine = [c or self._marker in data for c, data in zip(mine, payloads, strict=True)]
            keep = [i for i, c in enumerate(mine) if c]
            self._publish_ns += [publish_times_ns[i] for i in keep]
            self._payloads += [payloads[i] for i in keep]
            self._numbers += [first_number + i for i in keep]
        while len(self._payloads) >= BATCH_MESSAGES:
            self._parse(BATCH_MESSAGES)

    def add_batch(self, data: bytes, number: int) -> None:
        """One /imu/samples message (a FIFO drain's samples as columns, the layout since adcs-bench 0.3), numbered
        ``number`` among that topic's, its samples kept in file order after those gathered before it. One in the
        bench's own layout is read fast (:mod:`bench.log.drain_layout`: what the fit reads, checked in full) and
        skipped unread when of another phase; any other is decoded as JSON (one that is not is named, whatever
        its phase) and, when of the phase, checked in full."""
        phase = phase_of(data)
        if phase is not None and phase != self.phase:
            return  # another phase's drain, in the bench's layout: its values are not read
        drain = read_drain(data) if phase is not None else None
        if drain is None:
            where = f"{self.path}: {BATCH_TOPIC} message {number}"
            message = parse_json(data, where)
            if isinstance(message, dict) and isinstance(message.get("phase"), str) and message["phase"] != self.phase:
                return
            message = validate_message(BATCH_TOPIC, message, where)
            drain = Drain(message["position"], np.array(message["sample_time"], dtype=np.float64),
                          _xyz(message["accel_counts"]), _xyz(message["gyro_counts"]))
        self.finish()  # what came before this message goes first
        self.samples.add_columns([sample_publish_ns(t) for t in drain.times.tolist()], SampleColumns(
            drain.times, drain.accel, drain.gyro if self.gyro else None, [drain.position],
            np.zeros(len(drain.times), dtype=np.intp)))

    def finish(self) -> None:
        """Parse what is gathered."""
        self._parse(len(self._payloads))

    def _parse(self, n: int) -> None:
        """The first ``n`` gathered: in bulk when all are in the bench's layout, else message by message (a
        message that decodes to another phase is left out)."""
        if not n:
            return
        publish_ns, payloads, numbers = self._publish_ns[:n], self._payloads[:n], self._numbers[:n]
        del self._publish_ns[:n], self._payloads[:n], self._numbers[:n]
        parsed = parse_batch(payloads, self.phase)
        if parsed is not None:
            self.samples.add_columns(publish_ns, parsed)
            return
        kept = [(t_ns, sample) for t_ns, data, number in zip(publish_ns, payloads, numbers, strict=True)
                if (sample := capture_sample(data, self.path, number, self.phase, self.gyro)).get("phase")
                == self.phase]
        if kept:
            self.samples.add_columns([t for t, _ in kept], columns_of([s for _, s in kept], self.gyro))


def _xyz(column: dict[str, list[int]]) -> np.ndarray:
    """(n, 3) int16 counts of a checked {"x", "y", "z"} column (each within int16)."""
    return np.array([column["x"], column["y"], column["z"]], dtype=np.int16).T.copy()


def accepted_capture(path: Path | str, phase: str, first_sample_time: float, samples: int, event: str
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(accel counts (n, 3), gyro counts (n, 3)) of a capture of ``phase`` that its procedure accepted: the
    ``samples`` samples from the one at ``first_sample_time`` on (logged as its repr, so read back to the bit),
    as ``event`` (the event that counted them, for the error sentence) says; the last sample at that time
    starts it, should the time recur. Shared by the procedures whose captures are read back whole."""
    sink = KeptColumns()
    read_phase_samples(path, phase, sink, gyro=True)
    times, accel, gyro = sink.arrays()
    starts = np.flatnonzero(times == first_sample_time)
    first = int(starts[-1]) if starts.size else len(times)
    if len(times) - first < samples:
        raise LogValueError(f"{path}: {event} counts {samples} samples from {first_sample_time!r} s but the log "
                            f"holds {len(times) - first} from there: the log is damaged or was not written by "
                            "adcs-bench")
    return accel[first:first + samples], gyro[first:first + samples]


def read_phase_samples(path: Path | str, phase: str, sink: SampleSink, gyro: bool = False) -> None:
    """Every IMU sample of ``phase`` in the log at ``path`` into ``sink``, as columns, in file order (the way a
    procedure's re-analysis reads back the capture it streamed live), from /imu/samples or, in a log written
    before adcs-bench 0.3, /imu/sample messages (one not in the bench's own layout is decoded and checked one
    by one, as :class:`CaptureReader` does)."""
    reader = CaptureReader(path, phase, sink, gyro=gyro)
    counts = {PER_SAMPLE_TOPIC: 0, BATCH_TOPIC: 0}
    for topics, batch in message_batches(Path(path), set(TOPICS), columns={PER_SAMPLE_TOPIC}):
        reader.add_chunk(topics, batch, counts)
    reader.finish()
