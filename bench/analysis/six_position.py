"""The seed's accelerometer calibration from six static positions (its Table 1).

The model (seed, "Example: Calibrating the accelerometer") maps raw counts to
calibrated acceleration in g with 12 parameters ACC10..ACC33:

    [Ax1 Ay1 Az1] = [Ax Ay Az 1] · X,   X = [[ACC11 ACC21 ACC31],
                                             [ACC12 ACC22 ACC32],
                                             [ACC13 ACC23 ACC33],
                                             [ACC10 ACC20 ACC30]]

and X is found by least squares, X = (wᵀw)⁻¹ wᵀ Y, where each row of w is a
raw sample [Ax Ay Az 1] and each row of Y the known normalised gravity
reading of the position it was taken at (the seed's Table 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.analysis.correlated_mean import mean_standard_error


@dataclass(frozen=True)
class Position:
    key: str  # the axis that points up, away from the Earth, and so reads +1 g: "+Z up"
    seed_label: str  # the row's name in the seed's Table 1
    expected_g: tuple[float, float, float]  # the seed's Table 1 reading, normalised

    @property
    def up_axis(self) -> str:
        return self.key.split()[0]


# In the seed's Table 1 order. Table 1 names a row by the axis the sign convention
# calls "down" and lists +1 g for it; physically that is the axis pointing up (an
# accelerometer at rest senses the reaction to gravity), which is how the bench
# names and prompts the positions.
POSITIONS: tuple[Position, ...] = (
    Position("+Z up", "Z_b down", (0.0, 0.0, 1.0)),
    Position("-Z up", "Z_b up", (0.0, 0.0, -1.0)),
    Position("+Y up", "Y_b down", (0.0, 1.0, 0.0)),
    Position("-Y up", "Y_b up", (0.0, -1.0, 0.0)),
    Position("+X up", "X_b down", (1.0, 0.0, 0.0)),
    Position("-X up", "X_b up", (-1.0, 0.0, 0.0)),
)
POSITIONS_BY_KEY = {p.key: p for p in POSITIONS}
AXES = "xyz"


@dataclass(frozen=True)
class SixPositionCalibration:
    """calibrated_g = matrix · raw_counts + offset, with standard errors of each parameter."""

    matrix: np.ndarray  # (3, 3) g per count: [[ACC11 ACC12 ACC13], ...]
    offset: np.ndarray  # (3,) g: [ACC10, ACC20, ACC30]
    matrix_std_error: np.ndarray  # (3, 3)
    offset_std_error: np.ndarray  # (3,)
    residual_rms_g: np.ndarray  # (3,) RMS of the per-sample fit residual, per output axis
    samples: int

    @property
    def seed_x(self) -> np.ndarray:
        """The parameters laid out as the seed's 4x3 matrix X."""
        return np.vstack([self.matrix.T, self.offset])

    def apply(self, raw_counts: np.ndarray) -> np.ndarray:
        """Calibrated acceleration in g for raw counts of shape (..., 3)."""
        return np.asarray(raw_counts, dtype=float) @ self.matrix.T + self.offset

    def response(self) -> np.ndarray:
        """K = matrix⁻¹ in counts per g: the raw response to a unit specific force on each axis."""
        return np.linalg.inv(self.matrix)

    def zero_g_offset_counts(self) -> np.ndarray:
        """The raw reading at zero specific force, in counts (solves matrix · raw + offset = 0)."""
        return -np.linalg.solve(self.matrix, self.offset)


MIN_CAPTURE_SAMPLES = 8  # a run of equal expected readings shorter than this is not a capture (see fit)


