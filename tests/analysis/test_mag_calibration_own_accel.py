"""A magnetometer calibration given no accelerometer section fits the accelerometer on its own still moments
(the multi-position fit, |a| = 1 g, bench/analysis/multi_position.py) before aligning the magnetometer to it.

The alignment uses the still moments' "up" directions (bench/analysis/mag_alignment.py). Raw counts over the
nominal sensitivity point up only to within the accelerometer's own errors: a 60 mg offset turns "up" by up to
3.4°, which the rotation then absorbs (issue 15 wants the field's direction within 0.5°). The still moments
are orientations of the technician's choice, as imu-calibration's are, so the same fit applies; its frame is
the one nearest the sensor's axes, imu-calibration's, so the two procedures' sections agree when merged.
"""

import numpy as np
import pytest

from procedures.mag_calibration.analysis import accel_from_moments, analyse
from procedures.mag_calibration.capture import Capture
from tests.analysis.synthetic_tumble import FIELD_WORLD_UT, Unit, spread_attitudes, tumble

SYMMETRIC_GAIN = np.array([[1.02, 0.01, -0.004], [0.01, 0.985, 0.006], [-0.004, 0.006, 1.01]])  # no frame turn


@pytest.fixture(scope="module")
def capture():
    rng = np.random.default_rng(8)
    unit = Unit(accel_response=SYMMETRIC_GAIN, accel_offset_g=np.array([0.06, -0.05, 0.055]),
                soft_iron=np.diag([1.03, 0.97, 1.0]), hard_iron_uT=np.array([20.0, -15.0, 8.0]))
    cap = tumble(spread_attitudes(20, rng), unit, rng, rate_hz=100.0, init_s=4.0, hold_s=2.5)
    times = np.arange(len(cap.accel_counts)) / cap.rate_hz
    return cap, Capture(times, cap.mag_uT, times, cap.accel_counts, 16384.0, cap.rate_hz)


def _worst_direction_deg(fit, cap) -> float:
    """Over the capture's attitudes, on noise-free readings (the samples' own 0.6 µT is 0.7° of direction)."""
    truth = cap.attitude @ FIELD_WORLD_UT
    calibrated = fit.apply(truth @ cap.unit.soft_iron.T + cap.unit.hard_iron_uT)
    c = np.sum(calibrated * truth, 1) / np.linalg.norm(calibrated, axis=1) / np.linalg.norm(truth, axis=1)
    return float(np.degrees(np.max(np.arccos(np.clip(c, -1, 1)))))


def test_the_own_fit_recovers_the_accelerometer(capture):
    cap, capture_ = capture
    section = accel_from_moments(capture_)
    assert np.array(section["matrix"]) @ (16384.0 * SYMMETRIC_GAIN) == pytest.approx(np.eye(3), abs=2e-4)
    assert np.array(section["offset"]) == pytest.approx(-np.linalg.solve(SYMMETRIC_GAIN, cap.unit.accel_offset_g),
                                                        abs=2e-4)


def test_aligned_to_the_own_fit_the_field_direction_is_within_the_issues_target(capture):
    cap, capture_ = capture
    section = accel_from_moments(capture_)
    own = Capture(*[getattr(capture_, k) for k in ("field_times_s", "fields_uT", "accel_times_s", "accel_counts",
                                                   "accel_lsb_per_g", "rate_hz")],
                  np.array(section["matrix"]), np.array(section["offset"]))
    assert _worst_direction_deg(analyse(own, None, 42)[0], cap) < 0.5
    assert _worst_direction_deg(analyse(capture_, None, 42)[0], cap) > 1.0  # raw "up": the offsets absorbed


def test_too_few_distinct_moments_leave_the_raw_counts():
    rng = np.random.default_rng(2)
    cap = tumble(spread_attitudes(1, rng).repeat(14, axis=0), Unit(), rng, rate_hz=100.0, init_s=4.0, hold_s=2.5)
    times = np.arange(len(cap.accel_counts)) / cap.rate_hz
    assert accel_from_moments(Capture(times, cap.mag_uT, times, cap.accel_counts, 16384.0, cap.rate_hz)) is None
