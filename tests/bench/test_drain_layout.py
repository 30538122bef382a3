"""Re-analysis reads a drain in the bench's own layout without a full JSON decode: the same values the decode
gives, every value it reads checked, and anything else handed to the full decode (which names what is wrong)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from bench.errors import LogError
from bench.log.capture_samples import CaptureReader
from bench.log.drain_layout import phase_of, read_drain
from bench.log.imu_samples import BatchEncoder


def drain_bytes(seed: int, n: int = 20, position: str = "+Z up", phase: str = "capture") -> bytes:
    rng = np.random.default_rng(seed)
    accel = rng.integers(-32768, 32768, (n, 3))
    gyro = rng.integers(-32768, 32768, (n, 3))
    temperature = rng.integers(-32768, 32768, n)
    times = (1.8e9 + rng.uniform(0, 1e8) + np.arange(n) * 1e-3).tolist()
    return BatchEncoder().encode("fifo", position, phase, times, accel, gyro, temperature, accel / 16384.0,
                                 gyro / 131.0, temperature / 333.87 + 21.0)


@pytest.mark.parametrize("seed, n", [(0, 1), (1, 20), (2, 36), (3, 85)])
def test_a_drain_in_the_bench_layout_reads_as_its_json_decodes(seed, n):
    data = drain_bytes(seed, n)
    message = json.loads(data)
    drain = read_drain(data)
    assert drain.position == "+Z up" and phase_of(data) == "capture"
    assert drain.times.tolist() == message["sample_time"]  # the same doubles, bit for bit
    assert drain.accel.dtype == np.int16 and drain.accel.tolist() == [list(v) for v in zip(
        *(message["accel_counts"][a] for a in "xyz"), strict=True)]
    assert drain.gyro.tolist() == [list(v) for v in zip(*(message["gyro_counts"][a] for a in "xyz"), strict=True)]


@pytest.mark.parametrize("change", [
    (b'"accel_counts":{"x":[', b'"accel_counts":{"x":[40000,'),  # a count out of int16, and a column too long
    (b'"gyro_dps":{"x":[', b'"gyro_dps":{"x":[1,'),  # an unread column of another length
    (b'"sample_time":[1', b'"sample_time":[9'),  # a time after 2100
    (b'"position":"+Z up"', b'"position":"+Z \\"up"'),  # an escaped quote: the JSON decoder decides
    (b'{"source":"fifo",', b'{"source":"fifo","extra":1,'),  # another layout
    (b'"temperature_c":[', b'"temperature_c":[NaN,'),  # not JSON at all
])
def test_anything_else_goes_to_the_full_decode_which_reads_or_names_it(change):
    data = drain_bytes(5).replace(*change, 1)
    assert read_drain(data) is None
    reader = CaptureReader("run.mcap", gyro=True)
    try:
        reader.add_batch(data, 9)
        reader.finish()
    except LogError as exc:
        assert "run.mcap: /imu/samples message 9" in str(exc)
        return
    times, accel = reader.samples.at(json.loads(data)["position"])  # read in full: the same as its JSON
    assert times.tolist() == json.loads(data)["sample_time"] and len(accel) == len(times)


def test_a_drain_of_another_phase_is_skipped_without_reading_its_values():
    reader = CaptureReader("run.mcap")
    reader.add_batch(drain_bytes(6, phase="settle").replace(b'"sample_time":[1', b'"sample_time":[9', 1), 1)
    reader.finish()
    assert len(reader.samples) == 0
