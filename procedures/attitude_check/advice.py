"""The end of an attitude check: why it failed and what to run next, and a calibrating run's own verdict.

Out of the box a unit has no magnetometer calibration, its hard iron is judged
as measured, and the check fails on several measurements at once: the cause is
that, not nine separate faults. A pose the technician skipped fails the run as
undetermined: the cause says so, and the next command runs the check again.
A run with ``--calibrate-magnetometer`` has two verdicts: the calibration it
wrote (and how well the fit agrees with the lab's field) and the unit as
measured, uncalibrated.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bench.run.advice import Advice, RunPlace, shell_word

PROCEDURE = "attitude-check"


def attitude_advice(result: dict[str, Any], place: RunPlace, calibrated: bool, calibrating: bool,
                    calibration_files: tuple[Path, ...] = ()) -> Advice | None:
    """``calibrated``: the run used a magnetometer calibration; ``calibrating``: it was asked to fit one;
    ``calibration_files``: the --calibration files it was given (a run again gives them again)."""
    written = (result.get("calibration") or {}).get("magnetometer_fit")
    failed = result["outcome"] == "FAIL"
    if written is not None:
        path = place.run_dir / "calibration.json"
        return Advice(
            cause=("the unit was judged with its magnetometer as measured, before the calibration this run wrote"
                   if failed else ""),
            next_command=place.command(PROCEDURE, "--calibration", shell_word(str(path))),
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
    skipped = (result.get("data") or {}).get("poses_skipped") or []
    if failed and skipped:
        again = [word for path in calibration_files for word in ("--calibration", shell_word(str(path)))]
        return Advice(cause=f"{_names(skipped)} skipped at the technician's choice, and a skipped pose counts as "
                            "undetermined: the unit is passed on all its poses only",
                      next_command=place.command(PROCEDURE, *again))
    return None


def _names(poses: list[str]) -> str:
    return ("pose " if len(poses) == 1 else "poses ") + ", ".join(poses) + (" was" if len(poses) == 1 else " were")


def _vector(values) -> str:
    return "[" + ", ".join(f"{v:.2f}" for v in values) + "]"
