"""`bench run mag-calibration` end to end on the emulated bench (issue 15, procedure 1): the emulated hands tumble
a unit with a strong soft iron (a rotation times a symmetric matrix) and a perfect accelerometer, and the run
recovers the truth; a capture too short to cover the sphere is refused in one sentence; the run replays and
re-analyses to its measurements; its calibration.json has the issue's "magnetometer" section.

The truth is the profile's model (fixtures/profiles/README.md): m = soft_iron · B_body + hard_iron_uT + noise,
on the accelerometer's axes; so the issue's format calibrated_uT = matrix · (m − hard_iron_uT) is B_body
exactly when matrix = soft_iron⁻¹ (the fit scales to the surveyed field, the profile's lab field here).
"""

import json
from dataclasses import replace

import numpy as np
import pytest

import procedures
from bench.analysis import sphere_coverage
from bench.cli import main
from bench.errors import EXIT_ERROR
from bench.log.reanalysis import reanalyze
from bench.log.replay import compare_with_recording, replay_setup
from bench.run.records import Outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import PROFILES_DIR
from fixtures.profile import load_profile
from procedures.mag_calibration import descriptor
from procedures.mag_calibration.descriptor import MagCalibrationOptions

STRONG = PROFILES_DIR / "strong_soft_iron.toml"
TRUE_MISALIGNMENT_DEG = float(np.degrees(np.linalg.norm(np.radians([1.5, -2.0, 2.5]))))  # the profile's rotation


def run(out, profile=STRONG, seed=3, **options):
    if not hasattr(profile, "imu"):
        profile = load_profile(profile)
    setup, _ = emulated_setup(procedures.get("mag-calibration"), profile, out, seed=seed,
                              options=MagCalibrationOptions(**options))
    return execute(setup)


def values(result):
    return {m.name: m.value for m in result.record.measurements}


@pytest.fixture(scope="module")
def good_run(tmp_path_factory):
    return run(tmp_path_factory.mktemp("good"))


def test_the_tumble_recovers_the_hard_and_soft_iron_and_the_misalignment(good_run):
    assert good_run.outcome is Outcome.PASS, good_run.result.get("error")
    profile = load_profile(STRONG)
    truth_soft = np.asarray(profile.magnetometer.soft_iron, dtype=float)
    section = json.loads((good_run.run_dir / "calibration.json").read_text())["magnetometer"]
    matrix = np.array(section["matrix"])
    # within 0.3 µT of each hard-iron component (the noise is 0.3 µT per sample, over ~10 000 samples)
    np.testing.assert_allclose(section["hard_iron_uT"], profile.magnetometer.hard_iron_uT, atol=0.3)
    # the correction undoes the soft iron to 0.5 % per element (0.3° of direction)
    np.testing.assert_allclose(matrix @ truth_soft, np.eye(3), atol=0.005)
    v = values(good_run)
    assert v["mag.misalignment_deg"] == pytest.approx(TRUE_MISALIGNMENT_DEG, abs=0.2)
    assert v["mag.magnitude_scatter_uT"] < 1.5 * profile.magnetometer.noise_uT  # the issue's target
    assert v["mag.sphere_fit_magnitude_scatter_uT"] > 3 * v["mag.magnitude_scatter_uT"]  # hard iron only: worse
    assert v["mag.coverage_fraction"] >= 0.9  # the default --coverage ends the capture


def test_the_section_has_the_issues_keys_and_provenance(good_run):
    section = json.loads((good_run.run_dir / "calibration.json").read_text())["magnetometer"]
    assert {"matrix", "hard_iron_uT", "provenance"} <= set(section)
    provenance = section["provenance"]
    assert provenance["procedure"] == "mag-calibration"
    assert provenance["temperature_c"] == pytest.approx(24.0, abs=0.5)  # the profile's die temperature


def test_the_run_replays_and_reanalyses_to_its_measurements(good_run, tmp_path):
    log = good_run.run_dir / "run.mcap"
    setup, recording = replay_setup(log, procedures.get("mag-calibration"), tmp_path)
    replayed = execute(setup)
    assert replayed.outcome is Outcome.PASS
    assert compare_with_recording(replayed.result, recording) == []
    again = reanalyze(log, procedures.find)
    assert len(again.rows) == 9 and all(row.identical for row in again.rows)


def test_a_capture_too_short_to_cover_the_sphere_is_refused_in_one_sentence(tmp_path, capsys):
    code = main(["run", "mag-calibration", "--emulate", "--auto", "--timeout", "12", "--out", str(tmp_path)])
    out = capsys.readouterr()
    text = " ".join((out.out + out.err).split())
    assert code == EXIT_ERROR
    assert ("ERROR: the magnetometer cannot be calibrated from this capture: the capture visited" in text
            and "cells of field directions" in text and "turn the unit through more orientations" in text)
    assert "Traceback" not in text
    result = json.loads(next(tmp_path.rglob("result.json")).read_text())
    assert result["outcome"] == "ERROR"


def test_a_coverage_below_the_fits_floor_is_a_usage_error(tmp_path, capsys):
    assert main(["run", "mag-calibration", "--emulate", "--auto", "--coverage", "0.5", "--out", str(tmp_path)]) == 2


