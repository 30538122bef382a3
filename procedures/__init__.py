"""Scripted procedures, one module each, listed by the name typed on the command line.

Each entry builds the procedure and picks its fixture from the command-line
options, the unit's configuration and the bench it runs on.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def _six_position(options, profile, bench) -> tuple[Any, Any]:
    from procedures.six_position import SixPositionCalibration

    return SixPositionCalibration(capture_seconds=options.capture_seconds), bench.jig


def _sun_vector(options, profile, bench) -> tuple[Any, Any]:
    from bench.errors import ConfigError
    from bench.reports.calibration_files import read_face_responsivities
    from procedures.sun_vector import FaceSpec, SunVectorTest

    if not profile.faces:
        raise ConfigError(f"{profile.path} lists no [[tcs34725]] face sensors: the sun-vector test needs them")
    if not profile.light_panel.lamps:
        raise ConfigError(f"{profile.path} lists no [[light_panel.lamp]]: the sun-vector test needs lamps")
    responsivities = read_face_responsivities(options.calibration) if options.calibration else None
    if responsivities is not None:
        unknown = sorted(set(responsivities) - {f.face for f in profile.faces})
        if unknown:
            raise ConfigError(f"the calibration file {options.calibration} names faces this unit does not have: "
                              f"{', '.join(unknown)}")
    faces = [FaceSpec(f.face, f.normal_body, f.mux_channel) for f in profile.faces]
    procedure = SunVectorTest(faces, bench.panel.lamps, profile.mux_address, responsivities, options.calibrate_faces)
    return procedure, bench.panel


# name -> (one-line summary, builder(options, profile, bench) -> (procedure, fixture))
REGISTRY: dict[str, tuple[str, Callable[..., tuple[Any, Any]]]] = {
    "six-position": ("Six-position accelerometer calibration of the MPU-9250 (seed Table 1, 12 parameters "
                     "by least squares)", _six_position),
    "sun-vector": ("Light-panel sun-vector test with the TCS34725 face sensors (dark frame, each lamp alone, "
                   "least-squares sun vector)", _sun_vector),
}
