"""What an attitude-check log holds for its replay, re-analysis and report: the result's data, the setup it
logged (lamp, poses, lab field) and the light events it shares with the sun-vector test; the topics it writes
and the Foxglove twin of each pose's attitude on the fixture, true and estimated."""

from __future__ import annotations

from bench.log import foxglove
from bench.log import specs as s
from bench.log.schema import ATTITUDE_ESTIMATE, FIXTURE_STATE, IMU_SAMPLES, LIGHT_READING, MAG_SAMPLE
from procedures.sun_vector.log_specs import LIGHT_EVENTS, LIGHT_SETTINGS, RESULT_FACE

UNIT_CALIBRATION = {**s.UNIT_CALIBRATION, "type": ["object", "null"]}
POSE_RESULT = s.obj({"name": s.NAME, "body_from_fixture": s.ROTATION, "error_deg": s.result_number(0, 360),
                     "three_sigma_deg": s.result_number(), "sun_error_deg": s.result_number(),
                     "field_error_deg": s.result_number(), "field_magnitude_error_pct": s.result_number(),
                     "tilt_deg": s.result_number(), "faces_used": s.listing(s.NAME, s.MAX_FACES), "reason": s.text(),
                     "die_temperature_c": s.number(-300, 300, null=True)},  # absent from older logs
                    ["name", "body_from_fixture", "error_deg", "three_sigma_deg", "sun_error_deg",
                     "field_error_deg", "field_magnitude_error_pct", "tilt_deg", "faces_used", "reason"])

RESULT_DATA = s.obj({
    "faces": s.listing(RESULT_FACE, s.MAX_FACES, 1),
    "poses": s.listing(POSE_RESULT, 1000),
    "poses_done": s.listing(s.NAME, 1000), "poses_skipped": s.listing(s.NAME, 1000),  # names; older logs have none
    "lamp": s.obj({"index": s.integer(0, s.MAX_LAMPS - 1), "direction_fixture": s.UNIT_VECTOR},
                  ["index", "direction_fixture"]),
    "lab_field_fixture_uT": s.FIELD_UT, "lab_field_source": s.text(1000),
    "magnetometer_calibration": s.MAG_CALIBRATION,
    "unit_calibration": UNIT_CALIBRATION,  # what the run applied; older logs: magnetometer_calibration alone
    "settings": s.obj({**LIGHT_SETTINGS, "sun_sigma_deg": s.number(1e-6, 180),
                       "field_sigma_deg": s.number(1e-6, 180), "mag_samples": s.integer(1, 10 ** 6)},
                      ["dark_readings", "threshold_sigma", "sun_sigma_deg", "field_sigma_deg", "mag_samples"])},
    ["faces", "poses", "lamp", "lab_field_fixture_uT", "lab_field_source", "settings"])

POSE_SETUP = s.obj({"name": s.NAME, "description": s.text(1000), "body_from_fixture": s.ROTATION},
                   ["name", "description", "body_from_fixture"])
ATTITUDE_SETUP = s.obj({"lamp": s.integer(0, s.MAX_LAMPS - 1), "lamp_direction_fixture": s.UNIT_VECTOR,
                        "lab_field_fixture_uT": s.FIELD_UT, "lab_field_source": s.text(1000),
                        "poses": s.listing(POSE_SETUP, 1000, 1), "magnetometer_calibration": s.MAG_CALIBRATION,
                        "unit_calibration": UNIT_CALIBRATION},
                       ["lamp", "lab_field_fixture_uT", "lab_field_source", "poses"])

# the fixture's pose of the unit ("unit") and QUEST's ("unit_estimate"; none where it found none)
POSE_TRANSFORMS = foxglove.transforms(ATTITUDE_ESTIMATE.name, "/foxglove/unit_pose", parent="fixture",
                                      children={"unit": "truth_quaternion", "unit_estimate": "estimate_quaternion"})

SPECS = s.ProcedureSpecs(result_data=RESULT_DATA, result_main="poses",
                         events={**LIGHT_EVENTS, "attitude_setup": ATTITUDE_SETUP},
                         topics=(IMU_SAMPLES, FIXTURE_STATE, LIGHT_READING, MAG_SAMPLE, ATTITUDE_ESTIMATE),
                         foxglove=(POSE_TRANSFORMS,))


def log_specs() -> s.ProcedureSpecs:
    return SPECS
