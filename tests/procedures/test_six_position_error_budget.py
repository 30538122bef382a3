"""The six-position error budget: each source's figure is what that source does to the fit.

The jig's and the temperature's terms are checked against Monte Carlo runs of the same 12-parameter fit on
synthetic positions (a perfect sensor on a jig with faces tilted at random within the stated accuracy, or
offsets drifting with temperature at random within the datasheet's ±1.5 mg/°C, PS-MPU-9250A-01 §3.2 Table 2
"Zero-G Level Change vs. Temperature ±1.5 mg/°C"); the noise term against the fit's own standard errors.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.signal import lfilter

from bench.analysis import six_position as sixpos
from bench.analysis.six_position import POSITIONS
from procedures.six_position.error_budget import error_budget

LSB_PER_G = 16384.0
EXPECTED = np.array([p.expected_g for p in POSITIONS], float)


def _tilted(e: np.ndarray, tilt_rad: np.ndarray) -> np.ndarray:
    """``e`` turned by small angles about two axes perpendicular to it (any pair: the spread is isotropic)."""
    helper = np.eye(3)[int(np.argmin(np.abs(e)))]
    a = np.cross(e, helper) / np.linalg.norm(np.cross(e, helper))
    b = np.cross(e, a)
    turned = e + tilt_rad[0] * np.cross(a, e) + tilt_rad[1] * np.cross(b, e)
    return turned / np.linalg.norm(turned)


def _offset_error_mg(raw_means: np.ndarray, truth_g: np.ndarray) -> np.ndarray:
    """The offset the fit on Table 1's readings finds, less the one the true readings give."""
    nominal = sixpos.fit(raw_means, EXPECTED).offset
    true = sixpos.fit(raw_means, truth_g).offset
    return (nominal - true) * 1000.0


def _still(n=2000, seed=0, noise_counts=0.0):
    rng = np.random.default_rng(seed)
    return [LSB_PER_G * e + rng.normal(0.0, noise_counts, (n, 3)) for e in EXPECTED]


def test_the_jig_term_is_the_spread_of_the_offsets_a_jig_of_that_accuracy_gives():
    accuracy_deg = 1.0
    budget = error_budget(_still(), EXPECTED, [25.0] * 6, LSB_PER_G, accuracy_deg)
    rng = np.random.default_rng(1)
    errors = []
    for _ in range(1000):
        tilts = np.radians(rng.uniform(-accuracy_deg, accuracy_deg, (6, 2)))
        truth = np.array([_tilted(e, t) for e, t in zip(EXPECTED, tilts, strict=True)])
        errors.append(_offset_error_mg(LSB_PER_G * truth, truth))  # the sensor reads the truth perfectly
    spread = np.std(errors, axis=0)
    assert budget["sources"]["jig"]["offset_mg"] == pytest.approx(spread, rel=0.08)
    assert spread.min() > 3.0  # 1° of tilt is 17 mg of gravity across: it is no rounding error


def test_the_jig_s_reading_term_is_the_rms_error_of_the_worst_position_s_reading():
    accuracy_deg = 1.0
    budget = error_budget(_still(), EXPECTED, [25.0] * 6, LSB_PER_G, accuracy_deg)
    rng = np.random.default_rng(5)
    squared = np.zeros(6)
    for _ in range(1000):
        tilts = np.radians(rng.uniform(-accuracy_deg, accuracy_deg, (6, 2)))
        truth = np.array([_tilted(e, t) for e, t in zip(EXPECTED, tilts, strict=True)])
        nominal = sixpos.fit(LSB_PER_G * truth, EXPECTED)  # a perfect sensor read on the tilted faces
        squared += np.sum((nominal.apply(LSB_PER_G * truth) - truth) ** 2, axis=1)
    rms_mg = np.sqrt(squared / 1000) * 1000.0  # each position's calibrated reading, RMS error over the jigs
    assert budget["sources"]["jig"]["reading_mg"] == pytest.approx(rms_mg.max(), rel=0.08)


def test_the_temperature_term_is_the_spread_a_drift_of_the_datasheet_s_size_gives():
    temperatures = np.array([24.0, 24.6, 25.1, 25.5, 25.8, 26.0])  # a unit warming during the calibration
    budget = error_budget(_still(), EXPECTED, temperatures, LSB_PER_G, None)
    rng = np.random.default_rng(2)
    errors = []
    for _ in range(1000):
        tempco_g_per_c = rng.uniform(-1.5e-3, 1.5e-3, 3)
        drift_g = np.outer(temperatures - temperatures.mean(), tempco_g_per_c)
        errors.append(_offset_error_mg(LSB_PER_G * (EXPECTED + drift_g), EXPECTED))
    assert budget["sources"]["temperature"]["offset_mg"] == pytest.approx(np.std(errors, axis=0), rel=0.08)
    assert budget["temperature_span_c"] == pytest.approx(2.0)
    assert budget["reference_temperature_c"] == pytest.approx(temperatures.mean())
    steady = error_budget(_still(), EXPECTED, [25.0] * 6, LSB_PER_G, None)
    assert steady["sources"]["temperature"]["offset_mg"] == [0.0, 0.0, 0.0]


def test_the_noise_term_is_the_fit_s_own_standard_error_for_white_and_for_filtered_noise():
    for captures in (_still(noise_counts=40.0, seed=3), _filtered(seed=4)):
        budget = error_budget(captures, EXPECTED, [25.0] * 6, LSB_PER_G, None)
        fitted = sixpos.fit(np.vstack(captures), np.repeat(EXPECTED, len(captures[0]), axis=0))
        # both propagate each capture's mean's standard error through the fit (the budget by refitting, the fit
        # to first order): one statement of the noise, not two
        assert budget["sources"]["noise"]["offset_mg"] == pytest.approx(fitted.offset_std_error * 1000.0, rel=1e-3)


def _filtered(n=2000, seed=0, sigma_counts=33.0):
    """Still captures with noise through a one-pole low-pass like the emulated 44.8 Hz DLPF at 1 kHz."""
    rng = np.random.default_rng(seed)
    a = (1000.0 - 44.8) / (1000.0 + 44.8)
    white = rng.normal(0.0, sigma_counts * np.sqrt((1 + a) / (1 - a)), (6, n + 200, 3))
    return [LSB_PER_G * e + lfilter([1 - a], [1, -a], w, axis=0)[200:] for e, w in zip(EXPECTED, white, strict=True)]


def test_without_a_stated_jig_the_budget_leaves_it_out_and_combines_the_rest():
    budget = error_budget(_still(noise_counts=40.0), EXPECTED, [24.0, 24.5, 25, 25.5, 26, 26.5], LSB_PER_G, None)
    assert "jig" not in budget["sources"] and budget["jig_accuracy_deg"] is None
    noise, temp = budget["sources"]["noise"], budget["sources"]["temperature"]
    assert budget["combined"]["reading_mg"] == pytest.approx(np.hypot(noise["reading_mg"], temp["reading_mg"]))
    assert budget["combined"]["offset_mg"] == pytest.approx(np.hypot(noise["offset_mg"], temp["offset_mg"]))
