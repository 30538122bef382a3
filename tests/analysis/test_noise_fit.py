"""N, B and K read off the Allan deviation of synthetic series whose terms the test chose."""

from dataclasses import replace

import numpy as np
import pytest

from bench.analysis.allan import edf_overlapping, overlapping_adev
from bench.analysis.noise_fit import fit_noise_terms, rate_noise_edf
from tests.analysis.synthetic_noise import rate_noise

N_DPS_RTHZ, B_DPS = 0.01, 0.004  # the datasheet-class figures of issue 14's profile


def _terms(n, fs, k, seed, axes=3):
    rate = rate_noise(n, fs, N_DPS_RTHZ, B_DPS, k, np.random.default_rng(seed), axes=axes)
    return fit_noise_terms(overlapping_adev(rate, fs), n / fs)


@pytest.mark.parametrize("seed", [11, 12, 13])
def test_an_hour_recovers_n_and_b_and_bounds_k_from_above(seed):
    k = 2e-5  # its slope would rise above the floor only after 3·(0.664·B/K)² ≈ 53,000 s
    for terms in _terms(360_000, 100.0, k, seed):
        assert terms.angle_random_walk == pytest.approx(N_DPS_RTHZ, rel=0.05)
        assert terms.bias_instability == pytest.approx(B_DPS, rel=0.25)
        assert terms.rate_random_walk_is_upper_bound and terms.rate_random_walk >= k
        assert terms.rate_random_walk_sigma == 0.0
        assert 0 < terms.angle_random_walk_sigma < 0.01 * N_DPS_RTHZ
        assert 0 < terms.bias_instability_sigma < 0.3 * B_DPS
        assert not terms.bias_instability_is_upper_bound  # an hour reaches this floor: B is a number


K_RISING = 0.664 * B_DPS * np.sqrt(3 / 1000.0)  # its +½ line crosses the floor at τ_rise = 1000 s


def test_a_random_walk_seen_for_forty_times_its_rise_is_measured():
    measured = []
    for seed in (21, 22, 23, 24):
        for terms in _terms(400_000, 10.0, K_RISING, seed):  # 40,000 s
            assert terms.angle_random_walk == pytest.approx(N_DPS_RTHZ, rel=0.05)
            assert terms.bias_instability == pytest.approx(B_DPS, rel=0.25)
            if terms.rate_random_walk_is_upper_bound:
                assert terms.rate_random_walk >= K_RISING
            else:
                measured.append(terms.rate_random_walk / K_RISING)
                assert terms.rate_random_walk_rise_tau_s < 4000.0 and terms.rate_random_walk_sigma > 0
    assert len(measured) >= 6  # of 12 axes (60 to 85 % pass the "seen" rule at forty rises, depending on seeds)
    assert np.median(measured) == pytest.approx(1.0, abs=0.2)
    assert np.all(np.abs(np.array(measured) - 1.0) < 0.55)


def test_a_capture_shorter_than_ten_rises_reports_k_as_a_bound_that_holds():
    for seed in (31, 32):
        for terms in _terms(80_000, 10.0, K_RISING, seed):  # 8,000 s: the rise is at 1000 s
            assert terms.rate_random_walk_is_upper_bound and terms.rate_random_walk >= K_RISING


def test_a_curve_still_falling_at_its_end_never_yields_a_k():
    # issue 14's accelerometer: 300 µg/√Hz and 40 µg, so the white noise meets the floor only at (N/F)² ≈ 130 s
    for seed in (41, 42):
        rate = rate_noise(360_000, 100.0, 300.0, 40.0, 0.0, np.random.default_rng(seed))
        for terms in fit_noise_terms(overlapping_adev(rate, 100.0), 3600.0):
            assert terms.rate_random_walk_is_upper_bound
            assert terms.angle_random_walk == pytest.approx(300.0, rel=0.05)
            assert 0.5 * 40.0 < terms.bias_instability < 1.75 * 40.0


def test_white_noise_alone_gives_n_with_a_small_uncertainty():
    rate = rate_noise(200_000, 1000.0, 0.02, 0.0, 0.0, np.random.default_rng(4), axes=2)
    for terms in fit_noise_terms(overlapping_adev(rate, 1000.0), 200.0):
        assert terms.angle_random_walk == pytest.approx(0.02, rel=0.01)
        assert terms.angle_random_walk_sigma == pytest.approx(0.02 / np.sqrt(2 * 0.67 * 200_000), rel=0.2)


@pytest.mark.parametrize("seed", [4, 5, 6, 7])
def test_white_noise_alone_gives_b_only_as_an_upper_bound(seed):
    """A minute of white noise scatters at its last few τ, and a floor fitted there reads a B of about the white
    noise's size with a σ of 13 % (the default unit, whose B is 0, read 0.006..0.009 °/s). The floor's evidence
    (floor_evidence, the deviance it saves over the white line alone) says no floor was seen: B is flagged as a
    bound, as issue 14 says of a K the capture cannot support."""
    rate = rate_noise(6_000, 100.0, N_DPS_RTHZ, 0.0, 0.0, np.random.default_rng(seed), axes=3)  # 60 s
    for terms in fit_noise_terms(overlapping_adev(rate, 100.0), 60.0):
        assert terms.bias_instability_is_upper_bound and terms.bias_instability > 0


