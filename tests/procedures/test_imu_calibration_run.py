"""`bench run imu-calibration` end to end on the emulated bench (--auto: the emulated hands hold the unit still
in 24 new orientations after the initial hold): it recovers the profile's accelerometer and gyro errors, the
accelerometer agrees with a six-position calibration of the same unit within their stated uncertainties (issue
15, Procedures item 2), each refusal is one sentence, and the run replays and re-analyses to its measurements.

The truth is the profile's: raw = S · (diag(1 + scale_error) · misalignment · x + offset) for both sensors
(fixtures/profiles/README.md), x the specific force (g) or the rate (°/s) in the body frame.
"""

import json
import re

import numpy as np
import pytest
from scipy.linalg import polar

import procedures
from bench.analysis.multi_position import AccelCalibration
from bench.cli import main
from bench.errors import LogError
from bench.log.reanalysis import reanalyze
from bench.log.replay import compare_with_recording, replay_setup
from bench.run.operator import AutoOperator
from bench.run.records import Outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import PROFILES_DIR
from fixtures.profile import load_profile
from procedures.imu_calibration.descriptor import ImuCalibrationOptions
from procedures.six_position.descriptor import SixPositionOptions

PROFILE = PROFILES_DIR / "imu_errors.toml"
ACCEL_LSB_PER_G, GYRO_LSB_PER_DPS = 16384.0, 131.0
OFFSET_TOLERANCE_MG = 0.5  # ten times the fit's stated 1σ (about 0.05 mg from 25 four-second holds)
SCALE_TOLERANCE = 1e-3  # the issue's target for the gyro's scale factors: 0.1 %
READING_S = 20.0  # how long the slow technician reads each prompt
GYRO_BIAS_TOLERANCE_DPS = 0.01  # the mean of some 20 000 still samples of 0.1 °/s noise each, and the Earth's rate


def run(out, how="careful", profile=PROFILE, seed=3, **options):
    setup, _ = emulated_setup(procedures.get("imu-calibration"), load_profile(profile), out, seed=seed,
                              options=ImuCalibrationOptions(emulate_hands=how, **options))
    return execute(setup)


def values(result):
    return {m.name: m.value for m in result.record.measurements}


@pytest.fixture(scope="module")
def good_run(tmp_path_factory):
    return run(tmp_path_factory.mktemp("good"))


@pytest.fixture(scope="module")
def truth():
    return load_profile(PROFILE).imu


def test_a_careful_technician_passes_with_twenty_five_orientations(good_run):
    assert good_run.outcome is Outcome.PASS, good_run.result.get("error")
    assert values(good_run)["imu.orientations"] == 25  # the initial hold and the 24 asked for
    assert good_run.result["data"]["orientations_done"] == [str(n) for n in range(1, 25)]


def test_the_accelerometer_offsets_and_response_are_the_profiles(good_run, truth):
    v = values(good_run)
    offset_mg = truth.accel.offset * 1000.0
    assert [v[f"accel.zero_g_offset.{a}"] for a in "xyz"] == pytest.approx(offset_mg, abs=OFFSET_TOLERANCE_MG)
    # the fit's frame is the one nearest the sensor's axes: its response is the truth's symmetric polar factor
    measured = np.linalg.inv(np.array(good_run.result["data"]["accel"]["matrix"])) / ACCEL_LSB_PER_G
    assert measured == pytest.approx(polar(truth.accel.gain, side="left")[1], abs=2e-4)
    assert [v[f"accel.sensitivity_error.{a}"] for a in "xyz"] == pytest.approx(truth.accel.scale_error * 100,
                                                                               abs=0.05)


def test_the_gyro_bias_scale_factors_and_misalignment_are_the_profiles(good_run, truth):
    data = good_run.result["data"]
    v = values(good_run)
    assert [v[f"gyro.zero_rate_offset.{a}"] for a in "xyz"] == pytest.approx(truth.gyro.offset,
                                                                             abs=GYRO_BIAS_TOLERANCE_DPS)
    # calibrated gyro = Q · ω_body, with Q the rotation the calibrated accelerometer applies to the body frame
    q = np.array(data["accel"]["matrix"]) @ (ACCEL_LSB_PER_G * truth.accel.gain)
    rotation = polar(q)[0]
    assert q == pytest.approx(rotation, abs=2e-4)  # the accelerometer's calibrated frame is a rotation of the body's
    carried = np.array(data["gyro"]["matrix"]) @ (GYRO_LSB_PER_DPS * truth.gyro.gain)
    assert carried == pytest.approx(rotation, abs=SCALE_TOLERANCE)
    assert [v[f"gyro.sensitivity_error.{a}"] for a in "xyz"] == pytest.approx(truth.gyro.scale_error * 100,
                                                                              abs=SCALE_TOLERANCE * 100)


def test_the_calibration_file_has_the_issues_accel_and_gyro_sections(good_run):
    document = json.loads((good_run.run_dir / "calibration.json").read_text())
    for key in ("accel", "gyro"):
        section = document[key]
        assert np.array(section["matrix"]).shape == (3, 3) and len(section["offset"]) == 3
        assert section["provenance"]["procedure"] == "imu-calibration"
        assert section["provenance"]["temperature_c"] == pytest.approx(24.0, abs=1.0)  # the profile's die
    raw = np.array([120, -340, 16100])  # calibrated_dps = matrix · raw + offset (issue 15 Formats)
    gyro = document["gyro"]
    assert np.array(gyro["matrix"]) @ raw + gyro["offset"] == pytest.approx(
        good_run.result["data"]["gyro"]["matrix"] @ raw + np.array(good_run.result["data"]["gyro"]["offset"]))


