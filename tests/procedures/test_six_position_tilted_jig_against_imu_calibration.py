"""On a jig whose faces are tilted by 1–2°, six-position's accelerometer calibration is wrong by far more than
it states, while imu-calibration on the same unit, which needs no jig, recovers the truth (issue 15, "The
emulated unit": "a test shows `imu-calibration`, which needs no precise jig, recovering the truth on a tilted
jig where six-position cannot"); and the error budget of a jig of stated accuracy covers six-position's error.

Both runs are end to end on the emulated bench (seeded, --auto). They are judged on fresh truth: the profile's
noise-free readings raw = S · (gain · f + offset) (fixtures/profiles/README.md) at 2,000 random orientations f,
calibrated and compared with f. A jig-free fit cannot see a rotation of the accelerometer's frame
(bench/analysis/multi_position.py), so imu-calibration is judged in the frame nearest the truth's; six-position
is judged both in the body frame its jig defines and in that nearest frame, where only what no rotation
explains is left.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import procedures
from bench.analysis.multi_position import AccelCalibration
from bench.config.station import JIG_TABLE, JigSetup
from bench.run.records import Outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import PROFILES_DIR
from fixtures.profile import load_profile
from procedures.imu_calibration.descriptor import ImuCalibrationOptions
from procedures.six_position.descriptor import SixPositionOptions

# each face 1–2° off square about both lab axes, signs mixed: a jig whose faces were machined one by one
TILTS_DEG = [[1.5, -1.0], [-1.2, 1.8], [1.0, 1.4], [-1.6, -1.1], [1.3, -1.7], [-1.1, 1.2]]
JIG_ACCURACY_DEG = 2.0  # what the station states: every tilt above is within it
LSB_PER_G = 16384.0  # ±2 g
SEED = 5


@pytest.fixture(scope="module")
def profile(tmp_path_factory):
    path = tmp_path_factory.mktemp("profile") / "tilted_jig.toml"
    path.write_text((PROFILES_DIR / "imu_errors.toml").read_text() + f"\n[jig]\nface_tilt_deg = {TILTS_DEG}\n")
    return load_profile(path)


@pytest.fixture(scope="module")
def truth(profile):
    """The true calibration (matrix, offset) and the fresh orientations' true readings: f and raw counts."""
    accel = profile.imu.accel
    up = Rotation.random(2000, random_state=11).as_matrix()[:, :, 2]
    raw = LSB_PER_G * (up @ accel.gain.T + accel.offset)
    return np.linalg.inv(LSB_PER_G * accel.gain), -np.linalg.solve(accel.gain, accel.offset), up, raw


@pytest.fixture(scope="module")
def six(profile, tmp_path_factory):
    setup, _ = emulated_setup(procedures.get("six-position"), profile, tmp_path_factory.mktemp("six"), seed=SEED,
                              options=SixPositionOptions(capture_seconds=1.0),
                              station_settings={JIG_TABLE: JigSetup(face_accuracy_deg=JIG_ACCURACY_DEG)})
    return execute(setup)


@pytest.fixture(scope="module")
def imu(profile, tmp_path_factory):
    setup, _ = emulated_setup(procedures.get("imu-calibration"), profile, tmp_path_factory.mktemp("imu"),
                              seed=SEED, options=ImuCalibrationOptions(orientations=16, hold_s=2.0))
    return execute(setup)


def _calibration(section: dict) -> AccelCalibration:
    return AccelCalibration(np.array(section["matrix"]), np.array(section["offset"]),
                            np.array(section["matrix_std_error"]), np.array(section["offset_std_error"]), 0.0, 0)


def _worst_error_mg(cal: AccelCalibration, truth) -> float:
    """The largest |calibrated − true specific force| over the fresh orientations, in mg."""
    _, _, up, raw = truth
    return float(np.max(np.linalg.norm(cal.apply(raw) - up, axis=1)) * 1000.0)


def test_six_position_on_the_tilted_jig_is_wrong_by_far_more_than_it_states(six, truth):
    data = six.result["data"]
    budget = data["error_budget"]["sources"]
    # what the run states without the jig: its noise (the fit's own σ, propagated to a 1 g reading) and temperature
    stated_mg = np.hypot(budget["noise"]["reading_mg"], budget["temperature"]["reading_mg"])
    cal = _calibration(data["calibration"])
    in_body = _worst_error_mg(cal, truth)
    nearest = cal.in_frame_of(truth[0])
    in_nearest_frame = _worst_error_mg(nearest, truth)
    print(f"\nsix-position on a 1–2° jig: worst error {in_body:.1f} mg in the jig's frame, {in_nearest_frame:.1f} mg "
          f"in the nearest frame, against {stated_mg:.2f} mg stated")
    assert in_body > 20.0 * stated_mg and in_nearest_frame > 10.0 * stated_mg  # no rotation of the frame explains it
    assert np.max(np.abs(nearest.offset - truth[1]) / nearest.offset_std_error) > 20.0
    # what gives the jig away is the positions' residual alone: every datasheet figure still passes its limit
    failed = [m.name for m in six.record.measurements if m.outcome is not Outcome.PASS]
    assert failed == ["accel.max_position_residual"]


def test_imu_calibration_on_the_same_unit_recovers_the_truth_within_its_uncertainty(imu, truth):
    assert imu.outcome is Outcome.PASS, imu.result.get("error")
    true_matrix, true_offset = truth[0], truth[1]
    cal = _calibration(imu.result["data"]["accel"]).in_frame_of(true_matrix)
    worst_mg = _worst_error_mg(cal, truth)
    print(f"\nimu-calibration on the same unit: worst error {worst_mg:.2f} mg")
    assert worst_mg < 1.0  # issue 15's target for the accelerometer from imu-calibration
    z = np.concatenate([((cal.matrix - true_matrix) / cal.matrix_std_error).ravel(),
                        (cal.offset - true_offset) / cal.offset_std_error])
    assert np.all(np.abs(z) < 4.0) and np.sqrt(np.mean(z ** 2)) < 2.0  # 12 parameters, each within its 1σ's reach


def test_the_budget_of_the_stated_jig_covers_six_position_s_error(six, truth):
    data = six.result["data"]
    budget = data["error_budget"]
    assert budget["jig_accuracy_deg"] == JIG_ACCURACY_DEG
    combined = budget["combined"]
    cal = _calibration(data["calibration"])
    # the budget's figures are standard uncertainties: covered at k = 3
    assert _worst_error_mg(cal, truth) < 3.0 * combined["reading_mg"]
    assert np.all(np.abs(cal.offset - truth[1]) * 1000.0 < 3.0 * np.array(combined["offset_mg"]))
    # and it is the jig's term that does it: the others are a few per cent of it
    assert budget["sources"]["jig"]["reading_mg"] > 10.0 * np.hypot(budget["sources"]["noise"]["reading_mg"],
                                                                    budget["sources"]["temperature"]["reading_mg"])
