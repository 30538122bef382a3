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
dict (its test holds it to that), with each scaled value's repr worked out once (:class:`FloatReprs`).
"""

from __future__ import annotations

import json
from functools import lru_cache
from typing import Any

import numpy as np

PER_SAMPLE_TOPIC = "/imu/sample"  # one message per sample: logs written before adcs-bench 0.3
BATCH_TOPIC = "/imu/samples"  # one message per FIFO drain
TOPICS = frozenset({PER_SAMPLE_TOPIC, BATCH_TOPIC})
AXES = ("x", "y", "z")
VECTORS = ("accel_counts", "gyro_counts", "accel_g", "gyro_dps")  # the {"x", "y", "z"} columns
SCALARS = ("sample_time", "temperature_counts", "temperature_c")  # the plain columns
MAX_BATCH_SAMPLES = 4096  # samples in one message: a FIFO drain holds at most 85 (512 bytes of 6-byte frames)


class FloatReprs(dict):
    """``reprs[x]`` is ``repr(x)``, worked out once per value: a sample's g, °/s and °C are its counts scaled,
    so a few hundred values recur (at rest, the counts within a few of their mean) and formatting a
    17-digit float is most of a sample's JSON. Keys compare as floats do, so 0.0 and -0.0 would share one
    entry: the scaled counts never make -0.0 (an integer 0 divided by a scale is +0.0), and a NaN, which
    equals nothing, is formatted every time (and never fits JSON anyway). Cleared when it holds ``MOST``."""

    MOST = 1 << 16

    def __missing__(self, x: float) -> str:
        text = self[x] = repr(x)
        return text


@lru_cache(maxsize=256)
def _head(source: str, position: str, phase: str) -> str:
    """A batch message's first fields as json.dumps writes them (the same few phases and positions recur)."""
    return json.dumps({"source": source, "position": position, "phase": phase}, separators=(",", ":"))[:-1]


class BatchEncoder:
    """The JSON of one ``/imu/samples`` message, made by hand for speed (see the module's docstring)."""

    def __init__(self) -> None:
        self._reprs = FloatReprs()

    def __getstate__(self) -> dict:  # its cache stays behind (a separate writer process makes its own)
        return {}

    def __setstate__(self, state: dict) -> None:
        self.__init__()

    def encode(self, source: str, position: str, phase: str, times_s: list[float], accel_counts, gyro_counts,
               temperature_counts, accel_g, gyro_dps, temperature_c) -> bytes:
        """The message of one drain: ``times_s`` a list of floats (s since the epoch), the vectors (n, 3) and
        the rest (n,) numpy arrays of the sample's counts and nominal units (g, °/s, °C; sensor frame)."""
        reprs = self._reprs
        if len(reprs) > FloatReprs.MOST:
            reprs.clear()
        scaled = reprs.__getitem__

        def ints(rows) -> str:
            x, y, z = rows.T.tolist()
            return f'{{"x":[{",".join(map(str, x))}],"y":[{",".join(map(str, y))}],"z":[{",".join(map(str, z))}]}}'

        def floats(rows) -> str:
            x, y, z = rows.T.tolist()
            return (f'{{"x":[{",".join(map(scaled, x))}],"y":[{",".join(map(scaled, y))}],'
                    f'"z":[{",".join(map(scaled, z))}]}}')

        return (f'{_head(source, position, phase)},"sample_time":[{",".join(map(repr, times_s))}],'
                f'"accel_counts":{ints(accel_counts)},"gyro_counts":{ints(gyro_counts)},'
                f'"temperature_counts":[{",".join(map(str, temperature_counts.tolist()))}],'
                f'"accel_g":{floats(accel_g)},"gyro_dps":{floats(gyro_dps)},'
                f'"temperature_c":[{",".join(map(scaled, temperature_c.tolist()))}]}}').encode()


def packed_drain(times_s, accel_counts, gyro_counts, temperature_counts, accel_g, gyro_dps,
                 temperature_c) -> tuple:
    """A drain's columns (numpy arrays, as :meth:`BatchEncoder.encode` takes them, with ``times_s`` an array too)
    as their dtypes and bytes: what :class:`PackedDrains` encodes, and what pickles in a few microseconds where
    the arrays take tens (a separate log writer process gets them so; a shipment's drains share the few dtype
    objects, which pickle once per shipment)."""
    return (times_s.dtype, times_s.tobytes(), accel_counts.dtype, accel_counts.tobytes(), gyro_counts.dtype,
            gyro_counts.tobytes(), temperature_counts.dtype, temperature_counts.tobytes(), accel_g.dtype,
            accel_g.tobytes(), gyro_dps.dtype, gyro_dps.tobytes(), temperature_c.dtype, temperature_c.tobytes())


class PackedDrains:
    """The ``/imu/samples`` message of a drain given as :func:`packed_drain`'s values: the arrays again, exactly
    (their bytes), through a :class:`BatchEncoder`."""

    def __init__(self) -> None:
        self._encoder = BatchEncoder()

    def __getstate__(self) -> dict:
        return {}

    def __setstate__(self, state: dict) -> None:
        self.__init__()

    def encode(self, source: str, position: str, phase: str, columns: tuple) -> bytes:
        times, accel_counts, gyro_counts, temperature_counts, accel_g, gyro_dps, temperature_c = (
            np.frombuffer(columns[i + 1], columns[i]) for i in range(0, 14, 2))
        n = len(times)
        return self._encoder.encode(source, position, phase, times.tolist(), accel_counts.reshape(n, 3),
                                    gyro_counts.reshape(n, 3), temperature_counts, accel_g.reshape(n, 3),
                                    gyro_dps.reshape(n, 3), temperature_c)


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
