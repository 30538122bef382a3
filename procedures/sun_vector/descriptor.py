"""The sun-vector procedure as the framework sees it: its options and its entries."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from bench.run.descriptor import ProcedureDescriptor, lazy, option

CALIBRATION_HELP = ("use the face responsivities (\"faces\") and the magnetometer's hard iron (\"magnetometer\") of "
                    "this calibration.json; may be repeated")


@dataclass(frozen=True)
class SunVectorOptions:
    calibrate_faces: bool = option(False, "--calibrate-faces",
                                   "fit each face's responsivity and write it to calibration.json")
    calibration: tuple[Path, ...] = option((), "--calibration", CALIBRATION_HELP, parse=Path)


DESCRIPTOR = ProcedureDescriptor(
    name="sun-vector",
    summary="Light-panel sun-vector test with the TCS34725 face sensors (dark frame, each lamp alone, least-squares "
            "sun vector)",
    options=SunVectorOptions,
    build=lazy("procedures.sun_vector.build:build"),
    rebuild=lazy("procedures.sun_vector.replay:rebuild"),
    log_specs=lazy("procedures.sun_vector.log_specs:log_specs"),
    reanalyse=lazy("procedures.sun_vector.analysis:reanalyse"),
    report_section=lazy("procedures.sun_vector.report:sun_vector_section"),
    key_results=("light.rms_error_deg", "light.lamps_undetermined"),
    default_limits=Path(__file__).resolve().parent / "limits.toml",
)
