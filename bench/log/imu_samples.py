"""The IMU's samples in a run log, in either of the two layouts the bench has written.

Since adcs-bench 0.3 a run logs one ``/imu/samples`` message per FIFO drain: the drain's samples as columns
(element ``i`` of every array is sample ``i``; vectors as ``{"x": [...], "y": [...], "z": [...]}``, which
Foxglove's Plot panel reads as ``/imu/samples.accel_g.x[:]`` against ``/imu/samples.sample_time[:]``). Its
publish time is the first sample's time, its log time when the bench received the drain. Logs written before
hold one ``/imu/sample`` message per sample, and stay readable by every ``bench log`` command: this module
is where the two meet. :func:`per_sample` gives a drain's samples as the per-sample messages an older log
holds (the same keys, in the same order), so an export, a plot or a reader of samples sees one shape
whatever the log's age.

Why a message per drain: at 1 kHz a message per sample was a third of an emulated recording's CPU time (its
JSON, the MCAP record, the index entry, each per sample), and most of a log's messages. The batch's JSON is
made by :class:`BatchEncoder`: the bytes ``json.dumps(message, separators=(",", ":"))`` makes of the same
dict (its test holds it to that), each count's and scaled value's text looked up, a drain at once
(:mod:`bench.log.column_texts`).
"""

from __future__ import annotations

import json
from functools import lru_cache
from typing import Any

import numpy as np

from bench.analysis.imu_plausibility import frames_of
from bench.log.column_texts import ScaledTexts, float_text

PER_SAMPLE_TOPIC = "/imu/sample"  # one message per sample: logs written before adcs-bench 0.3
BATCH_TOPIC = "/imu/samples"  # one message per FIFO drain
TOPICS = frozenset({PER_SAMPLE_TOPIC, BATCH_TOPIC})
AXES = ("x", "y", "z")
VECTORS = ("accel_counts", "gyro_counts", "accel_g", "gyro_dps")  # the {"x", "y", "z"} columns
SCALARS = ("sample_time", "temperature_counts", "temperature_c")  # the plain columns
MAX_BATCH_SAMPLES = 4096  # samples in one message: a FIFO drain holds at most 85 (512 bytes of 6-byte frames)


@lru_cache(maxsize=256)
def _head(source: str, position: str, phase: str) -> str:
    """A batch message's first fields as json.dumps writes them (the same few phases and positions recur)."""
    return json.dumps({"source": source, "position": position, "phase": phase}, separators=(",", ":"))[:-1]


class BatchEncoder:
    """The JSON of one ``/imu/samples`` message, made by hand for speed (see the module's docstring): the counts'
    and scaled values' texts looked up (bench.log.column_texts), the sample times' reprs made one by one."""

    def __init__(self) -> None:
        self._texts = ScaledTexts()

    def __getstate__(self) -> dict:  # its cache stays behind (a separate writer process makes its own)
        return {}

    def __setstate__(self, state: dict) -> None:  # (a separate writer process's copy: its tables made now)
        self.__init__()
        self.prepare()

    def prepare(self) -> None:
        """Make the look-up tables now rather than at the first drain (bench.log.column_texts)."""
        self._texts.prepare()

    def encode(self, source: str, position: str, phase: str, times_s: list[float], accel_counts, gyro_counts,
               temperature_counts, accel_g, gyro_dps, temperature_c) -> bytes:
        """The message of one drain: ``times_s`` a list of floats (s since the epoch), the vectors (n, 3) and
        the rest (n,) numpy arrays of the sample's counts and nominal units (g, °/s, °C; sensor frame)."""
        return self.encode_frames(source, position, phase, times_s,
                                  frames_of(accel_counts, temperature_counts, gyro_counts),
                                  frames_of(accel_g, temperature_c, gyro_dps, dtype=np.float64))

    def encode_frames(self, source: str, position: str, phase: str, times_s: list[float], counts: np.ndarray,
                      values: np.ndarray) -> bytes:
        """:meth:`encode`'s message from the drain's counts (n, 7 integers) and values (n, 7 floats), each in the
        FIFO's order: accel x, y, z, temperature, gyro x, y, z."""
        looked_up = self._texts.texts(counts, values) if counts.dtype.kind in "iu" else None
        if looked_up is None:  # counts beyond 16 bits: each formatted on its own
            looked_up = (list(map(str, c)) for c in counts.T.tolist()), ([float_text(v) for v in c]
                                                                       for c in values.T.tolist())
        (ax, ay, az, tc, gx, gy, gz), (fax, fay, faz, ftc, fgx, fgy, fgz) = looked_up
        j = ",".join
        return (f'{_head(source, position, phase)},"sample_time":[{j(map(repr, times_s))}],'
                f'"accel_counts":{{"x":[{j(ax)}],"y":[{j(ay)}],"z":[{j(az)}]}},'
                f'"gyro_counts":{{"x":[{j(gx)}],"y":[{j(gy)}],"z":[{j(gz)}]}},"temperature_counts":[{j(tc)}],'
                f'"accel_g":{{"x":[{j(fax)}],"y":[{j(fay)}],"z":[{j(faz)}]}},'
                f'"gyro_dps":{{"x":[{j(fgx)}],"y":[{j(fgy)}],"z":[{j(fgz)}]}},'
                f'"temperature_c":[{j(ftc)}]}}').encode()


