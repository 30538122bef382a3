"""Scripted procedures, one module each, listed by the name typed on the command line.

Each entry builds the procedure and picks its fixture from the command-line
options, the unit's wiring (from a station file or an emulation profile) and
the bench it runs on (bench.devices.bench_fixtures.BenchFixtures: clock, jig, panel, lab field, attitude
fixture).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


def _six_position(options, wiring, bench) -> tuple[Any, Any]:
    from procedures.six_position.procedure import SixPositionCalibration

    return SixPositionCalibration(capture_seconds=options.capture_seconds, imu_address=wiring.imu_address,
                                  imu_part=wiring.imu_part), bench.jig


def _check_faces(responsivities, wiring, options) -> None:
    from bench.errors import ConfigError

    unknown = sorted(set(responsivities) - {f.name for f in wiring.faces})
    if unknown:
        raise ConfigError(f"the calibration file {', '.join(map(str, options.calibration))} names faces this unit "
                          f"does not have: {', '.join(unknown)}")


def _faces_and_panel(wiring, bench, needs: str):
    """The face sensors as the light procedures take them, and the light panel; both must be configured."""
    from bench.errors import ConfigError

    if not wiring.faces:
        raise ConfigError("no face sensors are configured ([[tcs34725]] in the profile, [[unit.face]] in the "
                          f"station file): {needs} them")
    panel = bench.panel
    if not panel.lamps:
        raise ConfigError(f"the light panel has no lamps configured ([[light_panel.lamp]]): {needs} them")
    return list(wiring.faces), panel


def _sun_vector(options, wiring, bench) -> tuple[Any, Any]:
    from bench.config.calibration_files import read_calibrations
    from bench.errors import ConfigError
    from procedures.sun_vector.procedure import SunVectorTest

    faces, panel = _faces_and_panel(wiring, bench, "the sun-vector test needs")
    responsivities = None
    if options.calibration:
        responsivities = read_calibrations(options.calibration).faces
        if responsivities is None:
            raise ConfigError(f"no \"faces\" calibration in {', '.join(map(str, options.calibration))}: give the "
                              "calibration.json of a 'bench run sun-vector --calibrate-faces' run")
        _check_faces(responsivities, wiring, options)
    procedure = SunVectorTest(faces, panel.lamps, wiring.mux_address, responsivities, options.calibrate_faces)
    return procedure, panel


def _attitude_check(options, wiring, bench) -> tuple[Any, Any]:
    import numpy as np

    from bench.config.calibration_files import Calibrations, read_calibrations
    from bench.errors import ConfigError
    from fixtures.attitude_fixture import AttitudeCheckSetup, choose_lamp, default_poses
    from procedures.attitude_check.procedure import AttitudeCheck

    faces, panel = _faces_and_panel(wiring, bench, "the attitude check needs")
    config = bench.attitude_setup or AttitudeCheckSetup()
    known = bench.lab_field()  # the station's survey, else an emulated world's (bench.devices.bench_fixtures)
    if known is None:
        raise ConfigError("the attitude check needs the lab's magnetic field: add [lab] magnetic_field_uT = "
                          "[x, y, z] (µT, fixture frame, from a survey of the bench) to the station file")
    lab_field, source = known
    if not np.linalg.norm(lab_field) > 1.0:
        raise ConfigError(f"the lab's magnetic field {np.asarray(lab_field).tolist()} µT is too weak to fix an "
                          "attitude (below 1 µT): give the surveyed field ([lab] magnetic_field_uT)")
    directions = [lamp.direction_fixture for lamp in panel.lamps]
    lamp = config.lamp if config.lamp is not None else choose_lamp(directions, lab_field)
    if not 0 <= lamp < len(panel.lamps):
        raise ConfigError(f"[attitude_check] lamp = {lamp} is not in the lamp table (0..{len(panel.lamps) - 1})")
    poses = config.poses or default_poses(panel.body_from_fixture)
    cal = read_calibrations(options.calibration) if options.calibration else Calibrations()
    if cal.faces is not None:
        _check_faces(cal.faces, wiring, options)
    fixture = bench.attitude_fixture(poses)
    procedure = AttitudeCheck(faces, panel.lamps, lamp, poses, lab_field, source, wiring.mux_address,
                              wiring.imu_address, cal.faces, cal.magnetometer,
                              calibrate_magnetometer=options.calibrate_magnetometer, imu_part=wiring.imu_part,
                              magnetometer_part=wiring.magnetometer_part)
    return procedure, fixture


def _record(options, wiring, bench) -> tuple[Any, Any]:
    from procedures.record.procedure import RecordCapture

    faces = list(wiring.faces)
    procedure = RecordCapture(options.duration_s, options.rate_hz, wiring.imu_address, wiring.mux_address, faces,
                              imu_part=wiring.imu_part, magnetometer_part=wiring.magnetometer_part)
    return procedure, bench.jig


# name -> (one-line summary, builder(options, wiring, bench) -> (procedure, fixture))
REGISTRY: dict[str, tuple[str, Callable[..., tuple[Any, Any]]]] = {
    "six-position": ("Six-position accelerometer calibration of the MPU-9250 (seed Table 1, 12 parameters "
                     "by least squares)", _six_position),
    "sun-vector": ("Light-panel sun-vector test with the TCS34725 face sensors (dark frame, each lamp alone, "
                   "least-squares sun vector)", _sun_vector),
    "attitude-check": ("Attitude check: QUEST on the face sensors' sun vector and the AK8963's field against "
                       "the fixture's known poses", _attitude_check),
    "record": ("Streaming capture of IMU (FIFO), magnetometer and light sensors into an MCAP log "
               "(also 'bench record')", _record),
}
