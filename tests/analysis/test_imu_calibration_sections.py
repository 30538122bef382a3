"""imu-calibration's calibration.json sections are in issue 15's Formats whatever ranges the capture used:
calibrated_g = matrix · raw_counts + offset with raw counts at ±2 g, calibrated_dps = matrix · raw_counts + offset
with raw counts at ±250 °/s ("so a perfect gyro has matrix = I/131"), as bench/analysis/unit_correction.py and
calibration.h read them (counts at another range scaled to the base one first)."""

import numpy as np
import pytest

from procedures.imu_calibration.analysis import analyse
from tests.analysis.synthetic_tumble import Unit, spread_attitudes, tumble


@pytest.fixture(scope="module")
def capture():
    rng = np.random.default_rng(4)
    return tumble(spread_attitudes(16, rng), Unit(), rng, rate_hz=100.0)


@pytest.mark.parametrize("accel_range_g, gyro_range_dps", [(2, 250), (4, 500), (16, 2000)])
def test_a_perfect_unit_gets_the_base_ranges_nominal_matrices(capture, accel_range_g, gyro_range_dps):
    accel = np.round(capture.accel_counts * (2 / accel_range_g))  # the same motion read at the run's ranges
    gyro = np.round(capture.gyro_counts * (250 / gyro_range_dps))
    sections = analyse(accel, gyro, capture.rate_hz, 10.0, accel_range_g, gyro_range_dps).calibration_sections(
        accel_range_g, gyro_range_dps, 25.0)
    assert np.array(sections["gyro"]["matrix"]) * 131.0 == pytest.approx(np.eye(3), abs=2e-3)
    assert np.array(sections["accel"]["matrix"]) * 16384.0 == pytest.approx(np.eye(3), abs=1e-3)
    assert (sections["accel"]["accel_range_g"], sections["gyro"]["gyro_range_dps"]) == (2, 250)


def test_the_sections_calibrate_base_range_counts_as_the_runs_own_fit_calibrates_its_counts(capture):
    accel, gyro = np.round(capture.accel_counts / 2), np.round(capture.gyro_counts / 2)  # ±4 g, ±500 °/s
    figures = analyse(accel, gyro, capture.rate_hz, 10.0, 4, 500)
    sections = figures.calibration_sections(4, 500, 25.0)
    raw = np.array([1200.0, -340.0, 7900.0])  # at ±4 g and ±500 °/s
    for name, fit in (("accel", figures.calibration.accel), ("gyro", figures.calibration.gyro)):
        base = raw * 2  # the same reading in counts at ±2 g and ±250 °/s
        assert np.array(sections[name]["matrix"]) @ base + sections[name]["offset"] == pytest.approx(fit.apply(raw))
