"""The three noise terms of an inertial sensor read off its Allan deviation (IEEE Std 952 Annex C).

White rate noise gives σ(τ) = N/√τ (a −½ slope; N, the angle random walk, is the line's value at τ = 1 s),
flicker of the bias a floor σ = 0.664·B (B, the bias instability, is the floor over 0.664), and a random
walk of the bias σ(τ) = K·√(τ/3) (a +½ slope; K, the rate random walk, is the line's value at τ = 3 s).
Unit-agnostic: for a rate in °/s, N is in (°/s)/√Hz, B in °/s and K in (°/s)/√s; for g, N is the velocity
random walk in g/√Hz (the caller multiplies by 1e6 for µg).

Independent noises add in Allan variance, so the curve is σ²(τ) = N²/τ + F² + K²τ/3 (F = 0.664·B) over
the τ where the flicker is flat. Per axis:
- The three lines are fitted together to σ² by least squares with non-negative terms, each point weighted
  by its EDF (var σ² ≈ 2σ⁴/EDF), the weights re-evaluated from the model twice. This is how the floor and
  the +½ line are read: where the floor meets either slope the terms add, and a lone minimum of the curve
  would read B high there (by 15–20 % with a random walk rising a decade after the white noise falls) and
  low where one noisy long-τ point dips (EDF about 8 at the longest τ: the minimum over all τ reads B
  10–15 % low on average). ``curve_minimum_bias_instability`` keeps IEEE 952's plain reading (the minimum
  over the τ with at least ``MIN_FLOOR_EDF`` degrees of freedom, over 0.664) beside it, as a cross-check.
  The fitted F is the reading even where the white noise or the random walk still exceeds it at the
  curve's lowest point (the fit separates the lines there; the curve's minimum, which the fit once fell
  back on in that case, holds their share too and read a gyro's B with the walk rising at T/160 0.86..1.74 ×
  the truth, 69 % within ±25 %, against 96 % now); only a fit that finds no floor at all falls back on
  the minimum, an upper estimate. When K turns out to be a bound (below) and the +½ line's evidence is
  below ``FLOOR_WALK_EVIDENCE`` (no random walk in sight: 99 % of flicker-only hours), the floor is fitted
  again with the white line and the floor alone (:func:`_floor_without_walk`): a +½ term the data do not
  support takes a noisy upturn of the longest τ and leaves the floor low, and where the capture ends
  before the white noise has fallen to the floor (an accelerometer of 300 µg/√Hz and 40 µg in an hour:
  they meet at 130 s, the longest τ is 400 s) the split between the floor and the slopes is weakest. The
  white line, fixed by the short τ to a fraction of a per cent, separates the floor without bias; what
  limits B there is the few degrees of freedom of the long τ (about ±18 % at 1 σ for that accelerometer in
  an hour, so ±25 % holds for some 80–88 % of axes). That is the hour's own limit, not the fit's: B by
  maximum likelihood from the periodogram, told the generator's exact flicker spectrum, N and K, spreads
  as much on the same samples (benchmarks/noise_accuracy.py, B_best). Octave-spaced τ alone, which are
  less correlated, read B no better (1σ of ln B 0.207 against 0.205 on 180 accelerometer hours).
- N: the −½ line through the points where white noise dominates (below the floor's τ, the deviation at
  least three times the floor, so the floor adds at most 11 % of the variance there, and a local slope
  within ±0.15 of −½, which leaves out the shortest τ of a low-pass filtered signal): ln N is the
  EDF-weighted mean of ln(σ·√τ) over them, dominated by the shortest τ, whose estimates are the most precise.
- K: the fitted +½ line, read at 3 s. τ_rise = 3·F²/K² is where it crosses the floor. K is a measurement
  only when the capture lasts at least ten times τ_rise (the issue's rule, from the fitted F and K) and the
  fitted lines show the rise, judged on the whole curve rather than on its last point or two: the
  likelihood-ratio statistic of the +½ term (:func:`walk_evidence`: how much the deviance of the octave-spaced
  τ drops when the term is added) reaches ``WALK_EVIDENCE``, and some point past the curve's own (reliable)
  minimum has its lower bound above that minimum's upper bound (so a curve that is still falling, whose
  split between floor and +½ line the fit cannot make, never yields a K). Octave spacing is how the
  correlation of overlapping estimates is treated: neighbours ten to a decade are nearly the same number,
  a factor of two apart they share little, and what they still share makes the statistic about 1.8 times
  the ½χ²₁ of independent points, so the threshold is set from simulation rather than from χ² tables: of
  1,800 synthetic flicker-only hours (no random walk within reach) 2 reach 18 (1 in 900 of 4-h captures),
  where the rule this replaced (some point's one-sided 84 % lower bound past the floor at twice the floor's
  variance) passed 1 in 90, and then gave K at 14–20 × the truth (an upturn of the last two τ, which at
  6–8 and 20–25 degrees of freedom read 1.4–1.7 × the floor by chance; the slow half of a flicker bank
  wanders like a random walk within an hour). Otherwise K is an upper bound: the smallest K for which
  K·√(τ/3) stays at or below every point's one-sided 99.5 % upper bound, i.e. min over τ of upper(τ)·√(3/τ)
  (the random walk's own deviation can be no larger than the whole curve), so the bound is never a number
  the data cannot support. The bound is most often asked for exactly when the data read low (a real random
  walk the rule declined), hence 99.5 % and not 95 % (from 95 % a tenth of those fell below the truth);
  about one in a hundred still does, at 0.9 × (synthetic hours, the rise at T/40). On synthetic hours
  with the rise at a fortieth of the capture about 70 % of axes pass the rule and 85 % of those land within
  ±30 % (80 % and 94 % in 4 h); at a 160th all pass, 96 % within ±30 %. The longest τ, a ninth of the
  capture, has 6–8 degrees of freedom, and K's spread there is about ±20 % at 1 σ, so ±30 % on every
  axis is out of reach; at ten rises (the issue's threshold) the +½ line barely leaves the floor by τ = T/9
  and one axis in twenty passes, its K 1.5–2.2 × the truth (a number with the σ it states).

Uncertainties (1 σ when the ADEV's bounds are the default 68.3 %) come from the confidence bounds of the
point that carries each reading (the most precise one in the −½ region for N, the floor's point for B, or
without a +½ term the point that fixes F best, scaled by σ²/F² for the white noise taken off it; the
longest τ for K, with the floor's variance taken off): neighbouring overlapping estimates are strongly
correlated, so combining their EDF as if independent would understate them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from bench.analysis.allan import AllanDeviation, chi_square_bounds, rate_noise_edf

FLOOR_FACTOR = 0.664  # σ floor / B for flicker rate noise: sqrt(2·ln 2/π), IEEE Std 952 Table C.1
MIN_FLOOR_EDF = 30.0  # about ±13 % at 1 σ
WHITE_OVER_FLOOR = 3.0  # the −½ region: σ at least this many times the floor
SLOPE_TOLERANCE = 0.15
BOUND_CONFIDENCE = 0.99  # two-sided: K's upper bound uses each point's one-sided 99.5 % upper bound
K_DURATION_FACTOR = 10.0  # K is measured only when the capture lasts this many times τ_rise
WALK_EVIDENCE = 18.0  # walk_evidence needed for a measured K: exceeded by 1 in 1,000 flicker-only hours (see "K")
FLOOR_WALK_EVIDENCE = 10.0  # below it the floor is read without a +½ term: the 99th percentile of flicker alone
K_TAU_S = 3.0
FLOOR_EVIDENCE = 10.0  # floor_evidence below it: no floor seen, B an upper bound (white noise alone exceeds it
# in about 1 capture in 100 at 60 s, none of 90 at 600 s; issue 14's gyro in an hour reads 600..1,100, its
# accelerometer, whose white line meets the floor only at 130 s, 11..98)
FLOOR_UNSEEN_SIGMA = 0.5  # F's relative σ at which F² is within one σ of 0 (σ_F²/F² = 2·σ_F/F)
N_TAU_S = 1.0
FILTER_MEMORY_CYCLES = 10.0  # τ ≥ 10/B: a one-pole's T ≤ 1/(2B) is at most a twentieth of τ there


@dataclass(frozen=True)
class NoiseTerms:
    """One axis's noise terms, in the unit of the analysed rate (see the module docstring)."""

    angle_random_walk: float  # N: unit·√s = unit/√Hz
    angle_random_walk_sigma: float
    bias_instability: float  # B: unit
    bias_instability_sigma: float
    floor_tau_s: float  # τ at which the fitted curve is lowest (the longest τ when it never rises)
    rate_random_walk: float  # K: unit/√s; a bound when rate_random_walk_is_upper_bound
    rate_random_walk_sigma: float  # 0.0 for a bound (a bound has no uncertainty of its own)
    rate_random_walk_is_upper_bound: bool
    rate_random_walk_rise_tau_s: float  # τ at which the +½ line crosses the floor (inf when none is fitted)
    rate_random_walk_evidence: float  # the +½ line's likelihood-ratio statistic (walk_evidence; 0 when none)
    curve_minimum_bias_instability: float  # IEEE 952's plain reading, minimum / 0.664 (a cross-check)
    # No floor seen (floor_evidence below FLOOR_EVIDENCE: white noise alone, as far as the capture shows): the
    # B read is no number the capture supports, only a bound on it, as a K the capture cannot see is.
    bias_instability_is_upper_bound: bool = False


