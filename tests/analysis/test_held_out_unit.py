"""The held-out unit's judge (tests/analysis/held_out_unit.py) on calibrations made exactly from the truth: it
must call them perfect, and must see the mistakes a frame or formula error makes, or it measures nothing."""

import numpy as np
import pytest

from tests.analysis.held_out_unit import ACCEL_LSB_PER_G, GYRO_LSB_PER_DPS, Fresh, draw_unit, judge, profile_text


@pytest.fixture(scope="module")
def unit():
    return draw_unit(3)[0]


def exact(unit):
    """The truth inverted: calibrated_g = matrix · raw + offset = f for raw = S·(K·f + o) (issue 15 Formats)."""
    accel = np.linalg.inv(ACCEL_LSB_PER_G * unit.accel_gain)
    gyro = np.linalg.inv(GYRO_LSB_PER_DPS * unit.gyro_gain)
    return {"accel": {"matrix": accel.tolist(), "offset": (-np.linalg.solve(unit.accel_gain,
                                                                            unit.accel_offset_g)).tolist()},
            "gyro": {"matrix": gyro.tolist(), "offset": (-np.linalg.solve(unit.gyro_gain,
                                                                          unit.gyro_bias_dps)).tolist()},
            "magnetometer": {"matrix": np.linalg.inv(unit.soft_iron).tolist(),
                             "hard_iron_uT": unit.hard_iron_uT.tolist()}}


def test_the_truth_inverted_is_judged_perfect(unit):
    figures = judge(exact(unit), unit, Fresh.draw(1, 500), 0)
    for key in ("accel error (mg)", "gyro scale (%)", "gyro misalignment (deg)", "mag direction (deg)"):
        assert max(figures[key]) < 1e-5, key  # arccos near 1: a few 1e-6 degrees of rounding
    assert figures["accel frame rotation (deg)"][0] < 1e-6
    assert figures["mag scatter / noise"][0] == pytest.approx(1.0, abs=0.05)  # the fresh samples' own noise


def test_a_magnetometer_read_on_the_chips_axes_is_judged_wrong(unit):
    """The issue's m is on the accelerometer's axes (HY, HX, −HZ): a matrix meant for the chip's axes is off by
    tens of degrees."""
    document = exact(unit)
    swap = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1]], dtype=float)
    document["magnetometer"]["matrix"] = (np.array(document["magnetometer"]["matrix"]) @ swap).tolist()
    assert judge(document, unit, Fresh.draw(1, 500), 0)["mag direction (deg)"][1] > 30.0


def test_a_gyro_matrix_at_another_range_is_judged_wrong(unit):
    """Counts at ±500 °/s are half those at ±250 °/s: a matrix for them reads every rate twice too high."""
    document = exact(unit)
    document["gyro"]["matrix"] = (2 * np.array(document["gyro"]["matrix"])).tolist()
    assert judge(document, unit, Fresh.draw(1, 500), 0)["gyro scale (%)"][1] == pytest.approx(100.0, rel=1e-6)


def test_the_profile_keeps_the_default_units_faces_and_refuses_a_default_without_them():
    _, keys = draw_unit(0)
    text = profile_text(keys, "[unit]\n# --- the light-panel sun-vector test\n[[tcs34725]]\nface = \"+X\"\n")
    assert text.endswith("[[tcs34725]]\nface = \"+X\"\n") and 'serial = "HELD-0000"' in text
    with pytest.raises(SystemExit, match="light-panel"):
        profile_text(keys, "[unit]\n")
