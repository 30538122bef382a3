"""Building an attitude check: the face sensors and panel, the lab's field, the lamp, the poses, the fixture."""

from __future__ import annotations

from typing import Any

import numpy as np

from bench.config.calibration_files import Calibrations, read_calibrations
from bench.errors import ConfigError
from fixtures.attitude_fixture import (
    AttitudeCheckSetup,
    AttitudeFixture,
    EmulatedAttitudeFixture,
    choose_lamp,
    default_poses,
)
from procedures.attitude_check.descriptor import AttitudeCheckOptions
from procedures.attitude_check.procedure import AttitudeCheck
from procedures.sun_vector.build import check_faces, faces_and_panel


def _lab_field(config: AttitudeCheckSetup, world) -> tuple[np.ndarray, str]:
    """The lab's field (µT, fixture frame) and where it came from: the station file, else the emulator."""
    if config.lab_field_fixture_uT is not None:
        lab_field, source = config.lab_field_fixture_uT, "station file [lab] magnetic_field_uT"
    elif world is not None:
        lab_field, source = world.lab_field_uT, "emulation profile [ak8963] lab_field_uT"
    else:
        raise ConfigError("the attitude check needs the lab's magnetic field: add [lab] magnetic_field_uT = "
                          "[x, y, z] (µT, fixture frame, from a survey of the bench) to the station file")
    if not np.linalg.norm(lab_field) > 1.0:
        raise ConfigError(f"the lab's magnetic field {np.asarray(lab_field).tolist()} µT is too weak to fix an "
                          "attitude (below 1 µT): give the surveyed field ([lab] magnetic_field_uT)")
    return lab_field, source


def build(options: AttitudeCheckOptions, wiring, bench) -> tuple[Any, Any]:
    faces, panel = faces_and_panel(wiring, bench, "the attitude check needs")
    config = getattr(bench, "attitude_setup", None) or AttitudeCheckSetup()
    world = getattr(bench, "world", None)
    lab_field, source = _lab_field(config, world)
    directions = [lamp.direction_fixture for lamp in panel.lamps]
    lamp = config.lamp if config.lamp is not None else choose_lamp(directions, lab_field)
    if not 0 <= lamp < len(panel.lamps):
        raise ConfigError(f"[attitude_check] lamp = {lamp} is not in the lamp table (0..{len(panel.lamps) - 1})")
    poses = config.poses or default_poses(panel.body_from_fixture)
    cal = read_calibrations(options.calibration) if options.calibration else Calibrations()
    if cal.faces is not None:
        check_faces(cal.faces, wiring, options.calibration)
    if world is not None:
        fixture = EmulatedAttitudeFixture(panel, world, bench.lighting, bench.clock, poses)
    else:
        fixture = AttitudeFixture(panel)
    procedure = AttitudeCheck(faces, panel.lamps, lamp, poses, lab_field, source, wiring.mux_address,
                              wiring.imu_address, cal.faces, cal.magnetometer,
                              calibrate_magnetometer=options.calibrate_magnetometer)
    return procedure, fixture