@dataclass(frozen=True)
class _Axis:
    tau: np.ndarray
    dev: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    edf: np.ndarray
    bound_lower: np.ndarray
    bound_upper: np.ndarray

    @property
    def half_width(self) -> np.ndarray:  # relative 1-σ-like uncertainty of each point
        return 0.5 * np.log(self.upper / self.lower)


def fit_noise_terms(adev: AllanDeviation, duration_s: float, bandwidth_hz: float | None = None) -> list[NoiseTerms]:
    """N, B and K of each axis of ``adev``; ``duration_s`` is the capture's length (for the K rule).

    ``bandwidth_hz`` is the bandwidth of the low-pass filter ahead of the samples (the chip's DLPF), when
    known. The filter's memory lowers the deviation at short τ: a one-pole filter of time constant T takes
    about (3T/2τ)·N²/τ off σ² (20 % at τ = 50 ms behind the emulator's 41 Hz filter), which would read N low.
    Given the bandwidth, the τ shorter than ``FILTER_MEMORY_CYCLES``/bandwidth are left out, and the lines are
    fitted with that first-order loss as a fourth term, −D/τ² (D ≥ 0); the next order is below 0.3 % of σ²."""
    if not duration_s > 0:
        raise ValueError(f"The capture's duration must be positive, not {duration_s} s.")
    keep = np.ones(adev.tau_s.shape, bool)
    if bandwidth_hz is not None:
        if not bandwidth_hz > 0:
            raise ValueError(f"The filter's bandwidth must be positive, not {bandwidth_hz} Hz.")
        keep = adev.tau_s >= FILTER_MEMORY_CYCLES / bandwidth_hz
        if np.count_nonzero(keep) < 4:
            raise ValueError("Too few τ values lie beyond the filter's memory to read the noise terms.")
    edf = rate_noise_edf(adev)
    lower, upper = chi_square_bounds(adev.adev, edf, adev.confidence)
    bound_lower, bound_upper = chi_square_bounds(adev.adev, edf, BOUND_CONFIDENCE)
    return [_fit_axis(_Axis(adev.tau_s[keep], adev.adev[keep, a], lower[keep, a], upper[keep, a],
                            edf[keep, a], bound_lower[keep, a], bound_upper[keep, a]), float(duration_s),
                      bandwidth_hz is not None)
            for a in range(adev.adev.shape[1])]