def test_the_accelerometer_agrees_with_a_six_position_run_within_their_uncertainties(good_run, tmp_path):
    setup, _ = emulated_setup(procedures.get("six-position"), load_profile(PROFILE), tmp_path, seed=3,
                              options=SixPositionOptions())
    six = execute(setup)
    assert six.outcome is Outcome.PASS, six.result.get("error")
    jig = six.result["data"]["calibration"]
    a = good_run.result["data"]["accel"]
    mine = AccelCalibration(np.array(a["matrix"]), np.array(a["offset"]), np.array(a["matrix_std_error"]),
                            np.array(a["offset_std_error"]), a["residual_rms_g"], a["orientations"])
    turned = mine.in_frame_of(np.array(jig["matrix"]))  # into the jig's frame: |a| = 1 g cannot see a rotation
    # both state honest 1σ: six-position from each capture's own autocorrelation (its samples are correlated
    # behind the DLPF), imu-calibration from the scatter of its orientations' means, independent
    matrix_sigma = np.hypot(turned.matrix_std_error, np.array(jig["matrix_std_error"]))
    offset_sigma = np.hypot(turned.offset_std_error, np.array(jig["offset_std_error"]))
    assert np.all(np.abs(turned.matrix - np.array(jig["matrix"])) <= 3 * matrix_sigma)
    assert np.all(np.abs(turned.offset - np.array(jig["offset"])) <= 3 * offset_sigma)


@pytest.mark.parametrize("how, sentence", [
    ("alike", r"^The 25 still orientations are too alike \(2 differ by 15° or more, at least 12 must\): tip the "
              r"unit onto other faces and corners\.$"),
    ("few", r"^Only 6 still orientations were found and at least 12 are needed: hold the unit still in 6 more\.$"),
    ("restless", r"^The unit never stood still for 2 s within 30 s of turning it to orientation 1: hold it still "
                 r"in each orientation until the bench says it is held\.$"),
])
def test_each_refusal_is_one_sentence_and_the_log_is_finished(tmp_path, how, sentence):
    result = run(tmp_path, how)
    assert result.outcome is Outcome.ERROR
    assert re.match(sentence, result.result["error"]), result.result["error"]
    assert not (result.run_dir / "traceback.txt").exists()
    assert not (result.run_dir / "calibration.json").exists()
    with pytest.raises(LogError, match="ended ERROR before its analysis"):  # the log reads back to its end
        reanalyze(result.run_dir / "run.mcap", procedures.find)


def test_an_orientation_too_close_to_an_old_one_is_warned_of_as_it_is_held(tmp_path):
    result = run(tmp_path, "alike")
    close = [w for w in result.record.warnings if "it counts as the same" in w]
    assert len(close) == 23  # 70° one way then back, over and over: only the first turn reaches a new one
    assert re.match(r"^Orientation 2 is \d+° from one held before \(less than 15°\): it counts as the same; "
                    r"turn the unit further next time\.$", close[0])
    assert "too alike" in result.result["error"]


def test_the_run_replays_and_reanalyses_to_its_measurements(good_run, tmp_path):
    log = good_run.run_dir / "run.mcap"
    again = reanalyze(log, procedures.find)
    assert len(again.rows) == len(good_run.record.measurements) and all(row.identical for row in again.rows)
    setup, recording = replay_setup(log, procedures.get("imu-calibration"), tmp_path)
    replayed = execute(setup)
    assert replayed.outcome is Outcome.PASS
    assert compare_with_recording(replayed.result, recording) == []


class SlowTechnician(AutoOperator):
    """Answers every prompt after reading it for a while (on the bench's clock): the FIFO's 180 ms would have
    overflowed a hundred times over."""

    clock = None

    def ask(self, prompt):
        self.clock.sleep(READING_S)
        return super().ask(prompt)


def test_a_technician_slow_to_answer_loses_no_sample(tmp_path):
    operator = SlowTechnician()
    setup, bench = emulated_setup(procedures.get("imu-calibration"), load_profile(PROFILE), tmp_path, seed=4,
                                  operator=operator, options=ImuCalibrationOptions(orientations=12))
    operator.clock = bench.clock
    result = execute(setup)
    assert result.outcome is Outcome.PASS, result.result.get("error")
    assert not [w for w in result.record.warnings if "overflow" in w.lower()]
    assert values(result)["imu.orientations"] == 13


def test_a_given_calibration_is_carried_and_its_old_accel_replaced(tmp_path):
    given = tmp_path / "given.json"
    given.write_text(json.dumps({"accel": {"matrix": np.eye(3).tolist(), "offset": [0.0, 0.0, 0.0]},
                                 "noise": {"stale": True}, "dut": {"serial": "EMU-0015"},
                                 "procedure": "six-position", "created": "2026-01-01T00:00:00.000Z"}))
    result = run(tmp_path / "runs", orientations=12, calibration=(given,))
    assert result.outcome is Outcome.PASS, result.result.get("error")
    document = json.loads((result.run_dir / "calibration.json").read_text())
    assert document["noise"]["stale"] is True  # carried unchanged
    assert document["accel"]["matrix"] == result.result["data"]["accel"]["matrix"]  # this run's, not the file's
    assert document["accel"]["provenance"]["procedure"] == "imu-calibration"


def test_too_few_orientations_asked_for_is_a_usage_error(tmp_path, capsys):
    assert main(["run", "imu-calibration", "--emulate", "--auto", "--out", str(tmp_path), "--orientations",
                 "11"]) == 2
    assert "--orientations must be from 12 to 100, not 11" in capsys.readouterr().err
