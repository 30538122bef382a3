"""The end of an attitude check: why it failed and what to run next, and a calibrating run's own verdict.

Out of the box a unit has no magnetometer calibration, its hard iron is judged
as measured, and the check fails on several measurements at once: the cause is
that, not nine separate faults. A run with ``--calibrate-magnetometer`` has two
verdicts: the calibration it wrote (and how well the fit agrees with the lab's
field) and the unit as measured, uncalibrated.
"""

from __future__ import annotations

import shlex
from typing import Any

from bench.run.advice import Advice, RunPlace

PROCEDURE = "attitude-check"


def attitude_advice(result: dict[str, Any], place: RunPlace, calibrated: bool, calibrating: bool) -> Advice | None:
    """``calibrated``: the run used a magnetometer calibration; ``calibrating``: it was asked to fit one."""
    written = (result.get("calibration") or {}).get("magnetometer_fit")
    failed = result["outcome"] == "FAIL"
    if written is not None:
        path = place.run_dir / "calibration.json"
        return Advice(
            cause=("the unit was judged with its magnetometer as measured, before the calibration this run wrote"
                   if failed else ""),
            next_command=place.command(PROCEDURE, "--calibration", shlex.quote(str(path))),
            calibration=(f"magnetometer calibration written to {path}: hard iron "
                         f"{_vector(written['hard_iron_uT'])} µT from {written['readings']} poses, |B| "
                         f"{written['radius_uT']:.2f} µT against the lab's {written['lab_field_magnitude_uT']:.2f} "
                         f"µT, residual {written['rms_residual_uT']:.2f} µT rms"))
    if calibrating:
        why = next((w for w in result.get("warnings", []) if w.startswith("No magnetometer calibration written")),
                   "No magnetometer calibration written.")
        return Advice(cause="the unit was judged with its magnetometer as measured" if failed else "",
                      calibration=why.rstrip("."),
                      next_command=place.command(PROCEDURE, "--calibrate-magnetometer") if failed else "")
    if failed and not calibrated:
        return Advice(cause="no magnetometer calibration for this unit: its field was used as measured, hard iron "
                            "and all",
                      next_command=place.command(PROCEDURE, "--calibrate-magnetometer"),
                      then_command=place.command(PROCEDURE, "--calibration", place.later_file("calibration.json")))
    return None


def _vector(values) -> str:
    return "[" + ", ".join(f"{v:.2f}" for v in values) + "]"
