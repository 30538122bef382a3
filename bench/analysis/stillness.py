"""Is the unit still, and which way up is it? Pure functions over a window of samples."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.analysis.six_position import POSITIONS, Position


@dataclass(frozen=True)
class StillnessThresholds:
    """A window is still when every axis's standard deviation is below these."""

    accel_std_mg: float = 10.0
    gyro_std_dps: float = 0.5


@dataclass(frozen=True)
class StillnessCheck:
    still: bool
    accel_std_mg: float  # the largest per-axis standard deviation in the window
    gyro_std_dps: float


def check_stillness(accel_g: np.ndarray, gyro_dps: np.ndarray, thresholds: StillnessThresholds
                    ) -> StillnessCheck:
    """Spread of a window of samples (n, 3) against the thresholds.

    The standard deviation, not the mean, is tested so that a gyro bias of a few
    °/s (within the datasheet's ±5 °/s) does not look like motion.
    """
    if len(accel_g) < 2:
        return StillnessCheck(False, float("inf"), float("inf"))
    a = float(np.max(np.std(accel_g, axis=0))) * 1000.0
    g = float(np.max(np.std(gyro_dps, axis=0)))
    return StillnessCheck(a < thresholds.accel_std_mg and g < thresholds.gyro_std_dps, a, g)


@dataclass(frozen=True)
class Orientation:
    position: Position | None  # None when no axis is within the tolerance of vertical
    tilt_deg: float  # angle between the measured vector and the nearest position's
    nearest: Position


def detect_orientation(mean_accel_g: np.ndarray, tolerance_deg: float = 20.0) -> Orientation:
    """The Table 1 position whose expected reading is nearest the measured mean (uncalibrated)."""
    v = np.asarray(mean_accel_g, dtype=float)
    norm = np.linalg.norm(v)
    if norm < 0.3:  # far from 1 g: free fall or a broken sensor, no orientation to speak of
        return Orientation(None, 180.0, POSITIONS[0])
    cosines = np.array([np.dot(p.expected_g, v) / norm for p in POSITIONS])
    best = int(np.argmax(cosines))
    tilt = float(np.degrees(np.arccos(np.clip(cosines[best], -1.0, 1.0))))
    return Orientation(POSITIONS[best] if tilt <= tolerance_deg else None, tilt, POSITIONS[best])
