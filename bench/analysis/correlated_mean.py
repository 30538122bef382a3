"""The standard error of the mean of correlated samples, from the samples alone.

A sensor sampled faster than its low-pass filter's bandwidth gives samples that are not independent: the
MPU-9250 at 1 kHz behind its 44.8 Hz DLPF (RM-MPU-9250A-00 §4.6) has successive accelerometer samples
correlated by about 0.91, so the mean of n of them is as uncertain as the mean of about n/22 independent
ones. σ/√n, which assumes independence, is then about 4.7 times too small.

The variance of the mean of a stationary series is (γ₀ + 2 Σ_{k≥1} γ_k)/n, γ_k its autocovariance at lag k
(for n much longer than the correlation). The sum is estimated here by Geyer's initial monotone sequence
estimator (C. J. Geyer, "Practical Markov chain Monte Carlo", Statistical Science 7 (1992) §3.3): the sums
of adjacent pairs Γ_m = γ_{2m} + γ_{2m+1} of a reversible process are positive and decreasing, so the
estimate sums them until the first that is not positive, each capped by the one before. It needs no model
of the filter and no window length chosen by hand; it errs slightly on the large side for white noise.
On a one-pole filtered series like the emulated DLPF's (correlation 0.914) the stated σ is within a few
per cent of the truth from 2000 samples up and about 10 % small at 1000 (``tests/analysis/
test_correlated_mean.py`` measures it); much shorter series cannot show their own correlation.
"""

from __future__ import annotations

import numpy as np


def autocovariance(x: np.ndarray) -> np.ndarray:
    """γ_k for k = 0..n−1 of each column of ``x`` (n, m) about its mean, the biased (÷n) estimate, by FFT."""
    centred = x - x.mean(axis=0)
    n = len(centred)
    spectrum = np.fft.rfft(centred, 2 * n, axis=0)  # zero-padded to 2n: the circular wrap cannot reach back
    return np.fft.irfft(spectrum * np.conj(spectrum), 2 * n, axis=0)[:n] / n


def _long_run_variance(gamma: np.ndarray) -> float:
    """γ₀ + 2 Σ_{k≥1} γ_k of one series by the initial monotone sequence (Geyer 1992 §3.3)."""
    pairs = len(gamma) // 2
    sums = gamma[: 2 * pairs].reshape(pairs, 2).sum(axis=1)  # Γ_m = γ_2m + γ_2m+1
    not_positive = np.flatnonzero(sums <= 0.0)
    initial = sums[: not_positive[0] if len(not_positive) else pairs]
    monotone = np.minimum.accumulate(initial)
    return max(float(2.0 * monotone.sum() - gamma[0]), 0.0)


def mean_standard_error(samples: np.ndarray) -> np.ndarray:
    """The standard error of the mean of each column of ``samples`` (n,) or (n, m), its rows in time order.

    Raises ValueError for fewer than two samples: one sample says nothing about its own scatter.
    """
    x = np.asarray(samples, dtype=float)
    one = x.ndim == 1
    x = x[:, None] if one else x
    if x.ndim != 2 or len(x) < 2:
        raise ValueError("the standard error of a mean needs at least two samples in time order")
    gamma = autocovariance(x)
    variance = np.array([_long_run_variance(gamma[:, j]) for j in range(x.shape[1])]) / len(x)
    error = np.sqrt(variance)
    return error[0] if one else error


def effective_samples(samples: np.ndarray) -> np.ndarray:
    """n_eff = variance / (standard error of the mean)²: how many independent samples the mean is worth."""
    x = np.asarray(samples, dtype=float)
    error = mean_standard_error(x)
    variance = x.var(axis=0)
    return np.divide(variance, error ** 2, out=np.full_like(variance, float(len(x))), where=error > 0)
