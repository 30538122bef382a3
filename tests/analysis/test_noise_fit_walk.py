"""When K is a number and when a bound: the +½ line judged from the fitted curve, not from its last τ.

Synthetic hours at 10 Hz from tests/analysis/synthetic_noise.py (white noise, a flicker bank, a random
walk, each of known size; nothing from the code under test). Issue 14's gyro: N 0.01 °/s/√Hz, B 0.004 °/s
and K 2e-5 °/s/√s, whose +½ line would cross the floor only after 3·(0.664·B/K)² ≈ 53,000 s: an hour cannot
measure that K, and every K reported for it must be an upper bound at or above 2e-5.
"""

import numpy as np
import pytest

from bench.analysis.allan import overlapping_adev
from bench.analysis.noise_fit import WALK_EVIDENCE, fit_noise_terms, octave_indices
from tests.analysis.synthetic_noise import rate_noise

N_DPS_RTHZ, B_DPS, K_DPS_RTS = 0.01, 0.004, 2e-5
FLOOR_DPS = 0.664 * B_DPS  # IEEE Std 952 Table C.1: flicker's Allan floor is 0.664·B
FS_HZ, HOUR_S = 10.0, 3600.0


def _hour(seed):
    rate = rate_noise(int(HOUR_S * FS_HZ), FS_HZ, N_DPS_RTHZ, B_DPS, K_DPS_RTS, np.random.default_rng(seed))
    adev = overlapping_adev(rate, FS_HZ)
    return adev, fit_noise_terms(adev, HOUR_S)


@pytest.mark.parametrize(("seed", "axis"), [(12, 1), (46, 2)])
def test_a_chance_upturn_at_the_last_taus_is_reported_as_a_bound(seed, axis):
    """The case the CLI met (K measured at 21 × the truth): a flat hour whose last τ read well above the floor
    by chance. The rule this replaced measured K on these two axes at 18 and 19 × the truth."""
    adev, terms = _hour(seed)
    t = terms[axis]
    white_sq = N_DPS_RTHZ ** 2 / adev.tau_s[-1]
    assert adev.lower[-1, axis] ** 2 - white_sq > 1.7 * FLOOR_DPS ** 2  # the case: the last τ is well above
    assert t.rate_random_walk_rise_tau_s < HOUR_S / 10  # and the fit alone would put the rise in the hour
    assert t.rate_random_walk_is_upper_bound and t.rate_random_walk >= K_DPS_RTS
    assert t.rate_random_walk_evidence < WALK_EVIDENCE
    assert t.bias_instability == pytest.approx(B_DPS, rel=0.25)


def test_flicker_alone_seldom_shows_the_evidence_of_a_random_walk():
    """Over 60 hours (180 axes) of issue 14's gyro, the +½ line's statistic stays below the threshold on at
    least 99 % of the axes, and its 99th percentile is about 1.8 × that of the ½χ²₁ of independent points
    (5.4): the octave-spaced τ are only a little correlated. 1 % is the upper end: 2 of 1,800 reached it."""
    evidence, measured = [], 0
    for seed in range(500, 560):
        for t in _hour(seed)[1]:
            evidence.append(t.rate_random_walk_evidence)
            measured += not t.rate_random_walk_is_upper_bound
    assert measured <= 2
    assert 5.0 < np.percentile(evidence, 99) < 16.0
    assert np.median(evidence) < 1.0  # most flat curves want no +½ term at all


def test_a_random_walk_rising_at_a_160th_of_the_hour_is_measured_on_every_axis():
    k = FLOOR_DPS * np.sqrt(3.0 / (HOUR_S / 160))  # τ_rise = 22.5 s
    for seed in (61, 62, 63):
        rate = rate_noise(int(HOUR_S * FS_HZ), FS_HZ, N_DPS_RTHZ, B_DPS, k, np.random.default_rng(seed))
        for t in fit_noise_terms(overlapping_adev(rate, FS_HZ), HOUR_S):
            assert not t.rate_random_walk_is_upper_bound and t.rate_random_walk_evidence > 3 * WALK_EVIDENCE
            assert t.rate_random_walk == pytest.approx(k, rel=0.5)


def test_octave_indices_run_down_from_the_longest_tau_at_most_half_apart():
    tau = np.array([1.0, 1.3, 2.0, 2.6, 3.2, 5.0, 6.4, 9.0, 12.8])
    picked = octave_indices(tau)
    assert picked.tolist() == [1, 4, 6, 8]  # 12.8, then the longest ≤ 6.4, ≤ 3.2 and ≤ 1.6
    assert np.all(tau[picked[1:]] / tau[picked[:-1]] >= 2.0)


def test_the_floor_is_the_fitted_one_where_the_walk_rises_before_the_white_noise_falls_to_it():
    """A random walk rising at a 160th of the hour (22.5 s) crosses the floor about where the white noise
    meets it (14 s): the curve never sits on its floor, and its minimum holds all three lines. The fitted
    floor reads B within ±25 % on at least 90 % of axes (the minimum, read there before, on 69 %)."""
    k = FLOOR_DPS * np.sqrt(3.0 / (HOUR_S / 160))
    ratios, minimum = [], []
    for seed in range(70, 90):
        rate = rate_noise(int(HOUR_S * FS_HZ), FS_HZ, N_DPS_RTHZ, B_DPS, k, np.random.default_rng(seed))
        for t in fit_noise_terms(overlapping_adev(rate, FS_HZ), HOUR_S):
            ratios.append(t.bias_instability / B_DPS)
            minimum.append(t.curve_minimum_bias_instability / B_DPS)
    ratios = np.array(ratios)
    assert np.mean(np.abs(ratios - 1.0) <= 0.25) >= 0.90
    assert np.median(ratios) == pytest.approx(1.0, abs=0.08)
    assert np.median(minimum) > 1.2  # the case: the curve's minimum is well above the floor
