"""`bench record --calibration`: the unit's calibration applied live, the calibrated samples logged beside the raw
ones, reproduced by a replay and from the log alone (issue 14 item 3, issue 15's "One calibration per unit")."""

import hashlib
import json
import os
from collections import defaultdict
from dataclasses import replace

import numpy as np
import pytest
from mcap.reader import make_reader

import procedures
from bench.cli.app import main
from bench.log.replay import read_recording, replay_setup
from bench.run.records import Outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import DEFAULT_PROFILE
from fixtures.profile import load_profile
from procedures.record.descriptor import RecordOptions
from procedures.record.live_calibration import recalibrated
from tests.logged import drain_samples

RECORD = procedures.get("record")
ACCEL_M = np.eye(3) / 16384 * 1.02 + np.array([[0, 1e-6, 0], [0, 0, 0], [-2e-6, 0, 0]])
GYRO_M = np.eye(3) / 131 * 0.99
MAG_M = np.array([[1.1, 0.05, 0.0], [0.0, 0.95, 0.0], [0.02, 0.0, 1.0]])
SECTIONS = {
    "accel": {"matrix": ACCEL_M.tolist(), "offset": [0.01, -0.02, 0.005],
              "provenance": {"procedure": "six-position", "temperature_c": 20.0}},
    "gyro": {"matrix": GYRO_M.tolist(), "offset": [0.3, -0.1, 0.2]},
    "magnetometer": {"matrix": MAG_M.tolist(), "hard_iron_uT": [5.0, -3.0, 8.0]},
    "temperature": {"reference_c": 25.0, "gyro_bias_dps": [[0.1, 0.02, 0, 0], [0, -0.01, 1e-4, 0], [0.2, 0, 0, 0]],
                    "accel_offset_mg_per_c": [1.0, -0.5, 0.8], "mag_offset_uT_per_c": [0.1, 0.05, -0.2]},
}


def write_calibration(tmp_path, sections, name="calibration.json"):
    path = tmp_path / name
    path.write_text(json.dumps({**sections, "dut": {"serial": "EMU-0001"}}))
    return path


def record(out, calibration=(), duration_s=1.0, profile=None):
    setup, _ = emulated_setup(RECORD, profile or load_profile(DEFAULT_PROFILE), out, seed=3,
                              options=RecordOptions(duration_s=duration_s, calibration=tuple(calibration)))
    return execute(setup)


def logged(run_dir):
    """Every topic's messages, decoded; the events as a replay reads them (checked against the log specs)."""
    messages = defaultdict(list)
    with open(run_dir / "run.mcap", "rb") as fh:
        for _, channel, message in make_reader(fh).iter_messages(log_time_order=False):
            messages[channel.topic].append(json.loads(message.data))
    messages["/procedure/event"] = read_recording(run_dir / "run.mcap", RECORD).messages["/procedure/event"]
    messages["/imu/sample"] = [s for batch in messages["/imu/samples"] for s in drain_samples(batch)]
    return messages


@pytest.fixture(scope="module")
def calibrated_run(tmp_path_factory):
    base = tmp_path_factory.mktemp("livecal")
    path = write_calibration(base, SECTIONS)
    result = record(base / "runs", [path])
    return path, result