def fit(raw_counts: np.ndarray, expected_g: np.ndarray) -> SixPositionCalibration:
    """Least-squares fit of the 12 parameters from raw samples and their positions' readings.

    ``raw_counts`` (n, 3) are individual samples (or per-position means), ``expected_g``
    (n, 3) the normalised gravity reading each was taken at. Every sample is a row
    of w, so the result equals the fit of the means weighted by sample count (up to
    the samples' scatter about their means, ~10⁻⁶ of wᵀw).

    The standard errors are those of the fit of the means. Each run of consecutive
    rows with the same expected reading is one capture, its rows in time order;
    behind the DLPF its samples are correlated, so each capture's mean is uncertain
    by the standard error its own autocorrelation gives
    (:func:`bench.analysis.correlated_mean.mean_standard_error`), and that is
    propagated through the fit (:func:`_propagated_std`). When a run is shorter
    than ``MIN_CAPTURE_SAMPLES`` (per-position means, say) the rows are taken as
    independent and the standard errors come from their scatter about the fit.
    """
    raw = np.asarray(raw_counts, dtype=float)
    y = np.asarray(expected_g, dtype=float)
    if raw.ndim != 2 or raw.shape[1] != 3 or y.shape != raw.shape:
        raise ValueError("raw_counts and expected_g must both have shape (n, 3)")
    w = np.hstack([raw, np.ones((len(raw), 1))])
    # Centre and scale the columns: counts are ~1e4 and the constant column is 1, so
    # wᵀw is badly scaled; the solution is the same X = (wᵀw)⁻¹ wᵀ Y.
    scale = np.maximum(np.abs(w).max(axis=0), 1.0)
    ws = w / scale
    wtw = ws.T @ ws
    if np.linalg.cond(wtw) > 1e12:
        raise ValueError("the samples do not span the three axes: at least four distinct positions are needed")
    xs = np.linalg.solve(wtw, ws.T @ y)
    x = xs / scale[:, None]
    residual = y - w @ x
    cov_unit = np.linalg.inv(wtw) / np.outer(scale, scale)  # (wᵀw)⁻¹ in the unscaled parameters
    runs = capture_runs(y)
    if min(stop - start for start, stop in runs) >= MIN_CAPTURE_SAMPLES:
        std = _propagated_std(raw, residual, x, cov_unit, runs)
    else:
        dof = max(len(raw) - 4, 1)
        sigma2 = (residual ** 2).sum(axis=0) / dof  # per output axis
        std = np.sqrt(np.outer(np.diag(cov_unit), sigma2))  # (4, 3) like X
    return SixPositionCalibration(
        matrix=x[:3].T.copy(),
        offset=x[3].copy(),
        matrix_std_error=std[:3].T.copy(),
        offset_std_error=std[3].copy(),
        residual_rms_g=np.sqrt((residual ** 2).mean(axis=0)),
        samples=len(raw),
    )


def capture_runs(expected_g: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of each run of consecutive rows with the same expected reading: one capture each."""
    changes = np.flatnonzero(np.any(np.diff(expected_g, axis=0) != 0.0, axis=1)) + 1
    edges = [0, *changes.tolist(), len(expected_g)]
    return list(zip(edges[:-1], edges[1:], strict=True))


def _propagated_std(raw: np.ndarray, residual: np.ndarray, x: np.ndarray, cov_unit: np.ndarray,
                    runs: list[tuple[int, int]]) -> np.ndarray:
    """(4, 3) standard errors of X when each capture's mean is uncertain by its correlated standard error.

    Moving every sample of capture g (n_g rows, mean w̄_g = [m̄_g, 1], mean residual r̄_g) by δ along a raw
    axis changes X = (wᵀw)⁻¹ wᵀY, to first order, by n_g (wᵀw)⁻¹ ([δ, 0] r̄_gᵀ − w̄_g (M δ)ᵀ), M = X[:3]ᵀ.
    The captures' errors are independent, and so (an assumption: the axes' noise is) are the raw axes' within
    a capture; the variances add.
    """
    matrix = x[:3].T
    variance = np.zeros_like(x)
    for start, stop in runs:
        n = stop - start
        mean_row = np.append(raw[start:stop].mean(axis=0), 1.0)
        mean_residual = residual[start:stop].mean(axis=0)
        sigma = mean_standard_error(raw[start:stop])  # (3,) counts
        for axis in range(3):
            shift = np.zeros(4)
            shift[axis] = sigma[axis]
            change = n * cov_unit @ (np.outer(shift, mean_residual) - np.outer(mean_row, matrix @ shift[:3]))
            variance += change ** 2
    return np.sqrt(variance)


@dataclass(frozen=True)
class SensorFigures:
    """The unit's error terms read back from a calibration, in datasheet terms.

    With raw = S · K · f + S · offset (K = diag(1 + scale_error) · misalignment,
    S the nominal sensitivity), K's diagonal gives the sensitivity error and its
    off-diagonal terms, relative to the diagonal, the cross-axis sensitivity.
    """

    zero_g_offset_mg: np.ndarray  # (3,)
    sensitivity_error_pct: np.ndarray  # (3,)
    cross_axis_pct: np.ndarray  # (3, 3), zero diagonal: [i, j] is axis i's response to 1 g on j


def sensor_figures(cal: SixPositionCalibration, nominal_lsb_per_g: float) -> SensorFigures:
    k = cal.response() / nominal_lsb_per_g
    diag = np.diag(k)
    cross = k / diag[:, None]
    np.fill_diagonal(cross, 0.0)
    return SensorFigures(
        zero_g_offset_mg=cal.zero_g_offset_counts() / nominal_lsb_per_g * 1000.0,
        sensitivity_error_pct=(diag - 1.0) * 100.0,
        cross_axis_pct=cross * 100.0,
    )


def position_residuals_mg(cal: SixPositionCalibration, mean_raw_counts: np.ndarray,
                          expected_g: np.ndarray) -> np.ndarray:
    """|calibrated vector − expected| at each position, in mg."""
    error = cal.apply(mean_raw_counts) - np.asarray(expected_g, dtype=float)
    return np.linalg.norm(error, axis=-1) * 1000.0