@pytest.mark.parametrize("seed", [22, 23])
def test_an_accelerometer_floor_reached_late_in_the_hour_is_still_seen(seed):
    """Issue 14's accelerometer (300 µg/√Hz, B 40 µg): its white line meets the floor only at 130 s, the
    hardest floor an hour has to show, and the floor's evidence still clears the threshold (on 58 of 60 axes
    of seeds 20..39; the other two, whose floor the hour barely shows, read as bounds)."""
    rate = rate_noise(360_000, 100.0, 300.0, 40.0, 0.0, np.random.default_rng(seed), axes=3)
    assert not any(t.bias_instability_is_upper_bound for t in fit_noise_terms(overlapping_adev(rate, 100.0), 3600.0))


def test_a_duration_that_is_not_positive_is_refused():
    r = overlapping_adev(np.random.default_rng(0).normal(size=1000), 10.0)
    with pytest.raises(ValueError, match="positive"):
        fit_noise_terms(r, 0.0)


def test_an_accelerometer_whose_white_noise_still_falls_at_the_end_reads_b_without_bias():
    """Issue 14's accelerometer (300 µg/√Hz, 40 µg: the white line meets the floor only at ≈ 130 s of an hour's
    τ up to 400 s). The curve's plain minimum still holds white noise there and read B 12–19 % high on average;
    the floor read with the white line alone is unbiased. Over 20 hours the median lands within ±10 % of the
    truth, and at least 70 % of the axes within the issue's ±25 % (the EDF-limited spread of one hour's B is
    about ±18 % at 1 σ, so more cannot be asked: benchmarks/noise_accuracy.py prints the figures)."""
    ratios = []
    for seed in range(100, 120):
        rate = rate_noise(36_000, 10.0, 300.0, 40.0, 0.0, np.random.default_rng(seed))
        ratios += [t.bias_instability / 40.0 for t in fit_noise_terms(overlapping_adev(rate, 10.0), 3600.0)]
    ratios = np.array(ratios)
    assert np.median(ratios) == pytest.approx(1.0, abs=0.10)
    assert np.mean(np.abs(ratios - 1.0) <= 0.25) >= 0.70


def test_a_bound_given_for_a_random_walk_the_rule_did_not_accept_still_holds():
    """A random walk rising at a fortieth of an hour is real, but on some axes the hour's last τ happen to read
    low and the rule declines to measure K: the bound given then comes from those low points and must still
    lie above the truth (from each point's one-sided 95 % bound, min over τ, one in eleven of them fell short
    on these seeds)."""
    k = 0.664 * B_DPS * np.sqrt(3.0 / 90.0)  # τ_rise = 90 s
    bounds = []
    for seed in range(100, 120):
        rate = rate_noise(36_000, 10.0, N_DPS_RTHZ, B_DPS, k, np.random.default_rng(seed))
        bounds += [t.rate_random_walk for t in fit_noise_terms(overlapping_adev(rate, 10.0), 3600.0)
                   if t.rate_random_walk_is_upper_bound]
    assert len(bounds) >= 3  # the case arises
    assert min(bounds) >= k


def test_a_long_tau_read_as_phase_noise_does_not_outweigh_the_curve():
    """At the longest τ the noise type comes from the curve's slope, and a steep chance dip reads as flicker
    phase noise (α = +1), whose EDF formula gives hundreds of degrees of freedom where white rate noise, the
    most any of the fit's three terms has, gives about 11 (NIST SP 1065 Table 5). The fit takes at most the
    latter: the inflated point changes nothing."""
    rate = rate_noise(36_000, 10.0, 300.0, 40.0, 0.0, np.random.default_rng(7))
    adev = overlapping_adev(rate, 10.0)
    alpha = adev.alpha.copy()
    alpha[-1] = 1
    inflated = replace(adev, alpha=alpha, edf=edf_overlapping(adev.n_samples + 1, np.round(adev.tau_s * 10.0)[:, None],
                                                              alpha))
    assert inflated.edf[-1, 0] > 10 * adev.edf[-1, 0]  # the case: hundreds against about ten
    capped = rate_noise_edf(inflated)
    assert np.all(capped[-1] < 12.0) and np.all(capped[:-1] == rate_noise_edf(adev)[:-1])
    for plain, odd in zip(fit_noise_terms(adev, 3600.0), fit_noise_terms(inflated, 3600.0), strict=True):
        assert odd.bias_instability == pytest.approx(plain.bias_instability, rel=0.02)
