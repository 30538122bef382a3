"""The sun-vector procedure as the framework sees it: its options and its entries."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from bench.run.descriptor import in_folder, option

CALIBRATION_HELP = ("use the face responsivities (\"faces\") and the magnetometer's hard iron (\"magnetometer\") of "
                    "this calibration.json; may be repeated")


@dataclass(frozen=True)
class SunVectorOptions:
    calibrate_faces: bool = option(False, "--calibrate-faces",
                                   "fit each face's responsivity and write it to calibration.json")
    calibration: tuple[Path, ...] = option((), "--calibration", CALIBRATION_HELP, parse=Path,
                                            metavar="FILE")


DESCRIPTOR = in_folder(
    __package__, ("build", "rebuild", "log_specs", "reanalyse", "report_section"),
    name="sun-vector",
    summary="Light-panel sun-vector test with the TCS34725 face sensors (dark frame, each lamp alone, least-squares "
            "sun vector)",
    options=SunVectorOptions,
    key_results=("light.rms_error_deg", "light.lamps_undetermined"),
)
