"""The seed's least-squares calibration: X = (wᵀw)⁻¹ wᵀ Y."""

import numpy as np
import pytest

from bench.analysis.six_position import (
    POSITIONS,
    fit,
    position_residuals_mg,
    sensor_figures,
)
from tests.conftest import load_vector

S = 16384.0  # LSB/g at ±2 g


def noise_free_case():
    v = load_vector("six_position_noise_free.json")
    keys = list(v["mean_raw_counts"])
    raw = np.array([v["mean_raw_counts"][k] for k in keys])
    expected = np.array([v["expected_vector"][k] for k in keys], dtype=float)
    return v, raw, expected


def test_positions_follow_the_seed_table_1():
    assert [p.seed_label for p in POSITIONS] == ["Z_b down", "Z_b up", "Y_b down", "Y_b up", "X_b down", "X_b up"]
    assert [p.expected_g for p in POSITIONS] == [(0, 0, 1), (0, 0, -1), (0, 1, 0), (0, -1, 0), (1, 0, 0),
                                                 (-1, 0, 0)]
    assert [p.key for p in POSITIONS] == ["+Z up", "-Z up", "+Y up", "-Y up", "+X up", "-X up"]


def test_noise_free_case_recovers_the_worked_example_exactly():
    v, raw, expected = noise_free_case()
    cal = fit(raw, expected)
    assert cal.matrix == pytest.approx(np.array(v["calibration"]["matrix"]), rel=1e-9, abs=1e-15)
    assert cal.offset == pytest.approx(np.array(v["calibration"]["offset"]), rel=1e-9)
    assert cal.seed_x == pytest.approx(np.array(v["seed_X_4x3"]), rel=1e-9, abs=1e-15)
    assert position_residuals_mg(cal, raw, expected).max() < 1e-6


def test_figures_read_back_the_error_model():
    v, raw, expected = noise_free_case()
    figures = sensor_figures(fit(raw, expected), S)
    p = v["profile"]
    assert figures.zero_g_offset_mg == pytest.approx(p["offset_mg"], abs=1e-9)
    assert figures.sensitivity_error_pct == pytest.approx(np.array(p["scale_error"]) * 100, abs=1e-9)
    off_diagonal = np.array(p["misalignment"]) * 100
    np.fill_diagonal(off_diagonal, 0)
    assert figures.cross_axis_pct == pytest.approx(off_diagonal, abs=1e-9)


def simulated_samples(rng, per_position=2000, sigma_counts=33.0):
    v, _, _ = noise_free_case()
    p = v["profile"]
    gain = np.diag(1 + np.array(p["scale_error"])) @ np.array(p["misalignment"])
    raws, ys = [], []
    for pos in POSITIONS:
        f = np.array(pos.expected_g, dtype=float)
        ideal = S * gain @ f + S * np.array(p["offset_mg"]) / 1000
        raws.append(ideal + rng.normal(0, sigma_counts, (per_position, 3)))
        ys.append(np.tile(f, (per_position, 1)))
    return np.vstack(raws), np.vstack(ys), v


def test_noisy_samples_recover_the_calibration_within_its_standard_errors():
    rng = np.random.default_rng(3)
    raw, y, v = simulated_samples(rng)
    cal = fit(raw, y)
    truth_m = np.array(v["calibration"]["matrix"])
    truth_b = np.array(v["calibration"]["offset"])
    z_matrix = (cal.matrix - truth_m) / cal.matrix_std_error
    z_offset = (cal.offset - truth_b) / cal.offset_std_error
    assert np.all(np.abs(z_matrix) < 4.5) and np.all(np.abs(z_offset) < 4.5)
    # and the standard errors are not absurdly large either: the fit is tight
    assert np.all(cal.offset_std_error < 1e-4)


def test_standard_errors_are_honest_over_many_fits():
    rng = np.random.default_rng(11)
    z = []
    for _ in range(60):
        raw, y, v = simulated_samples(rng, per_position=200)
        cal = fit(raw, y)
        z.append((cal.offset - np.array(v["calibration"]["offset"])) / cal.offset_std_error)
    z = np.array(z)
    assert 0.75 < z.std() < 1.3


def test_fewer_than_four_independent_positions_is_refused():
    _, raw, expected = noise_free_case()
    with pytest.raises(ValueError, match="span"):
        fit(np.tile(raw[:1], (5, 1)), np.tile(expected[:1], (5, 1)))


def test_shape_errors_are_refused():
    with pytest.raises(ValueError):
        fit(np.zeros((6, 2)), np.zeros((6, 3)))
