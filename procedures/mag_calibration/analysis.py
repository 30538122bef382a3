"""The magnetometer calibration's analysis, once: the capture's field samples and accelerometer counts in, the
still moments, the fit and the measurements out.

The live run and its re-analysis (``bench log reanalyze``) both call :func:`analyse` on the same numbers: the
field samples as logged (µT on the accelerometer's axes, ASA-corrected, overflowed ones already dropped) and
the accelerometer's raw counts with their sample times. The still moments are the static intervals of the
accelerometer (Tedaldi et al.'s variance detector, :mod:`bench.analysis.static_intervals`, its threshold a
multiple of the variance over the still start of the capture); each moment is the mean accelerometer reading
and the mean field over the interval. The fit is :func:`bench.analysis.mag_calibration.calibrate_magnetometer`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bench.analysis.mag_calibration import MagnetometerFit, calibrate_magnetometer
from bench.analysis.magnetometer import HardIronFitError, fit_hard_iron
from bench.analysis.multi_position import MultiPositionError, fit_accel
from bench.analysis.sphere_coverage import Coverage, ThinCoverageError, coverage, require_coverage
from bench.analysis.static_intervals import NeverStillError, detect
from procedures.mag_calibration.capture import Capture
from procedures.mag_calibration.logged_samples import logged_capture

INIT_S = 2.0  # the capture begins with the unit held still this long (the detector's ς_init)
STILL_MULTIPLE = 10.0  # the static threshold: this many times ς_init
STILL_WINDOW_S = 1.0
MIN_STILL_S = 1.0
MIN_FIELDS_PER_MOMENT = 20  # field samples (100 Hz) inside a still interval for its mean to count
# Still moments the alignment needs: its linear start (bench/analysis/mag_alignment.py) solves uᵀ·X·b = d for
# the 9 entries of X and d, a homogeneous system of 10 unknowns, which fewer than 9 moments leave with a
# null space of many dimensions (6 moments gave a rotation of 130° on a unit with none); 12, as the
# multi-position calibration asks, leaves some to spare for the scatter.
MIN_MOMENTS = 12


class TooFewMomentsError(ValueError):
    """The capture held the unit still too few times to align the magnetometer to the accelerometer."""


def still_moments(capture: Capture) -> tuple[np.ndarray, np.ndarray, list[tuple[float, float]]]:
    """(mean fields (m, 3) µT, mean accelerometer readings (m, 3) g, their (start, stop) times s) of the still
    intervals; raises NeverStillError when the capture did not begin still."""
    accel = capture.accel_g
    intervals = detect(accel, capture.rate_hz, STILL_MULTIPLE, INIT_S, STILL_WINDOW_S, MIN_STILL_S)
    fields, ups, spans = [], [], []
    for a, b in intervals:
        t0, t1 = float(capture.accel_times_s[a]), float(capture.accel_times_s[b - 1])
        inside = (capture.field_times_s >= t0) & (capture.field_times_s <= t1)
        if np.count_nonzero(inside) < MIN_FIELDS_PER_MOMENT:
            continue
        fields.append(capture.fields_uT[inside].mean(axis=0))
        ups.append(accel[a:b].mean(axis=0))
        spans.append((t0, t1))
    return np.array(fields).reshape(-1, 3), np.array(ups).reshape(-1, 3), spans


def accel_from_moments(capture: Capture) -> dict[str, Any] | None:
    """The accelerometer's {"matrix", "offset"} fitted on the capture's own still intervals (the multi-position
    fit on |a| = 1 g, :func:`bench.analysis.multi_position.fit_accel`), for a run given no "accel" section;
    None when they do not pin it (too few, or too alike), and the raw counts are then "up" as before.

    The alignment takes "up" from the still moments: raw counts over the nominal sensitivity are off by the
    accelerometer's own offsets and gains (60 mg turns "up" by 3.4°), which the rotation would absorb. The fit's
    frame is the one nearest the sensor's axes, imu-calibration's, so both procedures' sections agree."""
    try:
        intervals = detect(capture.accel_g, capture.rate_hz, STILL_MULTIPLE, INIT_S, STILL_WINDOW_S, MIN_STILL_S)
        means = np.array([np.mean(capture.accel_counts[a:b], axis=0) for a, b in intervals]).reshape(-1, 3)
        fit = fit_accel(means, capture.accel_lsb_per_g)
    except (NeverStillError, MultiPositionError):  # the fit step says why in its own sentence
        return None
    return {"matrix": fit.matrix.tolist(), "offset": fit.offset.tolist()}


def analyse(capture: Capture, survey_field_uT: float | None, cells: int) -> tuple[MagnetometerFit, int]:
    """The fit and the number of still moments it used; TooFewMomentsError, ThinCoverageError,
    EllipsoidFitError, AlignmentError or NeverStillError (each one sentence) when the capture cannot give one.
    Coverage is judged first (inside calibrate_magnetometer) only when the moments are enough."""
    require_coverage(coverage_of(capture.fields_uT, cells))  # the thin capture's own sentence comes first
    fields, ups, _ = still_moments(capture)
    if len(fields) < MIN_MOMENTS:
        raise TooFewMomentsError(f"the unit was held still {len(fields)} times, and aligning the magnetometer to "
                                 f"the accelerometer needs at least {MIN_MOMENTS}: stop and hold it still for a "
                                 "couple of seconds more often while turning it")
    fit = calibrate_magnetometer(capture.fields_uT, fields, ups, survey_field_uT, cells)
    return fit, len(fields)


def coverage_of(fields_uT: np.ndarray, cells: int) -> Coverage:
    """The coverage about a plain sphere fit's centre (the live map's, and the fit's own first check); a
    capture too small for even that fit is too thin."""
    try:
        centre = fit_hard_iron(fields_uT).hard_iron_uT
    except HardIronFitError as exc:
        raise ThinCoverageError(f"the capture is too thin for any magnetometer fit: {exc}") from None
    return coverage(fields_uT, centre, cells)


def measurement_values(fit: MagnetometerFit) -> dict[str, float]:
    return {f"mag.{name}": float(value) for name, value in fit.measurements().items()}


def reanalyse(messages: dict[str, Any], path: Path) -> dict[str, float]:
    """The measurements again from the capture's samples in the log. A run that ended before its capture was
    done logged none: the KeyError lets re-analysis say so in its own sentence."""
    done = [e for e in messages["/procedure/event"] if e["event"] == "capture_done"]
    if not done:
        raise KeyError("no capture_done event: no capture was finished")
    fields = done[-1]["fields"]
    accel = fields.get("accel_calibration") or fields.get("accel_from_moments")  # the one the run used, if any
    capture = logged_capture(path, fields["accel_lsb_per_g"], fields["rate_hz"], accel)
    fit, _ = analyse(capture, fields.get("survey_field_uT"), fields["cells"])
    return measurement_values(fit)
