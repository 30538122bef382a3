"""Re-analysis reads the captures' samples in batches into columns: the same values as one message at a time,
the per-message reader for anything not in the bench's own layout, and memory that does not hold dicts; a log
of either layout (one /imu/sample message per sample before 0.3, one /imu/samples per drain since) alike."""

from __future__ import annotations

import json

import numpy as np
import pytest
from mcap.reader import make_reader

import procedures
from bench.errors import LogError
from bench.log import capture_samples
from bench.log.capture_samples import CAPTURE_PHASE, CaptureReader, CaptureSamples, capture_sample, parse_batch
from bench.log.imu_samples import BatchEncoder
from bench.log.logfile import fast_messages
from bench.log.reanalysis import _read, reanalyze
from fixtures.jig import OperatorScript
from tests.conftest import DATA, emulated_run


@pytest.fixture(scope="module")
def six():
    """A six-position log of adcs-bench 0.2 (one /imu/sample message per sample), with a discarded capture: the
    emulated technician bumped the jig at +X up."""
    return DATA / "logs" / "six_position_emulated_crc.mcap"


@pytest.fixture(scope="module")
def six_batched(tmp_path_factory):
    """A six-position log of today's (one /imu/samples message per drain), with a discarded capture."""
    script = OperatorScript(bump_during_capture={"-Z up"})  # a discarded capture: the samples before it go
    result, _ = emulated_run(tmp_path_factory.mktemp("six"), seed=2, script=script)
    return result.run_dir / "run.mcap"


def _captures(path):
    return [(t, d) for topic, t, d in fast_messages(path, {"/imu/sample"}) if CAPTURE_PHASE in d]


def test_a_batch_in_the_bench_layout_gives_what_the_message_reader_gives(six):
    messages = _captures(six)
    assert len(messages) > 1000
    times, accel, gyro, names, which = parse_batch([d for _, d in messages])
    one = [capture_sample(d, gyro=True) for _, d in messages]
    assert times.tolist() == [s["sample_time"] for s in one]  # the same doubles, bit for bit
    assert accel.dtype == np.int16 and accel.tolist() == [s["accel_counts"] for s in one]
    assert gyro.dtype == np.int16 and gyro.tolist() == [s["gyro_counts"] for s in one]
    assert [names[i] for i in which] == [s["position"] for s in one]


@pytest.mark.parametrize("change", [
    (b'"position":"+Z up"', b'"position":"+Z \\"up"'),  # an escaped quote: the JSON reader decides
    (b'{"sample_time":', b'{"source":"x","sample_time":'),  # another layout
    (b'"accel_counts":[', b'"accel_counts":[40000,'),  # a count out of range: four of them
    (b'"sample_time":1', b'"sample_time":9'),  # a time after 2100
])
def test_a_batch_with_one_message_out_of_layout_is_read_message_by_message(six, change):
    messages = [d for _, d in _captures(six)[:50]]
    messages[17] = messages[17].replace(*change, 1)
    assert parse_batch(messages) is None
    reader = CaptureReader("run.mcap")
    try:
        for n, data in enumerate(messages):
            reader.add(n, data, n + 1)
        reader.finish()
    except LogError as exc:  # what the message reader says of it, naming the message
        with pytest.raises(LogError) as direct:
            capture_sample(messages[17], "run.mcap", 18)
        assert str(exc) == str(direct.value) and "message 18" in str(exc)
        return
    expected = CaptureSamples()
    for n, data in enumerate(messages):
        expected.add(n, capture_sample(data))
    for position in {capture_sample(d)["position"] for d in messages}:
        got, want = reader.samples.at(position), expected.at(position)
        assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


def test_samples_are_put_in_log_time_order_ties_in_file_order():
    samples = CaptureSamples()
    for log_ns, t, position in [(30, 1.8e9 + 3, "a"), (10, 1.8e9 + 1, "b"), (30, 1.8e9 + 4, "a"), (20, 1.8e9 + 2, "a")]:
        samples.add(log_ns, {"sample_time": t, "accel_counts": [int(t) % 7, 0, -1], "position": position,
                             "phase": "capture"})
    samples.add(5, {"sample_time": 1.8e9, "accel_counts": [0, 0, 0], "position": "a", "phase": "settle"})
    ordered = samples.in_sample_order()
    times, accel = ordered.at("a")
    assert times.tolist() == [1.8e9 + 2, 1.8e9 + 3, 1.8e9 + 4] and accel[:, 2].tolist() == [-1, -1, -1]
    assert ordered.at("b")[0].tolist() == [1.8e9 + 1] and len(ordered.at("c")[0]) == 0 and len(ordered) == 4


def test_reanalysis_reads_in_batches_and_holds_columns_not_messages(six, monkeypatch):
    batches = []
    real = capture_samples.parse_batch
    monkeypatch.setattr(capture_samples, "parse_batch", lambda p, phase: batches.append(len(p)) or real(p, phase))
    messages = _read(six, procedures.find)
    samples = messages["/imu/sample"]
    assert isinstance(samples, CaptureSamples) and len(samples) == sum(batches) == len(_captures(six))
    assert max(batches) <= capture_samples.BATCH_MESSAGES
    r = reanalyze(six, procedures.find)
    assert not r.outcome_changed and all(row.identical for row in r.rows)


