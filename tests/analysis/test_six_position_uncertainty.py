"""Six-position's stated standard errors are honest when its samples are correlated, as behind the DLPF.

The MPU-9250 samples at 1 kHz behind its 44.8 Hz accelerometer DLPF (RM-MPU-9250A-00 §4.6, ACCEL_CONFIG 2), and
the emulated white noise is that one-pole filter's output (drivers/emulated/noise.py): successive samples are
correlated by a = (1000 − 44.8)/(1000 + 44.8), and the scatter of the samples about the fit, taken as
independent, understates each mean's uncertainty by √((1 + a)/(1 − a)) ≈ 4.7. Over many seeded synthetic
units the 12 parameters' errors against the truth, divided by the σ the fit states, must spread like N(0, 1).
"""

import numpy as np
import pytest
from scipy.signal import lfilter

from bench.analysis.six_position import POSITIONS, capture_runs, fit

S = 16384.0  # LSB/g at ±2 g
A = (1000.0 - 44.8) / (1000.0 + 44.8)
SAMPLE_SIGMA_COUNTS = S * 300e-6 * np.sqrt(44.8)  # PS-MPU-9250A-01 Table 2: 300 µg/√Hz, over the DLPF's band
GAIN = np.diag([1.01, 0.98, 1.005]) @ np.array([[1.0, 0.01, -0.005], [-0.008, 1.0, 0.012], [0.004, -0.01, 1.0]])
OFFSET_G = np.array([0.025, -0.040, 0.055])
TRUE_MATRIX = np.linalg.inv(S * GAIN)  # raw = S · (GAIN · f + OFFSET_G), so f = TRUE_MATRIX · raw + TRUE_OFFSET
TRUE_OFFSET = -np.linalg.solve(GAIN, OFFSET_G)
EXPECTED = np.array([p.expected_g for p in POSITIONS], float)


def _captures(rng, n, filtered=True):
    """Six captures of n samples in time order, integer counts, noise through the DLPF's one pole."""
    a = A if filtered else 0.0
    white = rng.normal(0.0, SAMPLE_SIGMA_COUNTS * np.sqrt((1 + a) / (1 - a)), (6, n + 400, 3))
    noise = lfilter([1 - a], [1, -a], white, axis=1)[:, 400:]
    raw = np.round(S * (EXPECTED @ GAIN.T + OFFSET_G)[:, None, :] + noise)
    return raw.reshape(-1, 3), np.repeat(EXPECTED, n, axis=0)


def _ratios(seed, n, filtered=True, runs=150):
    rng = np.random.default_rng(seed)
    matrix, offset = [], []
    for _ in range(runs):
        cal = fit(*_captures(rng, n, filtered))
        matrix.append((cal.matrix - TRUE_MATRIX) / cal.matrix_std_error)
        offset.append((cal.offset - TRUE_OFFSET) / cal.offset_std_error)
    return np.array(matrix), np.array(offset)


@pytest.mark.parametrize("n", [1000, 2000])  # the captures of --capture-seconds 1 and of the default 2 s
def test_errors_over_stated_sigma_spread_like_a_unit_normal(n):
    matrix, offset = _ratios(seed=n, n=n)
    rms_matrix, rms_offset = np.sqrt(np.mean(matrix ** 2)), np.sqrt(np.mean(offset ** 2))
    print(f"\n{n} samples per position: RMS error/σ matrix {rms_matrix:.3f}, offsets {rms_offset:.3f}")
    # 1350 and 450 ratios: by chance within ±6 % and ±10 % of 1 (3σ); a σ off by 4.7x gives 4.7 or 0.21
    assert 0.85 < rms_matrix < 1.2 and 0.85 < rms_offset < 1.2
    for axis in range(3):  # and on every axis, not only on average
        assert 0.7 < np.sqrt(np.mean(offset[:, axis] ** 2)) < 1.35


def test_the_stated_sigma_is_the_correlated_one_not_the_independent_one():
    rng = np.random.default_rng(1)
    correlated = fit(*_captures(rng, 2000, filtered=True))
    white = fit(*_captures(rng, 2000, filtered=False))
    # the same one-sample scatter, but the filtered means are worth 22 times fewer samples: √22.3 = 4.7
    ratio = correlated.offset_std_error / white.offset_std_error
    assert ratio == pytest.approx(np.full(3, np.sqrt((1 + A) / (1 - A))), rel=0.2)


def test_independent_samples_still_give_honest_errors():
    matrix, offset = _ratios(seed=9, n=300, filtered=False, runs=100)
    assert 0.85 < np.sqrt(np.mean(matrix ** 2)) < 1.2 and 0.85 < np.sqrt(np.mean(offset ** 2)) < 1.2


def test_per_position_means_are_rows_taken_as_independent():
    raw, expected = _captures(np.random.default_rng(2), 2000)
    means = raw.reshape(6, 2000, 3).mean(axis=1)
    cal = fit(means, EXPECTED)
    w = np.column_stack([means, np.ones(6)])
    residual = EXPECTED - cal.apply(means)
    # the fit's scatter about itself, 2 degrees of freedom per axis, through (wᵀw)⁻¹ (the seed's standard errors)
    std = np.sqrt(np.outer(np.diag(np.linalg.inv(w.T @ w)), (residual ** 2).sum(axis=0) / 2))
    assert cal.offset_std_error == pytest.approx(std[3], rel=1e-6)
    assert cal.matrix_std_error == pytest.approx(std[:3].T, rel=1e-6)


def test_captures_are_the_runs_of_equal_expected_readings():
    expected = np.repeat(EXPECTED[[0, 0, 1, 2]], [3, 2, 4, 1], axis=0)
    assert capture_runs(expected) == [(0, 5), (5, 9), (9, 10)]
