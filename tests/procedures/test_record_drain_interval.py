"""The emulated recording's drain interval: chosen from the FIFO's frame, logged, and what a replay drains at.

A run with no link to measure (the in-process emulator) drains the FIFO every 20 ms when the FIFO still has
room for 12 ms more of samples then, else every 10 ms; the choice is logged with the "configured" event, so a
replay makes the same transactions, and a recording from before the interval was logged replays at 10 ms.
The FIFO holds 512 bytes (RM-MPU-9250A-00 §4.38-4.39, "FIFO_COUNT ... 512 bytes"): 36 frames of 14 bytes, 23 of
22 with slave 0's 8 bytes.
"""

import base64
import json
from dataclasses import replace

import numpy as np
import pytest

import procedures
from bench.log.imu_samples import PackedDrains
from bench.log.later import later_writer
from bench.log.replay import compare_with_recording, replay_setup
from bench.run.records import Outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import DEFAULT_PROFILE
from fixtures.profile import load_profile
from procedures.imu_stream import ImuBatch, ImuStream
from procedures.record.descriptor import RecordOptions
from procedures.record.procedure import (
    LEGACY_DRAIN_INTERVAL_S,
    MAG_PERIOD_S,
    MIN_FIFO_ROOM_S,
    drain_interval_for,
)
from procedures.record.replay import logged_drain_interval_s
from tests.logged import drain_samples, messages

FIFO_COUNTH, FIFO_DEPTH_BYTES = 0x72, 512


@pytest.mark.parametrize("frame_bytes, rate_hz, expected_s", [(14, 1000.0, 0.02), (22, 1000.0, 0.01),
                                                              (22, 500.0, 0.02), (14, 250.0, 0.02)])
def test_the_interval_leaves_the_fifo_room_and_is_whole_magnetometer_periods(frame_bytes, rate_hz, expected_s):
    interval = drain_interval_for(frame_bytes, rate_hz)
    assert interval == pytest.approx(expected_s)
    assert FIFO_DEPTH_BYTES // frame_bytes / rate_hz - interval >= MIN_FIFO_ROOM_S
    assert round(interval / MAG_PERIOD_S, 9) == int(round(interval / MAG_PERIOD_S))


@pytest.fixture(scope="module", params=["bypass", "i2c-master"])
def recorded(request, tmp_path_factory):
    profile = replace(load_profile(DEFAULT_PROFILE), magnetometer_path=request.param)
    setup, _ = emulated_setup(procedures.get("record"), profile, tmp_path_factory.mktemp("rec"), seed=3,
                              options=RecordOptions(duration_s=1.0))
    result = execute(setup)
    assert result.outcome is Outcome.PASS
    return request.param, result


def test_the_run_logs_its_interval_and_drains_at_it(recorded):
    path, result = recorded
    log = result.run_dir / "run.mcap"
    (configured,) = [e for e in messages(log, "/procedure/event") if e["event"] == "configured"]
    expected = 0.02 if path == "bypass" else 0.01
    assert configured["fields"]["drain_interval_s"] == pytest.approx(expected)
    counts = [t for t in messages(log, "/bus/transaction")
              if t["address"] == 0x68 and base64.b64decode(t["write"]) == bytes([FIFO_COUNTH])]
    gaps = np.diff([t["time"] for t in counts[-21:-1]])  # the capture's last drains (then the final count)
    assert np.allclose(gaps, expected, atol=1e-3)
    assert result.record.data["counts"]["fifo_overflows"] == 0


def test_the_replay_drains_at_the_logged_interval(recorded, tmp_path):
    _, result = recorded
    setup, recording = replay_setup(result.run_dir / "run.mcap", procedures.get("record"), tmp_path)
    assert setup.procedure.drain_interval_s == pytest.approx(logged_drain_interval_s(recording))
    replayed = execute(setup)
    assert replayed.outcome is Outcome.PASS and compare_with_recording(replayed.result, recording) == []
    assert replayed.record.data["counts"] == result.record.data["counts"]


class _Recording:
    def __init__(self, events):
        self.messages = {"/procedure/event": events}


@pytest.mark.parametrize("fields", [{}, {"drain_interval_s": None}, {"drain_interval_s": True},
                                    {"drain_interval_s": -1.0}])
def test_a_log_without_the_interval_replays_at_the_one_every_log_drained_at_before(fields):
    events = [{"event": "started", "fields": {"drain_interval_s": 0.5}},
              {"event": "configured", "fields": fields}]
    assert logged_drain_interval_s(_Recording(events)) == LEGACY_DRAIN_INTERVAL_S == 0.01
    assert logged_drain_interval_s(_Recording([])) == LEGACY_DRAIN_INTERVAL_S


def test_a_logged_interval_is_the_one_replayed():
    events = [{"event": "configured", "fields": {"drain_interval_s": 0.02}}]
    assert logged_drain_interval_s(_Recording(events)) == 0.02


class _Log:
    def __init__(self):
        self.got = []

    def write_encoded(self, topic, times, payloads):
        self.got.append((topic.name, times, payloads))


def test_a_drain_is_one_imu_samples_message_published_at_its_first_sample():
    rng = np.random.default_rng(4)
    n = 20
    accel, gyro = rng.integers(-32768, 32768, (n, 3)), rng.integers(-40, 40, (n, 3))
    temperature = rng.integers(-500, 3000, n)
    times = 1.8e9 + np.arange(n) * 1e-3
    batch = ImuBatch(times, accel, gyro, temperature, accel / 16384.0, gyro / 131.0, temperature / 333.87 + 21.0,
                     overflowed=False)
    log = _Log()
    stream = ImuStream.__new__(ImuStream)
    stream.log, (handle_of, stream._write) = log, later_writer(log)
    stream._drains = handle_of(PackedDrains())
    stream._log(batch, "record", "+Z up")
    stream._log(ImuBatch.join([]), "record", "+Z up")  # an empty drain writes nothing
    [(topic, published, payloads)] = log.got
    assert topic == "/imu/samples" and list(published) == [times[0]] and len(payloads) == 1
    samples = drain_samples(json.loads(payloads[0]))
    assert [s["sample_time"] for s in samples] == times.tolist()
    assert [s["accel_counts"] for s in samples] == accel.tolist()
    assert [s["gyro_dps"] for s in samples] == (gyro / 131.0).tolist()
    assert {(s["phase"], s["position"]) for s in samples} == {("record", "+Z up")}