def _fit_axis(ax: _Axis, duration_s: float, filtered: bool) -> NoiseTerms:
    white_sq, floor_sq, walk_slope = fit_variance_lines(ax.tau, ax.dev, ax.edf, filtered)
    floor = float(np.sqrt(floor_sq))
    floor_tau_s = float(np.sqrt(white_sq / walk_slope)) if walk_slope > 0 else float(ax.tau[-1])
    i_floor = int(np.argmin(np.abs(np.log(ax.tau / floor_tau_s))))
    i_reliable = _reliable_minimum(ax.dev, ax.edf)
    no_floor = floor_sq <= 0  # the fit found none: the curve's reliable minimum instead, an upper estimate
    if no_floor:
        floor, floor_sq, i_floor = float(ax.dev[i_reliable]), float(ax.dev[i_reliable]) ** 2, i_reliable
        floor_tau_s = float(ax.tau[i_reliable])
    k, k_sigma, rise_tau_s, evidence, bound = _rate_random_walk(ax, floor_sq, walk_slope, duration_s, i_reliable,
                                                                filtered)
    b_relative_sigma = float(ax.half_width[i_floor])
    if bound and (evidence < FLOOR_WALK_EVIDENCE or no_floor):  # no random walk in sight: white line and floor
        white_sq, floor_sq, floor_tau_s, i_floor, b_relative_sigma = _floor_without_walk(ax, filtered, i_reliable)
        floor = float(np.sqrt(floor_sq))
    n, n_sigma = _angle_random_walk(ax, i_floor, floor)
    if filtered:  # the short τ are gone: N is the fitted white line, which the filter's term keeps unbiased
        n = float(np.sqrt(white_sq))
    b = floor / FLOOR_FACTOR
    return NoiseTerms(angle_random_walk=n, angle_random_walk_sigma=n_sigma,
                      bias_instability=b, bias_instability_sigma=b * b_relative_sigma,
                      floor_tau_s=floor_tau_s, rate_random_walk=k, rate_random_walk_sigma=k_sigma,
                      rate_random_walk_is_upper_bound=bound, rate_random_walk_rise_tau_s=rise_tau_s,
                      rate_random_walk_evidence=evidence,
                      curve_minimum_bias_instability=float(ax.dev[i_reliable] / FLOOR_FACTOR),
                      bias_instability_is_upper_bound=floor_evidence(ax.tau, ax.dev, ax.edf, filtered) < FLOOR_EVIDENCE)


