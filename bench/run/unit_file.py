"""The unit's calibration file, as the runner builds it: the sections of a run's --calibration files carried
into its calibration.json beside its own, and its own stamped with their provenance.

A procedure takes --calibration files by an options field named ``calibration`` (a tuple of paths; the
convention every calibrating procedure follows), so the framework finds them without naming a procedure.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from bench import __version__
from bench.config.calibration_header import calibration_header
from bench.config.unit_calibration import SECTIONS, RunStamp, carried_sections, stamped
from bench.errors import ConfigError
from bench.run.clock import iso_time
from bench.text_safety import terminal_safe

CALIBRATION_OPTION = "calibration"  # the options field of the --calibration files


def given_files(options: Any) -> tuple[Path, ...]:
    """The --calibration files a run's options name (none for a procedure without the option)."""
    files = getattr(options, CALIBRATION_OPTION, ())
    return tuple(Path(f) for f in files) if isinstance(files, (tuple, list)) else ()


def carried_calibration(options: Any, serial: str) -> dict[str, Any]:
    """The sections to carry into the run's calibration.json; refused (one sentence) before the run starts when a
    file is of another unit, two files hold a section of one kind, or a section could not become calibration.h
    (a number that is not one: found now, not when the finished run writes its files)."""
    files = given_files(options)
    carried = carried_sections(files, serial)
    try:
        calibration_header({**carried, "dut": {"serial": serial}})
    except (ValueError, TypeError, KeyError, AttributeError, IndexError) as exc:
        raise ConfigError(f"the --calibration files {', '.join(terminal_safe(f) for f in files)} hold a section "
                          f"that cannot be applied ({terminal_safe(exc)}): give calibration files written by the "
                          "bench") from None
    return carried


def unit_calibration(calibration: dict[str, Any], carried: dict[str, Any], procedure: str, run_dir: Path,
                     ended: float | None) -> dict[str, Any]:
    """The run's calibration as it is logged and written: its own sections stamped, the carried ones beside."""
    stamp = RunStamp(procedure, run_dir.name, iso_time(ended), __version__)
    return stamped(calibration, stamp, carried)


# Sections fitted on the accelerometer's calibrated frame: the gyro's misalignment and the magnetometer's rotation
# are found against it, so a new accel section leaves them on the old frame.
ON_THE_ACCEL_FRAME = ("gyro", "magnetometer")


def own_sections(calibration: dict[str, Any] | None, carried: dict[str, Any]) -> list[str]:
    """The kinds of section the run itself wrote (not those it carried unchanged)."""
    calibration = calibration or {}
    return [k for k in SECTIONS if k in calibration and calibration[k] != carried.get(k)]


def replacement_warnings(own: list[str], carried: dict[str, Any]) -> list[str]:
    """Sentences for the technician when the run's own sections replace carried ones: which, from which run, and
    a carried section that the new accelerometer calibration leaves on another frame (what to run again)."""
    def origin(kind: str) -> str:
        provenance = carried[kind].get("provenance") or {}
        return f"{provenance.get('procedure') or 'an earlier'} run {provenance.get('run') or '(unnamed)'}"

    out = [f"This run's {kind} section replaces the one carried from the --calibration files ({origin(kind)})."
           for kind in own if kind in carried]
    if "accel" in own and "accel" in carried:
        for kind in ON_THE_ACCEL_FRAME:
            if kind in carried and kind not in own:
                procedure = (carried[kind].get("provenance") or {}).get("procedure") or "its procedure"
                out.append(f"The carried {kind} section ({origin(kind)}) was fitted on the accelerometer "
                           f"calibration this run replaced, so it is on the old frame: run {procedure} again "
                           "with this run's calibration.json.")
    return out


def written_sentence(own: list[str], carried: dict[str, Any], run_dir: Path) -> str:
    """What a calibrating run wrote, for the line under its table: its sections, and those it carried."""
    kept = [k for k in SECTIONS if k in carried and k not in own]
    return (f"{', '.join(own)} written to {run_dir / 'calibration.json'}"
            + (f", with {', '.join(kept)} carried from the --calibration files" if kept else ""))