def test_every_sample_is_logged_raw_and_calibrated_by_the_stated_formulas(calibrated_run):
    path, result = calibrated_run
    assert result.outcome is Outcome.PASS
    messages = logged(result.run_dir)
    raw = [m for m in messages["/imu/sample"] if m["phase"] == "record"]
    cal = messages["/imu/calibrated"]
    assert len(cal) == len(raw) > 900 and [m["sample_time"] for m in cal] == [m["sample_time"] for m in raw]
    t = SECTIONS["temperature"]
    for m, c in zip(raw[::97], cal[::97], strict=True):  # issue 15's formulas with issue 14's terms, written out
        dt, since_cal = m["temperature_c"] - 25.0, m["temperature_c"] - 20.0
        drift_counts = np.array(t["accel_offset_mg_per_c"]) / 1000 * since_cal * 16384
        expected_g = ACCEL_M @ (np.array(m["accel_counts"]) - drift_counts) + SECTIONS["accel"]["offset"]
        assert np.allclose(c["accel_g"], expected_g, rtol=0, atol=1e-12)
        bias_change = np.array([sum(ck * (dt ** k - 0.0 ** k) for k, ck in enumerate(row))
                                for row in t["gyro_bias_dps"]])  # the gyro section holds at 25 °C (it says nothing)
        expected_dps = GYRO_M @ (np.array(m["gyro_counts"]) - 131 * bias_change) + SECTIONS["gyro"]["offset"]
        assert np.allclose(c["gyro_dps"], expected_dps, rtol=0, atol=1e-10)
        assert c["temperature_c"] == m["temperature_c"]
    mags = [m for m in messages["/mag/sample"] if not m["overflow"]]
    mag_cal = messages["/mag/calibrated"]
    assert len(mag_cal) == len(mags) > 90
    for m, c in zip(mags[::13], mag_cal[::13], strict=True):
        drift = np.array(t["mag_offset_uT_per_c"]) * (c["temperature_c"] - 25.0)
        expected = MAG_M @ (np.array(m["field_uT"]) - SECTIONS["magnetometer"]["hard_iron_uT"] - drift)
        assert c["sample_time"] == m["sample_time"] and np.allclose(c["field_uT"], expected, rtol=0, atol=1e-10)
    # the calibrated field is calibrated: not the raw field
    assert not np.allclose(mag_cal[0]["field_uT"], mags[0]["field_uT"], atol=1.0)
    event = next(e for e in messages["/procedure/event"] if e["event"] == "unit_calibration")
    assert event["fields"]["files"] == [{"path": str(path), "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}]
    assert set(event["fields"]["sources"]) == set(SECTIONS)


def test_the_log_alone_gives_both_calibrated_topics_again(calibrated_run):
    _, result = calibrated_run
    messages = logged(result.run_dir)
    again = recalibrated(messages)
    assert np.array_equal(again["imu_accel_g"], [m["accel_g"] for m in messages["/imu/calibrated"]])
    assert np.array_equal(again["imu_gyro_dps"], [m["gyro_dps"] for m in messages["/imu/calibrated"]])
    assert np.array_equal(again["mag_field_uT"], [m["field_uT"] for m in messages["/mag/calibrated"]])
    assert np.array_equal(again["mag_temperature_c"], [m["temperature_c"] for m in messages["/mag/calibrated"]])


def test_a_replay_reproduces_raw_and_calibrated_samples_without_the_files(calibrated_run, tmp_path):
    path, result = calibrated_run
    original = logged(result.run_dir)
    moved = tmp_path / "gone.json"
    os.replace(path, moved)  # the replay applies what the log holds, not the file
    try:
        setup, _ = replay_setup(result.run_dir / "run.mcap", RECORD, tmp_path / "replays")
        replayed = execute(setup)
    finally:
        os.replace(moved, path)
    assert replayed.outcome is Outcome.PASS
    again = logged(replayed.run_dir)
    for topic in ("/imu/sample", "/mag/sample", "/imu/calibrated", "/mag/calibrated"):
        assert again[topic] == original[topic] and original[topic], topic


def test_through_the_i2c_master_each_field_is_corrected_at_its_own_frame_s_temperature(tmp_path):
    """The magnetometer's samples come in the IMU's FIFO frames: the die temperature of each is its frame's."""
    master = replace(load_profile(DEFAULT_PROFILE), magnetometer_path="i2c-master")
    path = write_calibration(tmp_path, SECTIONS)
    result = record(tmp_path / "runs", [path], duration_s=0.5, profile=master)
    assert result.outcome is Outcome.PASS
    messages = logged(result.run_dir)
    die_at = {m["sample_time"]: m["temperature_c"] for m in messages["/imu/sample"]}
    mags = messages["/mag/calibrated"]
    assert len(mags) > 40 and all(m["temperature_c"] == die_at[m["sample_time"]] for m in mags)
    assert np.array_equal(recalibrated(messages)["mag_field_uT"], [m["field_uT"] for m in mags])


def test_without_calibration_nothing_calibrated_is_logged(tmp_path):
    messages = logged(record(tmp_path, duration_s=0.3).run_dir)
    assert messages["/imu/sample"] and not messages.get("/imu/calibrated") and not messages.get("/mag/calibrated")
    assert recalibrated(messages) is None


def test_sections_absent_are_left_raw(tmp_path):
    """A magnetometer calibration alone: the IMU's calibrated values are its nominal scale, as logged raw."""
    path = write_calibration(tmp_path, {"magnetometer": SECTIONS["magnetometer"]})
    messages = logged(record(tmp_path / "runs", [path], duration_s=0.3).run_dir)
    raw = [m for m in messages["/imu/sample"] if m["phase"] == "record"]
    assert [c["accel_g"] for c in messages["/imu/calibrated"]] == [m["accel_g"] for m in raw]
    assert [c["gyro_dps"] for c in messages["/imu/calibrated"]] == [m["gyro_dps"] for m in raw]


def test_the_command_line_refuses_a_file_with_nothing_to_apply(tmp_path, capsys):
    faces = tmp_path / "faces.json"
    faces.write_text(json.dumps({"faces": {"+X": {"responsivity": 1.0}}}))
    gyro = write_calibration(tmp_path, {"gyro": SECTIONS["gyro"]}, "gyro.json")
    os.chdir(tmp_path)
    assert main(["record", "--duration", "0.2", "--emulate", "--calibration", str(faces)]) == 2
    err = capsys.readouterr().err
    assert "hold none of the sections bench record applies" in err and "Traceback" not in err
    assert main(["record", "--duration", "0.2", "--emulate", "--calibration", str(gyro), "--calibration",
                 str(gyro)]) == 2
    assert "hold a \"gyro\" calibration: give only one" in capsys.readouterr().err
    assert main(["record", "--duration", "0.2", "--emulate", "--auto", "--quiet", "--calibration", str(gyro)]) == 0


@pytest.mark.parametrize("key, value, words", [
    (("accel", "matrix"), [[1.0, 0.0, 0.0]], "accel.matrix"),
    (("magnetometer", "soft_iron"), [[0.0] * 3] * 3, "an invertible 3×3 matrix"),
    (("temperature", "gyro_bias_dps"), [[0.0] * 4] * 2, "gyro_bias_dps"),
])
def test_a_hostile_calibration_in_the_log_stops_the_replay_in_one_sentence(calibrated_run, tmp_path, capsys,
                                                                           key, value, words):
    from tests.bench.hostile_logs import json_change, rewrite

    _, result = calibrated_run
    events = logged(result.run_dir)["/procedure/event"]
    index = next(i for i, e in enumerate(events) if e["event"] == "unit_calibration")
    log = rewrite(result.run_dir / "run.mcap", tmp_path / "a.mcap", topic="/procedure/event", index=index,
                  change=json_change(("fields", "correction", *key), value))
    for name, target in (("run", "b.mcap"), ("result", "run.mcap")):  # as a bench before the sealed metadata wrote
        log = rewrite(log, tmp_path / target, metadata=name,
                      change_metadata=lambda meta: {k: v for k, v in meta.items() if k != "crc32"})
    assert main(["run", "--replay", str(log), "--out", str(tmp_path / "out")]) == 3
    err = capsys.readouterr().err
    assert words in err and "unit_calibration" in err and "Traceback" not in err