def _floor_without_walk(ax: _Axis, filtered: bool, i_reliable: int) -> tuple[float, float, float, int, float]:
    """(N², F², floor's τ, the index of the point that carries F, F's relative σ) from σ² = N²/τ + F² alone.

    A +½ term the data do not support still takes what it can: a noisy upturn of the longest τ goes into it
    and the floor comes out low, and where the white noise has not yet fallen to the floor (an accelerometer
    of 300 µg/√Hz and 40 µg in an hour) the fit cannot tell the floor from the slopes and the curve's plain
    minimum, which still holds white noise, reads B high (by 12 % on average there). Without the +½ term the
    white line, fixed by the short τ to a fraction of a per cent, is what separates the floor: unbiased there.
    F's σ is that of the point that determines it best, its deviation's relative σ scaled by σ²/F² (the white
    noise taken off a point leaves the floor's share of its uncertainty larger). A floor within one σ of 0
    (F's relative σ at least ``FLOOR_UNSEEN_SIGMA``: white noise alone, as far as the capture shows) is no
    reading, and B is the plain minimum over 0.664 instead, an upper estimate."""
    white_sq, floor_sq, _ = fit_variance_lines(ax.tau, ax.dev, ax.edf, filtered, walk=False)
    if floor_sq > 0:
        relative = ax.half_width * ax.dev ** 2 / floor_sq
        i_floor = int(np.argmin(relative))
        if relative[i_floor] < FLOOR_UNSEEN_SIGMA:
            return white_sq, floor_sq, float(ax.tau[-1]), i_floor, float(relative[i_floor])
    return white_sq, float(ax.dev[i_reliable]) ** 2, float(ax.tau[i_reliable]), i_reliable, \
        float(ax.half_width[i_reliable])


