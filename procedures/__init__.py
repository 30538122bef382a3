"""Scripted procedures, one module each, listed by the name typed on the command line.

Each entry builds the procedure and picks its fixture from the command-line
options, the unit's wiring (from a station file or an emulation profile) and
the bench it runs on (anything with a ``jig`` and a ``panel``).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def _six_position(options, wiring, bench) -> tuple[Any, Any]:
    from procedures.six_position import SixPositionCalibration

    return SixPositionCalibration(capture_seconds=options.capture_seconds, imu_address=wiring.imu_address), bench.jig


def _sun_vector(options, wiring, bench) -> tuple[Any, Any]:
    from bench.errors import ConfigError
    from bench.reports.calibration_files import read_face_responsivities
    from procedures.sun_vector import FaceSpec, SunVectorTest

    if not wiring.faces:
        raise ConfigError("no face sensors are configured ([[tcs34725]] in the profile, [[unit.face]] in the "
                          "station file): the sun-vector test needs them")
    panel = bench.panel
    if not panel.lamps:
        raise ConfigError("the light panel has no lamps configured ([[light_panel.lamp]]): the sun-vector test "
                          "needs them")
    responsivities = read_face_responsivities(options.calibration) if options.calibration else None
    if responsivities is not None:
        unknown = sorted(set(responsivities) - {f.face for f in wiring.faces})
        if unknown:
            raise ConfigError(f"the calibration file {options.calibration} names faces this unit does not have: "
                              f"{', '.join(unknown)}")
    faces = [FaceSpec(f.face, f.normal_body, f.mux_channel) for f in wiring.faces]
    procedure = SunVectorTest(faces, panel.lamps, wiring.mux_address, responsivities, options.calibrate_faces)
    return procedure, panel


def _record(options, wiring, bench) -> tuple[Any, Any]:
    from procedures.record import FaceSpec, RecordCapture

    faces = [FaceSpec(f.face, f.mux_channel) for f in wiring.faces]
    procedure = RecordCapture(options.duration_s, options.rate_hz, wiring.imu_address, wiring.mux_address, faces)
    return procedure, bench.jig


# name -> (one-line summary, builder(options, wiring, bench) -> (procedure, fixture))
REGISTRY: dict[str, tuple[str, Callable[..., tuple[Any, Any]]]] = {
    "six-position": ("Six-position accelerometer calibration of the MPU-9250 (seed Table 1, 12 parameters "
                     "by least squares)", _six_position),
    "sun-vector": ("Light-panel sun-vector test with the TCS34725 face sensors (dark frame, each lamp alone, "
                   "least-squares sun vector)", _sun_vector),
    "record": ("Streaming capture of IMU (FIFO), magnetometer and light sensors into an MCAP log "
               "(also 'bench record')", _record),
}
