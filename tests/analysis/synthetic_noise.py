"""A simple, independent generator of gyro-like rate noise with known N, B and K, for the Allan tests.

Nothing here comes from the code under test. Three independent parts, summed:
- white rate noise of density N: each sample N·√fs (its Allan variance is N²/τ exactly);
- a rate random walk of K: the rate steps by K·√dt each sample (Allan variance K²τ/3, exact for τ ≫ τ0);
- flicker approximated by a bank of first-order Gauss–Markov processes, one per half decade of correlation
  time, each exactly discretised (x ← φx + √(v(1 − φ²))·w, φ = e^(−dt/Tc), started stationary). The
  Allan variance of one such process is v·(Tc/τ)²·(4e^(−τ/Tc) − e^(−2τ/Tc) + 2τ/Tc − 3) (IEEE Std 952
  Annex C, the exponentially correlated process); the bank's common v is set so that the sum equals
  (0.664·B)² at the bank's geometric middle, and ``flicker_adev`` gives the bank's exact curve so a test can
  say where the floor is flat.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

CORRELATION_TIMES_S = np.logspace(np.log10(0.5), np.log10(5000.0), 9)  # half-decade spacing


def _gauss_markov_avar(tau_s: np.ndarray, variance: float, tc_s: float) -> np.ndarray:
    x = np.asarray(tau_s, dtype=float) / tc_s
    return variance / x ** 2 * (4.0 * np.exp(-x) - np.exp(-2.0 * x) + 2.0 * x - 3.0)


def _bank_variance(bias_instability: float) -> float:
    tau_mid = np.sqrt(CORRELATION_TIMES_S[0] * CORRELATION_TIMES_S[-1])
    unit = sum(_gauss_markov_avar(tau_mid, 1.0, tc) for tc in CORRELATION_TIMES_S)
    return float((0.664 * bias_instability) ** 2 / unit)


def flicker_adev(tau_s: np.ndarray, bias_instability: float) -> np.ndarray:
    """The exact Allan deviation of the generator's flicker bank alone."""
    v = _bank_variance(bias_instability)
    return np.sqrt(sum(_gauss_markov_avar(tau_s, v, tc) for tc in CORRELATION_TIMES_S))


def flicker_psd(frequency_hz: np.ndarray, bias_instability: float) -> np.ndarray:
    """The one-sided power spectral density of the generator's flicker bank (unit²/Hz): each process's
    4·v·Tc / (1 + (2π·f·Tc)²), the Fourier transform of its autocorrelation v·e^(−|s|/Tc)."""
    v = _bank_variance(bias_instability)
    f = np.asarray(frequency_hz, dtype=float)
    return sum(4.0 * v * tc / (1.0 + (2.0 * np.pi * f * tc) ** 2) for tc in CORRELATION_TIMES_S)


def rate_noise(n: int, sample_rate_hz: float, n_density: float, bias_instability: float,
               rate_random_walk: float, rng: np.random.Generator, axes: int = 3) -> np.ndarray:
    """(n, axes) rate samples with the given N (unit/√Hz), B (unit) and K (unit/√s)."""
    dt = 1.0 / sample_rate_hz
    y = rng.normal(0.0, n_density * np.sqrt(sample_rate_hz), (n, axes))
    if bias_instability > 0:
        v = _bank_variance(bias_instability)
        for tc in CORRELATION_TIMES_S:
            phi = np.exp(-dt / tc)
            w = rng.normal(0.0, np.sqrt(v * (1.0 - phi ** 2)), (n, axes))
            start = rng.normal(0.0, np.sqrt(v), axes)
            y += lfilter([1.0], [1.0, -phi], w, axis=0, zi=(phi * start)[None, :])[0]
    if rate_random_walk > 0:
        y += np.cumsum(rng.normal(0.0, rate_random_walk * np.sqrt(dt), (n, axes)), axis=0)
    return y
