"""Which of several repeated measurements of the same quantity disagree with the rest? A pure function.

Repeats of a constant quantity (a face under one lamp, the field at one pose)
scatter by the sensor's noise around their median. One that lies further from
the median than many noise standard deviations was not produced by the sensor
(a byte corrupted on the link). The noise is given, or estimated robustly from
the repeats themselves (their median absolute deviation, which the outlier
does not inflate).
"""

from __future__ import annotations

import numpy as np

NOISE_SIGMAS = 10.0
MAD_TO_SIGMA = 1.4826  # a normal distribution's standard deviation per median absolute deviation
MIN_REPEATS_FOR_MAD = 4


def outliers(values: np.ndarray, noise: float | None = None, level_fraction: float = 0.0,
             floor: float = 0.0) -> list[int]:
    """Rows of ``values`` ((n, k): n repeats of k channels) with a channel too far from its median.

    Too far: more than NOISE_SIGMAS noise standard deviations plus ``level_fraction`` of the median's
    size plus ``floor``. With ``noise`` None it is estimated per channel from the repeats (at least
    :data:`MIN_REPEATS_FOR_MAD` of them; with fewer only the level and the floor count).
    """
    values = np.asarray(values, dtype=float)
    if values.ndim == 1:
        values = values[:, None]
    if len(values) < 3:
        return []
    median = np.median(values, axis=0)
    deviation = np.abs(values - median)
    if noise is not None:
        sigma = np.full(values.shape[1], float(noise))
    elif len(values) >= MIN_REPEATS_FOR_MAD:
        sigma = MAD_TO_SIGMA * np.median(deviation, axis=0)
    else:
        sigma = np.zeros(values.shape[1])
    tolerance = NOISE_SIGMAS * sigma + level_fraction * np.abs(median) + floor
    return np.flatnonzero((deviation > tolerance).any(axis=1)).tolist()
