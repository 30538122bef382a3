"""The self-test's two captures read back from a log, for re-analysis: raw counts of the accepted captures.

Read by the framework's capture reader (:func:`bench.log.capture_samples.read_phase_samples`, in either of the
log's layouts), with the gyro counts, for each of its two phases, in file order: the order the stream wrote
them, which is the live run's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bench.log.capture_samples import accepted_capture


def logged_capture(path: str | Path, phase: str, first_sample_time: float, samples: int
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(gyro counts (n, 3), accel counts (n, 3)) of the accepted capture of ``phase``: its ``samples`` samples from
    the one at ``first_sample_time`` on (logged as its repr, so read back to the bit), as its capture_done event
    counts them."""
    accel, gyro = accepted_capture(Path(path), phase, first_sample_time, samples,
                                   f"the capture_done event of phase {phase}")
    return gyro, accel
