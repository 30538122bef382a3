"""The capture read back from a log, for re-analysis: the field samples that did not overflow and the
accelerometer's counts of phase "capture", each at its logged sample time (logged as reprs, so read back to
the bit), in file order: the order the live run took them in."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from bench.log.capture_samples import KeptColumns, read_phase_samples
from bench.log.logfile import fast_messages
from bench.log.values import parse_json, validate_message
from procedures.mag_calibration.capture import Capture

PHASE = "capture"


def logged_capture(path: str | Path, accel_lsb_per_g: float, rate_hz: float, accel_section: dict | None = None):
    """A :class:`Capture` of the log's samples; ``accel_section`` the unit's "accel" section the run applied."""
    path = Path(path)
    field_times, fields = [], []
    for number, (_, _, data) in enumerate(fast_messages(path, {"/mag/sample"}), start=1):
        where = f"{path}: /mag/sample message {number}"
        message = validate_message("/mag/sample", parse_json(data, where), where)
        if not message["overflow"]:
            field_times.append(float(message["sample_time"]))
            fields.append([float(v) for v in message["field_uT"]])
    sink = KeptColumns()  # the accelerometer's samples of the capture, from either of the log's layouts
    read_phase_samples(path, PHASE, sink)
    accel_times, accel, _ = sink.arrays()
    return Capture(np.array(field_times), np.array(fields, dtype=float).reshape(-1, 3), np.array(accel_times),
                   np.array(accel, dtype=np.int64).reshape(-1, 3), accel_lsb_per_g, rate_hz,
                   *accel_correction(accel_section))


def accel_correction(section: dict | None) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(matrix, offset) of an "accel" section {"matrix", "offset"}, or (None, None) without one."""
    if not section:
        return None, None
    return np.array(section["matrix"], dtype=float), np.array(section["offset"], dtype=float)
