"""The standard error of a mean of correlated samples (Geyer's initial monotone sequence), against series whose
true standard error is known in closed form.

The correlated series is the emulated sensors' white noise (drivers/emulated/noise.py): standard normal draws
through y[n] = a·y[n−1] + (1 − a)·x[n], a = (f_s − B)/(f_s + B), here the MPU-9250's 1 kHz behind its 44.8 Hz
accelerometer DLPF (RM-MPU-9250A-00 §4.6, ACCEL_CONFIG 2, A_DLPF_CFG 3). For that AR(1) process the variance of
the mean of n samples is Var(y)·(1 + a)/(1 − a)/n for n ≫ 1/(1 − a): the mean is worth n·(1 − a)/(1 + a) ≈ n/22
independent samples.
"""

import numpy as np
import pytest
from scipy.signal import lfilter

from bench.analysis.correlated_mean import autocovariance, effective_samples, mean_standard_error

A = (1000.0 - 44.8) / (1000.0 + 44.8)
INTEGRATED_TIME = (1 + A) / (1 - A)  # 1 + 2 Σ a^k: 22.3 samples


def _dlpf_noise(rng, n, columns=3):
    """Unit-variance noise through the one-pole filter (started long before, so stationary from the first)."""
    white = rng.normal(0.0, np.sqrt((1 + A) / (1 - A)), (n + 400, columns))
    return lfilter([1 - A], [1, -A], white, axis=0)[400:]


def test_the_autocovariance_is_the_direct_sum():
    x = np.random.default_rng(0).normal(size=(50, 2))
    centred = x - x.mean(axis=0)
    direct = np.array([(centred[: 50 - k] * centred[k:]).sum(axis=0) / 50 for k in range(50)])
    assert autocovariance(x) == pytest.approx(direct, abs=1e-12)


@pytest.mark.parametrize("n", [1000, 4000])
def test_filtered_noise_s_mean_is_as_uncertain_as_stated(n):
    rng = np.random.default_rng(n)
    means, errors = [], []
    for _ in range(300):
        x = _dlpf_noise(rng, n)
        means.append(x.mean(axis=0))
        errors.append(mean_standard_error(x))
    z = np.array(means) / np.array(errors)
    # 900 ratios: their RMS is within ±7 % of 1 by chance (3σ); σ/√n (samples as independent) would give 4.7
    assert 0.9 < np.sqrt(np.mean(z ** 2)) < 1.15
    truth = np.sqrt(INTEGRATED_TIME / n)  # Var(y) = 1
    assert np.median(errors) == pytest.approx(truth, rel=0.12)


def test_the_effective_sample_count_is_the_filter_s():
    x = _dlpf_noise(np.random.default_rng(5), 20000)
    assert effective_samples(x) == pytest.approx(np.full(3, 20000 / INTEGRATED_TIME), rel=0.15)


def test_white_noise_keeps_sigma_over_root_n():
    rng = np.random.default_rng(7)
    errors = np.array([mean_standard_error(rng.normal(0.0, 2.0, 2000)) for _ in range(200)])
    assert np.median(errors) == pytest.approx(2.0 / np.sqrt(2000), rel=0.1)
    assert errors.ndim == 1  # one series in, one standard error out


def test_one_sample_is_refused():
    with pytest.raises(ValueError, match="at least two samples"):
        mean_standard_error(np.zeros((1, 3)))
