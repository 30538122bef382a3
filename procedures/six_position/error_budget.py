"""The six-position calibration's error budget: what noise, the jig and temperature leave in its result.

A six-position fit assumes that each position puts gravity exactly along ±X, ±Y or ±Z and that the offsets
hold still while the positions are captured. None holds exactly, and the fit's residuals show little of it:
a face of the jig tilted by α moves gravity by α, and the fit takes most of that into the matrix (as a
misalignment) and the offsets, where it biases the calibration unseen. So the budget is worked out from what each source
can do, by propagating it through the same 12-parameter fit (calibrated_g = M · raw + o, least squares over
the positions' means; the LS solution is linear in the expected vectors, and locally in the means):

- noise: each position's mean is uncertain by the standard error its capture's own autocorrelation gives
  (:func:`bench.analysis.correlated_mean.mean_standard_error`, honest for noise correlated from sample to
  sample, as a DLPF'd sensor's is, and the same the fit states: its ``offset_std_error``);
- jig: a jig whose faces are square to ±δ (the station's ``[jig] face_accuracy_deg``) tilts each position's
  gravity about the two axes perpendicular to it, each tilt independent and uniform in ±δ (standard
  uncertainty δ/√3, GUM's rectangular distribution);
- temperature: the offsets drift by the datasheet's ±1.5 mg/°C (PS-MPU-9250A-01 §3.2, "Zero-G Level Change
  vs. Temperature") over the spread of die temperatures across the positions (each axis' coefficient uniform
  in ±1.5 mg/°C); the calibration holds at the positions' mean temperature.

Each source gives the standard uncertainty of the offsets (mg, per axis) and of a calibrated 1 g reading (mg,
the largest over the six positions' directions); the sources are combined as a root sum of squares.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from bench.analysis.correlated_mean import mean_standard_error

ACCEL_TEMPCO_MG_PER_C = 1.5  # PS-MPU-9250A-01 §3.2: zero-g level change vs. temperature, ±1.5 mg/°C
RECTANGULAR = 1.0 / np.sqrt(3.0)  # standard uncertainty per half-width of a uniform distribution


def _fit(means: np.ndarray, expected: np.ndarray) -> np.ndarray:
    """P (4, 3) with calibrated = [raw, 1] · P: the 12 parameters by least squares over the positions."""
    design = np.column_stack([means, np.ones(len(means))])
    return np.linalg.lstsq(design, expected, rcond=None)[0]


def _effect(p0: np.ndarray, p1: np.ndarray, means: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The change a perturbed fit makes: in the offsets (g) and in the reading of each position (g, |Δ|)."""
    design = np.column_stack([means, np.ones(len(means))])
    change = design @ (p1 - p0)
    return p1[3] - p0[3], np.linalg.norm(change, axis=1)


def _propagate(means: np.ndarray, expected: np.ndarray, perturbations) -> dict[str, object]:
    """Root sum of squares of the effects of independent one-sigma perturbations (Δmeans, Δexpected): per
    offset axis, and per position's reading, of which the largest is stated."""
    p0 = _fit(means, expected)
    offsets, readings = np.zeros(3), np.zeros(len(means))
    for d_means, d_expected in perturbations:
        d_offset, d_reading = _effect(p0, _fit(means + d_means, expected + d_expected), means)
        offsets += d_offset ** 2
        readings += d_reading ** 2
    return {"offset_mg": (np.sqrt(offsets) * 1000.0).tolist(),
            "reading_mg": float(np.sqrt(readings.max()) * 1000.0)}


def _perpendiculars(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors perpendicular to ``v`` and to each other: the axes a face's tilt turns ``v`` about."""
    helper = np.eye(3)[int(np.argmin(np.abs(v)))]
    a = np.cross(v, helper)
    a /= np.linalg.norm(a)
    return a, np.cross(v, a) / np.linalg.norm(v)


def _noise(counts: Sequence[np.ndarray], means: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    out = []
    for p, c in enumerate(counts):
        sigma = mean_standard_error(np.asarray(c, float))
        for axis in range(3):
            d = np.zeros_like(means)
            d[p, axis] = sigma[axis]
            out.append((d, np.zeros_like(means)))
    return out


def _jig(expected: np.ndarray, accuracy_deg: float) -> list[tuple[np.ndarray, np.ndarray]]:
    sigma_rad = np.radians(accuracy_deg) * RECTANGULAR
    out = []
    for p, e in enumerate(expected):
        for axis in _perpendiculars(e):
            d = np.zeros_like(expected)
            d[p] = sigma_rad * np.cross(axis, e)  # a small turn of e about the axis
            out.append((np.zeros_like(expected), d))
    return out


def _temperature(temperatures_c: np.ndarray, means: np.ndarray, lsb_per_g: float):
    sigma_counts_per_c = ACCEL_TEMPCO_MG_PER_C * RECTANGULAR * 1e-3 * lsb_per_g
    out = []
    for axis in range(3):
        d = np.zeros_like(means)
        d[:, axis] = sigma_counts_per_c * (temperatures_c - temperatures_c.mean())
        out.append((d, np.zeros_like(means)))
    return out


def error_budget(counts: Sequence[np.ndarray], expected_g: Sequence[Sequence[float]],
                 temperatures_c: Sequence[float], lsb_per_g: float,
                 jig_accuracy_deg: float | None) -> dict[str, object]:
    """The budget from each position's raw counts (n, 3), expected reading (g) and mean die temperature (°C);
    the jig's term only when its accuracy is stated (None: "not stated", and left out of the total)."""
    means = np.array([np.asarray(c, float).mean(axis=0) for c in counts])
    expected = np.asarray(expected_g, dtype=float)
    temps = np.asarray(temperatures_c, dtype=float)
    sources = {"noise": _propagate(means, expected, _noise(counts, means)),
               "temperature": _propagate(means, expected, _temperature(temps, means, lsb_per_g))}
    if jig_accuracy_deg is not None:
        sources["jig"] = _propagate(means, expected, _jig(expected, jig_accuracy_deg))
    combined = {"offset_mg": np.sqrt(sum(np.square(s["offset_mg"]) for s in sources.values())).tolist(),
                "reading_mg": float(np.sqrt(sum(s["reading_mg"] ** 2 for s in sources.values())))}
    return {"sources": sources, "combined": combined, "jig_accuracy_deg": jig_accuracy_deg,
            "tempco_mg_per_c": ACCEL_TEMPCO_MG_PER_C,
            "temperature_span_c": float(temps.max() - temps.min()) if len(temps) else 0.0,
            "reference_temperature_c": float(temps.mean()) if len(temps) else None}