def fit_variance_lines(tau: np.ndarray, dev: np.ndarray, edf: np.ndarray, filtered: bool = False,
                       walk: bool = True) -> tuple[float, float, float]:
    """(N², F², K²/3): the non-negative least-squares fit of σ² = N²/τ + F² + (K²/3)·τ, EDF-weighted, with a
    filter's first-order loss −D/τ² as a fourth term when ``filtered`` (see :func:`fit_noise_terms`); without
    the +½ term (K = 0) when not ``walk``."""
    coef, _ = _fit_lines(tau, dev, edf, filtered, walk)
    return float(coef[0]), float(coef[1]), float(coef[2])


def _fit_lines(tau: np.ndarray, dev: np.ndarray, edf: np.ndarray, filtered: bool,
               walk: bool, floor: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The coefficients of :func:`fit_variance_lines` (with D, when ``filtered``; without the floor when not
    ``floor``) and the design they multiply."""
    columns = [1.0 / tau, np.ones_like(tau) if floor else np.zeros_like(tau)] \
        + ([tau] if walk else [np.zeros_like(tau)]) \
        + ([-1.0 / tau**2] if filtered else [])
    design = np.stack(columns, axis=1)
    target = dev ** 2
    model = target
    coef = np.zeros(design.shape[1])
    for _ in range(3):  # weights from the data first, then twice from the model (the data's own noise biases them)
        w = np.sqrt(edf / 2.0) / np.maximum(model, np.finfo(float).tiny)
        scale = np.max(np.abs(design * w[:, None]), axis=0)  # columns of comparable size for NNLS
        scale[scale == 0] = 1.0
        coef, _ = nnls(design * w[:, None] / scale, target * w)
        coef = coef / scale
        model = design @ coef
    return coef, design


def octave_indices(tau: np.ndarray) -> np.ndarray:
    """Indices of the τ at most half apart, counted down from the longest (which is always one of them)."""
    keep = [tau.size - 1]
    for i in range(tau.size - 2, -1, -1):
        if tau[i] <= 0.5 * tau[keep[-1]] * (1.0 + 1e-9):
            keep.append(i)
    return np.array(keep[::-1], dtype=np.int64)


def walk_evidence(tau: np.ndarray, dev: np.ndarray, edf: np.ndarray, filtered: bool = False) -> float:
    """How much better the octave-spaced τ fit with the +½ line than without it: the drop in deviance.

    Each Allan variance estimate is taken as ν/χ²_ν-distributed about the model (ν its EDF, the same law the
    confidence bounds use), so a fit's deviance is Σ ν·(r − 1 − ln r) with r = σ̂²/model; the drop when the
    +½ term is added is a likelihood-ratio statistic, weighed over every octave past the floor at once, not
    one point's bound. Octave spacing keeps the estimates little correlated; what correlation is left makes
    the statistic about 1.8 times the independent points' ½χ²₁ (see ``WALK_EVIDENCE``)."""
    o = octave_indices(tau)
    if o.size < 4:  # three or four lines need more points than they have terms
        return 0.0
    t, d, e = tau[o], dev[o], edf[o]
    return _deviance(t, d, e, filtered, walk=False) - _deviance(t, d, e, filtered, walk=True)


def floor_evidence(tau: np.ndarray, dev: np.ndarray, edf: np.ndarray, filtered: bool = False) -> float:
    """How much better the octave-spaced τ fit with a floor than with the white line alone (no +½ line in
    either): the drop in deviance, as :func:`walk_evidence` weighs the +½ line. A short capture of white noise
    scatters at its last few τ, and a floor fitted there reads a B of the white noise's size with a small σ."""
    o = octave_indices(tau)
    if o.size < 3:
        return 0.0
    t, d, e = tau[o], dev[o], edf[o]
    return _deviance(t, d, e, filtered, walk=False, floor=False) - _deviance(t, d, e, filtered, walk=False)


def _deviance(tau: np.ndarray, dev: np.ndarray, edf: np.ndarray, filtered: bool, walk: bool,
              floor: bool = True) -> float:
    coef, design = _fit_lines(tau, dev, edf, filtered, walk, floor)
    ratio = dev ** 2 / np.maximum(design @ coef, np.finfo(float).tiny)
    return float(np.sum(edf * (ratio - 1.0 - np.log(ratio))))


def _reliable_minimum(dev: np.ndarray, edf: np.ndarray) -> int:
    """Index of the minimum among the well-determined points (all points when none is)."""
    reliable = edf >= MIN_FLOOR_EDF
    return int(np.argmin(np.where(reliable, dev, np.inf) if reliable.any() else dev))


def _angle_random_walk(ax: _Axis, i_floor: int, floor: float) -> tuple[float, float]:
    """N and its σ from the −½ region (the module docstring says which points)."""
    slope = np.gradient(np.log(ax.dev), np.log(ax.tau)) if ax.tau.size >= 2 else np.full(ax.tau.shape, -0.5)
    region = ((np.arange(ax.tau.size) < i_floor) & (ax.dev >= WHITE_OVER_FLOOR * floor)
              & (np.abs(slope + 0.5) <= SLOPE_TOLERANCE))
    if not region.any():  # no white-dominated stretch: read the shortest τ (an upper estimate of N)
        region = np.zeros(ax.tau.shape, dtype=bool)
        region[0] = True
    w = ax.edf[region]
    n = float(np.exp(np.sum(w * (np.log(ax.dev[region]) + 0.5 * np.log(ax.tau[region] / N_TAU_S))) / np.sum(w)))
    best = np.flatnonzero(region)[np.argmax(w)]
    return n, float(n * ax.half_width[best])


def _rate_random_walk(ax: _Axis, floor_sq: float, walk_slope: float, duration_s: float, i_minimum: int,
                      filtered: bool) -> tuple[float, float, float, float, bool]:
    """(K, σ_K, τ_rise, the evidence for the +½ line, is_upper_bound) by the rule of the module docstring."""
    rise_tau_s = float(floor_sq / walk_slope) if walk_slope > 0 else float("inf")  # K²τ/3 = F²
    evidence = walk_evidence(ax.tau, ax.dev, ax.edf, filtered) if walk_slope > 0 else 0.0
    past_minimum = ax.tau > ax.tau[i_minimum]  # the curve itself climbs out of its own minimum
    climbs = bool(np.any(ax.lower[past_minimum] > ax.upper[i_minimum]))
    if walk_slope > 0 and duration_s >= K_DURATION_FACTOR * rise_tau_s and evidence >= WALK_EVIDENCE and climbs:
        k = float(np.sqrt(3.0 * walk_slope))
        k_hi = np.sqrt(3.0 * max(ax.upper[-1] ** 2 - floor_sq, 0.0) / ax.tau[-1])
        k_lo = np.sqrt(3.0 * max(ax.lower[-1] ** 2 - floor_sq, 0.0) / ax.tau[-1])
        return k, float(0.5 * (k_hi - k_lo)), rise_tau_s, evidence, False
    return float(np.min(ax.bound_upper * np.sqrt(K_TAU_S / ax.tau))), 0.0, rise_tau_s, evidence, True
