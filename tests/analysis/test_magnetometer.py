"""The hard-iron sphere fit: exact without noise, honest about readings that cannot fix it."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bench.analysis.magnetometer import HardIronFitError, MagnetometerCalibration, fit_hard_iron

FIELD_UT = np.array([16.0, 3.0, -48.0])
HARD_IRON_UT = np.array([12.0, -8.0, 5.0])


def readings(rotations, noise_uT=0.0, seed=0):
    rng = np.random.default_rng(seed)
    return rotations.apply(FIELD_UT) + HARD_IRON_UT + rng.normal(0, noise_uT, (len(rotations), 3))


def test_noise_free_readings_give_the_hard_iron_and_the_field_strength_exactly():
    fit = fit_hard_iron(readings(Rotation.random(8, random_state=1)))
    np.testing.assert_allclose(fit.hard_iron_uT, HARD_IRON_UT, atol=1e-9)
    assert fit.radius_uT == pytest.approx(np.linalg.norm(FIELD_UT), rel=1e-12)
    assert fit.rms_residual_uT < 1e-9 and fit.readings == 8


def test_noise_averages_down():
    fit = fit_hard_iron(readings(Rotation.random(200, random_state=2), noise_uT=0.3, seed=3))
    assert np.linalg.norm(fit.hard_iron_uT - HARD_IRON_UT) < 0.15
    assert fit.rms_residual_uT == pytest.approx(0.3, rel=0.2)


def test_turns_about_one_axis_only_cannot_fix_the_hard_iron():
    turns = Rotation.from_euler("z", np.arange(0, 360, 30)[:, None], degrees=True)  # readings on one cone
    with pytest.raises(HardIronFitError, match="too few directions"):
        fit_hard_iron(readings(turns))


def test_too_few_readings_are_refused():
    with pytest.raises(HardIronFitError, match="at least four"):
        fit_hard_iron(readings(Rotation.random(3, random_state=4)))


def test_a_calibration_removes_hard_and_soft_iron_and_survives_its_log_form():
    soft = np.array([[1.1, 0.02, 0.0], [0.02, 0.95, 0.01], [0.0, 0.01, 1.03]])
    cal = MagnetometerCalibration(HARD_IRON_UT, soft, "calibration.json")
    measured = soft @ FIELD_UT + HARD_IRON_UT
    np.testing.assert_allclose(cal.correct(measured), FIELD_UT, atol=1e-12)
    again = MagnetometerCalibration.from_dict(cal.as_dict())
    np.testing.assert_allclose(again.correct(measured), FIELD_UT, atol=1e-12)
    assert again.source == "calibration.json"
