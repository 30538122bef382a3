"""Error statistics of an attitude study: what the report states and the benchmark prints."""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.stats import chi2

from bench.simulation.attitude_study import StudyResult

DEG = np.pi / 180
SETTLE_FRACTION = 0.2  # the first fifth of a run is the filter's convergence and left out of "settled"


def settled_from(result: StudyResult) -> int:
    return int(len(result.t_s) * SETTLE_FRACTION)


def nees_band(runs: int, dof: int = 6, probability: float = 0.95) -> tuple[float, float]:
    """Two-sided band of the run-averaged NEES: χ²(runs·dof)/runs at (1 ± p)/2."""
    lo, hi = chi2.ppf([(1 - probability) / 2, (1 + probability) / 2], runs * dof) / runs
    return float(lo), float(hi)


def study_statistics(result: StudyResult) -> dict[str, Any]:
    k0 = settled_from(result)
    att = result.attitude_error_rad()[:, k0:]
    att_sigma = result.attitude_sigma_rad()[:, k0:]
    rate = result.rate_error_rad_s()[:, max(k0, 1):]
    rate_sigma = result.rate_sigma_rad_s()[:, max(k0, 1):]
    vi = result.measurements.vector_index
    quest = result.quest_error_rad()[:, vi >= k0]
    quest_sigma = np.sqrt(np.diagonal(result.quest_covariance[:, vi >= k0], axis1=-2, axis2=-1))
    bias_err = result.bias_error_rad_s()[:, -1]
    nees = result.nees()
    runs = nees.shape[0]
    lo, hi = nees_band(runs)
    anees = nees.mean(axis=0)
    return {
        "runs": runs,
        "settled_after_s": float(result.t_s[k0]),
        "ekf_attitude_rms_deg": (np.sqrt((att ** 2).mean(axis=(0, 1))) / DEG).tolist(),
        "ekf_attitude_max_deg": float(np.max(np.linalg.norm(att, axis=-1)) / DEG),
        "ekf_attitude_within_3_sigma": float(np.mean(np.abs(att) <= 3 * att_sigma)),
        "ekf_rate_rms_deg_s": (np.sqrt((rate ** 2).mean(axis=(0, 1))) / DEG).tolist(),
        "ekf_rate_within_3_sigma": float(np.mean(np.abs(rate) <= 3 * rate_sigma)),
        "quest_attitude_rms_deg": (np.sqrt((quest ** 2).mean(axis=(0, 1))) / DEG).tolist(),
        "quest_attitude_within_3_sigma": float(np.mean(np.abs(quest) <= 3 * quest_sigma)),
        "final_bias_error_deg_s": (np.sqrt((bias_err ** 2).mean(axis=0)) / DEG).tolist(),
        "mean_nees": float(nees.mean()),
        "nees_band_95": [lo, hi],
        "nees_steps_in_band": float(np.mean((anees >= lo) & (anees <= hi))) if runs > 1 else None,
    }