def packed_frames(times_s: np.ndarray, counts: np.ndarray, values: np.ndarray) -> tuple:
    """A drain as what :class:`PackedDrains` encodes: its sample times (n,), its counts (n, 7 integers) and its
    physical values (n, 7 floats), each in the FIFO's order (accel x, y, z, temperature, gyro x, y, z), as
    their bytes, with the counts' dtype. Bytes pickle in a few microseconds where the arrays take tens (a
    separate log writer process gets them so; a shipment's drains share the dtype object, which pickles once
    per shipment). Nothing more is done here: this runs in the process that reads the FIFO, the rest in the
    writer's."""
    return (np.asarray(times_s, dtype=np.float64).tobytes(), counts.dtype, counts.tobytes(),
            np.asarray(values, dtype=np.float64).tobytes())


def packed_drain(times_s, accel_counts, gyro_counts, temperature_counts, accel_g, gyro_dps,
                 temperature_c) -> tuple:
    """:func:`packed_frames` of a drain given as its columns (numpy arrays, as :meth:`BatchEncoder.encode` takes
    them, with ``times_s`` an array too), for a drain whose counts and values are not (n, 7) arrays already."""
    return packed_frames(times_s, frames_of(accel_counts, temperature_counts, gyro_counts),
                         frames_of(accel_g, temperature_c, gyro_dps, dtype=np.float64))


class PackedDrains:
    """The ``/imu/samples`` message of a drain given as :func:`packed_frames`'s values: the arrays again, exactly
    (their bytes), through a :class:`BatchEncoder`."""

    def __init__(self) -> None:
        self._encoder = BatchEncoder()

    def __getstate__(self) -> dict:
        return {}

    def __setstate__(self, state: dict) -> None:  # (a separate writer process's copy: its tables made now)
        self.__init__()
        self._encoder.prepare()

    def encode(self, source: str, position: str, phase: str, columns: tuple) -> bytes:
        times, counts_dtype, counts, values = columns
        times = np.frombuffer(times, np.float64)
        n = len(times)
        return self._encoder.encode_frames(source, position, phase, times.tolist(),
                                           np.frombuffer(counts, counts_dtype).reshape(n, 7),
                                           np.frombuffer(values, np.float64).reshape(n, 7))


def column_lengths(message: dict[str, Any]) -> dict[tuple[str, ...], int]:
    """Each column's length in a (schema-checked) ``/imu/samples`` message, by its path (sample_time first)."""
    return {**{(k,): len(message[k]) for k in SCALARS}, **{(k, a): len(message[k][a]) for k in VECTORS for a in AXES}}


def batch_length(message: dict[str, Any]) -> int | None:
    """The samples of a (schema-checked) ``/imu/samples`` message, or None when its columns differ in length."""
    lengths = set(column_lengths(message).values())
    return lengths.pop() if len(lengths) == 1 else None


def per_sample(message: dict[str, Any]) -> list[dict[str, Any]]:
    """The samples of a checked ``/imu/samples`` message as the ``/imu/sample`` messages an older log holds (the
    same keys in the same order, the same values)."""
    columns = {k: message[k] for k in SCALARS}
    vectors = {k: list(zip(*(message[k][a] for a in AXES), strict=True)) for k in VECTORS}
    source, position, phase = message["source"], message["position"], message["phase"]
    return [{"sample_time": t, "source": source, "accel_counts": list(ac), "gyro_counts": list(gc),
             "temperature_counts": tc, "accel_g": list(ag), "gyro_dps": list(gd), "temperature_c": tp,
             "position": position, "phase": phase}
            for t, ac, gc, tc, ag, gd, tp in zip(columns["sample_time"], vectors["accel_counts"],
                                                 vectors["gyro_counts"], columns["temperature_counts"],
                                                 vectors["accel_g"], vectors["gyro_dps"], columns["temperature_c"],
                                                 strict=True)]


def sample_publish_ns(sample_time_s: float) -> int:
    """A sample's publish time in ns, as the per-sample log gave it: its sample time, rounded."""
    return int(round(sample_time_s * 1e9))