def test_samples_saturated_near_a_magnet_are_logged_flagged_and_left_out_of_the_fit(tmp_path):
    """AK8963 datasheet MS1356-E-02: §8.3.4 gives each axis's range as −4912..4912 µT, and §8.3.5 (ST2) sets
    HOFL, "magnetic sensor overflow", when the sensor overflows, the measurement data then not correct (the
    emulated chip sets it past ±4912 µT on an axis, fixtures/profiles/README.md). A magnet held near the unit for
    3 s of the capture: those samples are logged with overflow set, and none of them reaches the fit."""
    setup, bench = emulated_setup(procedures.get("mag-calibration"), load_profile(STRONG), tmp_path, seed=3,
                                  options=MagCalibrationOptions())
    world, start = bench.world, bench.clock.now()
    field = world.field_body_uT
    world.field_body_uT = lambda t: field(t) * (200.0 if 30.0 <= t - start < 33.0 else 1.0)  # ~10 000 µT
    result = execute(setup)
    assert result.outcome is Outcome.PASS, result.result.get("error")
    capture = result.result["data"]["capture"]
    assert 250 <= capture["overflowed_samples"] <= 320  # 3 s at 100 Hz, give or take the edges' polls
    assert values(result)["mag.magnitude_scatter_uT"] < 1.0  # none of them reached the fit
    assert sum(result.result["data"]["fit"]["cell_counts"]) == capture["field_samples"]
    # one warning, counted, however many samples overflowed: repeated, they made the log unreadable
    overflow = [w for w in result.result["warnings"] if "overflowed (HOFL)" in w]
    assert overflow == [f"A magnetometer sample overflowed (HOFL) and was left out. "
                        f"({capture['overflowed_samples']} times)"]
    assert main(["log", "verify", str(result.run_dir / "run.mcap")]) == 0


def test_through_the_i2c_master_the_fifo_frames_give_the_same_calibration(tmp_path):
    """The wiring's other path: slave 0 of the MPU-9250's I2C master reads the AK8963 at every IMU sample, and
    its samples come in the FIFO's frames, polled by nobody; the fit recovers the same truth."""
    profile = replace(load_profile(STRONG), magnetometer_path="i2c-master")
    result = run(tmp_path, profile)
    assert result.outcome is Outcome.PASS, result.result.get("error")
    assert result.result["data"]["capture"]["magnetometer_path"] == "i2c-master"
    section = json.loads((result.run_dir / "calibration.json").read_text())["magnetometer"]
    np.testing.assert_allclose(np.array(section["matrix"]) @ np.asarray(profile.magnetometer.soft_iron),
                               np.eye(3), atol=0.005)
    np.testing.assert_allclose(section["hard_iron_uT"], profile.magnetometer.hard_iron_uT, atol=0.3)


def test_the_attitude_check_uses_the_section_it_wrote(good_run, tmp_path):
    """The unit's calibration as the issue says it is used: the attitude check given the calibration.json
    corrects the same unit's field (its magnitude within 1 % of the lab's), and passes."""
    code = main(["run", "attitude-check", "--emulate", "--auto", "--profile", str(STRONG), "--out", str(tmp_path),
                 "--calibration", str(good_run.run_dir / "calibration.json")])
    assert code == 0
    result = json.loads(next(tmp_path.rglob("result.json")).read_text())
    measured = {m["name"]: m["value"] for m in result["measurements"]}
    assert abs(measured["attitude.field_magnitude_error_pct"]) < 1.0


def test_the_descriptors_written_out_constants_are_the_coverage_rules():
    """The descriptor keeps numpy out of the command line's first import, so it writes these out."""
    assert descriptor.CELL_COUNTS == sphere_coverage.CELL_COUNTS
    assert descriptor.MIN_FRACTION == sphere_coverage.MIN_FRACTION


class RestlessHands:
    """The emulated hands of a technician who never holds the unit still: every motion asked is a tumble."""

    emulated = True

    def __init__(self, hands):
        self.hands, self.name = hands, hands.name

    def turn(self, axis, degrees, seconds, operator=None, prompt=None):
        return self.hands.tumble(seconds + 4.0, operator, prompt)

    def tumble(self, seconds, operator=None, prompt=None):
        return self.hands.tumble(seconds, operator, prompt)

    def new_orientation(self, hold_s, operator=None, prompt=None, turn_s=2.5):
        return self.hands.tumble(hold_s + turn_s, operator, prompt)

    def attitude_quaternion(self):
        return None


def test_a_unit_that_never_stops_moving_is_refused_in_one_sentence(tmp_path):
    """The still moments need a still start (Tedaldi et al. 2014, the detector's T_init) and still stretches; a
    capture with neither runs to its time-out and ends ERROR, saying what to do."""
    setup, _ = emulated_setup(procedures.get("mag-calibration"), load_profile(STRONG), tmp_path, seed=3,
                              options=MagCalibrationOptions(timeout_s=40.0))
    setup.procedure.hands = RestlessHands(setup.procedure.hands)
    result = execute(setup)
    assert result.outcome is Outcome.ERROR
    assert result.result["error"].startswith("the magnetometer cannot be calibrated from this capture: the unit was "
                                             "not still during the first 2 s")
    assert result.result["error"].endswith("hold it still before turning it")