def test_the_recorded_logs_go_through_either_reader_to_their_measurements():
    for log in sorted((DATA / "logs").glob("six_position*.mcap")):
        r = reanalyze(log, procedures.find)
        assert r.rows and all(row.identical for row in r.rows) and not r.outcome_changed, log.name


def as_drains(messages: list[bytes], size: int = 20) -> list[bytes]:
    """Per-sample messages of one phase and position regrouped as /imu/samples messages of ``size`` samples."""
    samples = [json.loads(d) for d in messages]
    out = []
    for i in range(0, len(samples), size):
        part = samples[i:i + size]
        column = {k: np.array([s[k] for s in part]) for k in part[0] if k not in ("source", "position", "phase")}
        out.append(BatchEncoder().encode("fifo", part[0]["position"], part[0]["phase"],
                                         column["sample_time"].tolist(), column["accel_counts"],
                                         column["gyro_counts"], column["temperature_counts"], column["accel_g"],
                                         column["gyro_dps"], column["temperature_c"]))
    return out


def test_either_layout_gives_the_same_columns(six):
    by_position = {}
    for _, data in _captures(six):
        by_position.setdefault(json.loads(data)["position"], []).append(data)
    per_sample, batched = CaptureReader("old.mcap", gyro=True), CaptureReader("new.mcap", gyro=True)
    number = 0
    for messages in by_position.values():
        per_sample.add_many([0] * len(messages), messages, 1)
        for data in as_drains(messages):
            number += 1
            batched.add_batch(data, number)
    per_sample.finish()
    batched.finish()
    for position in by_position:
        old, new = per_sample.samples.at(position), batched.samples.at(position)
        assert len(old[0]) > 100 and np.array_equal(old[0], new[0]) and np.array_equal(old[1], new[1])


def test_a_batch_of_another_phase_is_skipped_unchecked_and_a_damaged_one_named(six):
    messages = [d for _, d in _captures(six)[:40]]
    reader = CaptureReader("run.mcap")
    reader.add_batch(b'{"phase":"settle","sample_time":"not read"}', 1)  # another phase: its values not read
    assert len(reader.samples) == 0
    with pytest.raises(LogError, match=r"run\.mcap: /imu/samples message 2 is not valid JSON"):
        reader.add_batch(b'{"phase":"capt\xffure"}', 2)  # damaged where the phase is: named, not skipped
    drains = as_drains(messages)
    with pytest.raises(LogError, match=r"run\.mcap: /imu/samples message 7 .*damaged"):
        reader.add_batch(drains[0].replace(b'"temperature_c":[', b'"temperature_c":[1,', 1), 7)


def test_reanalysis_of_today_s_log_reads_its_drains_as_columns(six_batched):
    messages = _read(six_batched, procedures.find)
    samples = messages["/imu/sample"]
    with open(six_batched, "rb") as fh:
        drains = [json.loads(m.data) for _, _, m in make_reader(fh).iter_messages(topics=["/imu/samples"])]
    captured = [d for d in drains if d["phase"] == "capture"]
    assert isinstance(samples, CaptureSamples) and len(samples) == sum(len(d["sample_time"]) for d in captured)
    r = reanalyze(six_batched, procedures.find)
    assert not r.outcome_changed and all(row.identical for row in r.rows)


def test_an_accepted_capture_is_its_counted_samples_from_its_first_and_a_short_log_is_named():
    """accepted_capture (the self-test's and imu-calibration's read-back) against the drains as mcap's own reader
    and json give them: the counted samples from the first one's time on, accel and gyro; more than the log
    holds is a damaged log, named by the event that counted them."""
    path = DATA / "logs" / "self_test_emulated_batched.mcap"
    with open(path, "rb") as fh:
        drains = [json.loads(m.data) for _, _, m in make_reader(fh).iter_messages(topics=["/imu/samples"])]
    mine = [d for d in drains if d["phase"] == "self_test_on"]
    times = [t for d in mine for t in d["sample_time"]]
    accel = [xyz for d in mine for xyz in zip(*(d["accel_counts"][a] for a in "xyz"), strict=True)]
    gyro = [xyz for d in mine for xyz in zip(*(d["gyro_counts"][a] for a in "xyz"), strict=True)]
    assert len(times) > 40
    got_accel, got_gyro = capture_samples.accepted_capture(path, "self_test_on", times[7], 30, "the event")
    assert got_accel.tolist() == [list(v) for v in accel[7:37]] and got_gyro.tolist() == [list(v) for v in gyro[7:37]]
    with pytest.raises(LogError, match=rf"the event counts {len(times)} samples from .* but the log holds "
                                       rf"{len(times) - 7} from there: the log is damaged"):
        capture_samples.accepted_capture(path, "self_test_on", times[7], len(times), "the event")
