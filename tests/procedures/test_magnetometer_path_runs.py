"""bench record and the attitude check with the magnetometer reached through the MPU-9250's I2C master: its
samples come from the IMU's FIFO frames (no separate polling), the log says the path, and the runs replay."""

import base64
import json
import os
from dataclasses import replace

import numpy as np
import pytest
from mcap.reader import make_reader

import procedures
from bench.cli.app import main
from bench.log.replay import compare_with_recording, replay_setup
from bench.run.records import Outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup
from drivers import ak8963_registers as ak_regs
from drivers import mpu9250_registers as regs
from fixtures import DEFAULT_PROFILE
from fixtures.profile import load_profile
from procedures.attitude_check.descriptor import AttitudeCheckOptions
from procedures.record.descriptor import RecordOptions
from tests.logged import messages

MASTER = replace(load_profile(DEFAULT_PROFILE), magnetometer_path="i2c-master")


def run_metadata(path):
    with open(path, "rb") as fh:
        return next(m.metadata for m in make_reader(fh).iter_metadata() if m.name == "run")


def events(path, name):
    return [e for e in messages(path, "/procedure/event") if e["event"] == name]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    setup, bench = emulated_setup(procedures.get("record"), MASTER, tmp_path_factory.mktemp("rec"), seed=2,
                                  options=RecordOptions(duration_s=2.0, rate_hz=1000.0))
    return execute(setup), bench


def test_record_through_the_master_takes_the_field_from_the_fifo_frames(recorded):
    result, bench = recorded
    assert result.outcome is Outcome.PASS
    log = result.run_dir / "run.mcap"
    samples = messages(log, "/mag/sample")
    assert len(samples) == pytest.approx(100 * 2.0, abs=3)  # the AK8963's 100 Hz, none lost, none twice
    assert {s["source"] for s in samples} == {"fifo"}
    frame_times = {round(s["sample_time"], 9) for s in messages(log, "/imu/sample")}
    assert all(round(s["sample_time"], 9) in frame_times for s in samples)  # each at its frame's sample time
    assert np.diff([s["sample_time"] for s in samples]) == pytest.approx(0.01, abs=0.0011)
    m = MASTER.magnetometer
    for s in samples[::20]:
        truth = m.soft_iron @ bench.world.field_body_uT(s["sample_time"]) + m.hard_iron_uT
        assert s["field_uT"] == pytest.approx(truth, abs=5 * m.noise_uT + 0.2)
    assert result.record.data["counts"]["mag"] == len(samples)


def test_record_through_the_master_never_polls_the_magnetometer(recorded):
    result, _ = recorded
    transactions = messages(result.run_dir / "run.mcap", "/bus/transaction")
    assert ak_regs.ADDRESS not in {t["address"] for t in transactions}  # nothing on the host bus at 0x0C
    capture = next(e["time"] for e in events(result.run_dir / "run.mcap", "step_started") if e["step"] == "capture")
    ext_sens = regs.EXT_SENS_DATA_START
    polled = [t for t in transactions if t["time"] > capture and t["address"] == 0x68 and t["read_length"]
              and base64.b64decode(t["write"])[:1] == bytes([ext_sens])]
    assert polled == []  # the field came in the FIFO's frames, not from EXT_SENS_DATA read on its own


def test_the_log_says_the_path_in_the_wiring_and_the_magnetometer_event(recorded):
    result, _ = recorded
    log = result.run_dir / "run.mcap"
    assert json.loads(run_metadata(log)["wiring"])["magnetometer_path"] == "i2c-master"
    (event,) = events(log, "magnetometer")
    assert event["fields"]["path"] == "i2c-master" and "through the MPU-9250's I2C master" in event["message"]


def test_a_record_through_the_master_replays_through_the_drivers(recorded, tmp_path):
    result, _ = recorded
    setup, recording = replay_setup(result.run_dir / "run.mcap", procedures.get("record"), tmp_path)
    assert setup.procedure.magnetometer_path == "i2c-master"
    replayed = execute(setup)
    assert replayed.outcome is Outcome.PASS and compare_with_recording(replayed.result, recording) == []
    assert replayed.record.data["counts"] == result.record.data["counts"]


