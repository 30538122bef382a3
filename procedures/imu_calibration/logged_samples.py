"""The capture of an imu-calibration run read back from its log, for re-analysis: raw counts in file order.

The log is read by the framework's capture reader (:class:`bench.log.capture_samples.CaptureReader`, which
noise and six-position re-analysis use too) for this procedure's phase with the gyro counts. The file order is
the order the stream wrote them, the live run's, so the analysis sees the same arrays to the last count.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bench.log.capture_samples import accepted_capture

PHASE = "imu-calibration"  # the phase of the capture's samples (ImuStream.read(PHASE))


def logged_capture(path: str | Path, first_sample_time: float, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """(accel counts (n, 3), gyro counts (n, 3)) of the capture: its ``samples`` samples from the one at
    ``first_sample_time`` on (logged as its repr, so read back to the bit), as its capture_done event counts
    them."""
    return accepted_capture(Path(path), PHASE, first_sample_time, samples, "the capture_done event")
