"""Hard-iron calibration of a magnetometer from readings at several attitudes (a sphere fit).

In a constant field every reading m = B_body + h lies on a sphere of radius |B| around the hard iron h,
whatever the attitude: |m − h|² = R². Written as 2 mᵀh + (R² − |h|²) = |m|², that is linear in h and
c = R² − |h|², so a least-squares fit needs no starting guess and no knowledge of the attitudes, only
readings that point in enough directions (at least four, not on one plane or cone). Soft iron (the
sphere squeezed into an ellipsoid) is not fitted: it needs many more attitudes than a fixture's poses.

:class:`MagnetometerCalibration` is the model a fit (or a calibration file) gives and a procedure applies;
reading and writing it as calibration.json is :mod:`bench.config.calibration_files`' business.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

# of the fit's normalised design matrix: about 10 for a fixture's turns about three axes; turns about one
# axis alone put the readings on a cone, and noise alone keeps that from being exactly singular (~1e3)
MAX_CONDITION = 100.0


class HardIronFitError(ValueError):
    """The readings do not determine the hard iron."""


@dataclass(frozen=True)
class HardIronFit:
    hard_iron_uT: np.ndarray  # (3,)
    radius_uT: float  # |B| the readings imply
    rms_residual_uT: float  # of |m − h| − R over the readings
    condition: float
    readings: int


def fit_hard_iron(fields_uT) -> HardIronFit:
    m = np.asarray(fields_uT, dtype=float)
    if m.ndim != 2 or m.shape[1] != 3 or len(m) < 4 or not np.all(np.isfinite(m)):
        raise HardIronFitError("a hard-iron fit needs at least four finite readings (n, 3)")
    scale = float(np.max(np.linalg.norm(m, axis=1)))
    x = m / scale  # conditioning: the unknowns come out of order 1
    design = np.column_stack([2 * x, np.ones(len(x))])
    condition = float(np.linalg.cond(design))
    if not condition < MAX_CONDITION:
        raise HardIronFitError(f"the readings point in too few directions to fix the hard iron (condition "
                               f"{condition:.3g}): turn the unit about more than one axis")
    solution, *_ = np.linalg.lstsq(design, np.sum(x * x, axis=1), rcond=None)
    h = solution[:3] * scale
    r2 = (solution[3] + solution[:3] @ solution[:3]) * scale ** 2
    if not r2 > 0:
        raise HardIronFitError("the readings do not lie on a sphere: the field changed between them, or the "
                               "magnetometer is faulty")
    radius = float(np.sqrt(r2))
    residual = np.linalg.norm(m - h, axis=1) - radius
    return HardIronFit(h, radius, float(np.sqrt(np.mean(residual ** 2))), condition, len(m))


@dataclass(frozen=True)
class MagnetometerCalibration:
    """B = soft_iron⁻¹ · (m − hard_iron_uT), in the accelerometer (body) frame of the AK8963 driver."""

    hard_iron_uT: np.ndarray
    soft_iron: np.ndarray
    source: str

    def correct(self, measured_uT: np.ndarray) -> np.ndarray:
        return np.linalg.solve(self.soft_iron, np.asarray(measured_uT, float) - self.hard_iron_uT)

    def as_dict(self) -> dict[str, Any]:
        return {"hard_iron_uT": self.hard_iron_uT.tolist(), "soft_iron": self.soft_iron.tolist(),
                "source": self.source}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> MagnetometerCalibration:
        """The inverse of :meth:`as_dict`, for a calibration read back from a run's log."""
        return cls(np.asarray(d["hard_iron_uT"], float), np.asarray(d["soft_iron"], float), d["source"])