def test_a_bypass_record_says_bypass_and_polls(tmp_path):
    setup, _ = emulated_setup(procedures.get("record"), load_profile(DEFAULT_PROFILE), tmp_path, seed=2,
                              options=RecordOptions(duration_s=0.5, rate_hz=1000.0))
    result = execute(setup)
    log = result.run_dir / "run.mcap"
    assert json.loads(run_metadata(log)["wiring"])["magnetometer_path"] == "bypass"
    assert events(log, "magnetometer")[0]["fields"]["path"] == "bypass"
    samples = messages(log, "/mag/sample")
    assert len(samples) == pytest.approx(50, abs=2) and {s["source"] for s in samples} == {"poll"}


def test_bench_record_with_a_profile_saying_i2c_master(tmp_path, capsys):
    profile = tmp_path / "master.toml"
    text = open(DEFAULT_PROFILE).read()
    profile.write_text(text.replace("[unit]\n", '[unit]\nmagnetometer_path = "i2c-master"\n', 1))
    os.chdir(tmp_path)
    assert main(["record", "--duration", "1", "--emulate", "--profile", str(profile), "--auto", "--quiet",
                 "--out", "runs"]) == 0
    (folder,) = (tmp_path / "runs").iterdir()
    assert json.loads(run_metadata(folder / "run.mcap")["wiring"])["magnetometer_path"] == "i2c-master"
    assert len(messages(folder / "run.mcap", "/mag/sample")) == pytest.approx(100, abs=2)


def test_a_bad_magnetometer_path_is_refused_in_one_sentence(tmp_path, capsys):
    profile = tmp_path / "bad.toml"
    profile.write_text('[unit]\nmagnetometer_path = "master"\n')
    os.chdir(tmp_path)
    assert main(["record", "--duration", "1", "--emulate", "--profile", str(profile), "--auto"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "key 'unit.magnetometer_path' must be \"bypass\" or \"i2c-master\"" in err and "'master'" in err


def magnetometer_calibration(path, profile=MASTER):
    m = profile.magnetometer
    path.write_text(json.dumps({"magnetometer": {"hard_iron_uT": m.hard_iron_uT.tolist(),
                                                 "soft_iron": m.soft_iron.tolist()}}))
    return path


def attitude_run(out, profile=MASTER, calibration=()):
    options = AttitudeCheckOptions(calibration=tuple(calibration))
    setup, bench = emulated_setup(procedures.get("attitude-check"), profile, out, seed=3, options=options)
    return setup, bench


@pytest.fixture(scope="module")
def attitude(tmp_path_factory):
    folder = tmp_path_factory.mktemp("att")
    setup, _ = attitude_run(folder / "runs", calibration=[magnetometer_calibration(folder / "mag.json")])
    return execute(setup)


def test_the_attitude_check_passes_through_the_master_with_the_field_from_the_fifo(attitude):
    assert attitude.outcome is Outcome.PASS
    log = attitude.run_dir / "run.mcap"
    assert max(p["field_error_deg"] for p in attitude.record.data["poses"]) < 0.5
    samples = messages(log, "/mag/sample")
    assert {s["source"] for s in samples} == {"fifo"} and len(samples) >= 20 * len(attitude.record.data["poses"])
    (setup_event,) = events(log, "attitude_setup")
    assert setup_event["fields"]["magnetometer_path"] == "i2c-master"
    assert {t["address"] for t in messages(log, "/bus/transaction")} >= {0x68} and \
        ak_regs.ADDRESS not in {t["address"] for t in messages(log, "/bus/transaction")}


def test_an_attitude_check_through_the_master_replays_and_reanalyses_identically(attitude, tmp_path):
    from bench.log.reanalysis import reanalyze

    setup, recording = replay_setup(attitude.run_dir / "run.mcap", procedures.get("attitude-check"), tmp_path)
    replayed = execute(setup)
    assert replayed.outcome is Outcome.PASS and compare_with_recording(replayed.result, recording) == []
    again = reanalyze(attitude.run_dir / "run.mcap", procedures.find)
    assert not again.outcome_changed and all(row.identical for row in again.rows)


def test_no_ak8963_behind_the_master_ends_the_attitude_check_in_one_sentence(tmp_path):
    setup, bench = attitude_run(tmp_path)
    del bench.imu.master.devices[ak_regs.ADDRESS]  # the unit's magnetometer does not answer on its auxiliary bus
    result = execute(setup)
    assert result.outcome is Outcome.ERROR
    error = result.result["error"]
    assert "\n" not in error and "the AK8963 magnetometer did not answer through the MPU-9250's I2C master" in error
    assert "I2C_SLV4_NACK" in error and "the attitude check needs it" in error
