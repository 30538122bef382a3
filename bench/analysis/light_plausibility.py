"""Do repeated TCS34725 readings of the same light agree, as a sensor's readings must? Pure functions.

The I2C bridge carries no checksum, so a data byte corrupted on the link is a
plausible-looking count. What the datasheet does promise gives the checks:
no channel exceeds the full scale of its integration time (1024 counts per
integration cycle, at most 65535), and readings of the same light at the same
gain and integration time differ only by the sensor's noise. The procedures
always take several readings of each setting (the dark frame's eight, each
lamp's three), so a reading that stands out from its repeats is found without
any extra bus traffic; only then are the readings taken again.

Tolerances are wide on purpose (ten noise standard deviations, plus 3 % of
the level for a lamp's flicker and drift, plus 10 counts): a corrupted high
byte moves a count by thousands and is always caught; a corrupted low byte
moves it by at most 255 counts, caught when it matters against the signal.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from bench.analysis.repeats import outliers

LEVEL_FRACTION = 0.03
FLOOR_COUNTS = 10.0
CHANNELS = ("clear", "red", "green", "blue")


def _counts(reading) -> np.ndarray:
    return np.array([getattr(reading, c) for c in CHANNELS], dtype=float)


def disagreeing(readings: Sequence, noise_counts: float | None = None) -> list[int]:
    """Indices of the readings (same face, same setting) that the sensor cannot have produced.

    A reading is out when a channel exceeds the full scale of its integration time, or lies further
    from the channel's median over the repeats than the tolerance; ``noise_counts`` is one reading's
    noise when it is known (the dark frame's), else it is estimated robustly from the repeats
    themselves (see :func:`bench.analysis.repeats.outliers`).
    """
    if not readings:
        return []
    values = np.array([_counts(r) for r in readings])  # (n, 4)
    full_scale = np.array([r.full_scale for r in readings], dtype=float)
    out = set(np.flatnonzero((values > full_scale[:, None]).any(axis=1)).tolist())
    out |= set(outliers(values, noise_counts, LEVEL_FRACTION, FLOOR_COUNTS))
    return sorted(out)


def describe(readings: Sequence, indices: list[int]) -> list[dict]:
    """The readings that disagreed, for the log's evidence."""
    return [{"index": i, **{c: getattr(readings[i], c) for c in CHANNELS}, "atime": readings[i].atime,
             "gain": readings[i].gain} for i in indices]
