"""What an attitude-check log holds for its replay, re-analysis and report: the result's data, the setup it
logged (lamp, poses, lab field) and the light events it shares with the sun-vector test."""

from __future__ import annotations

from bench.log.specs import (
    FIELD_UT,
    MAG_CALIBRATION,
    MAX_FACES,
    MAX_LAMPS,
    NAME,
    ROTATION,
    UNIT_VECTOR,
    ProcedureSpecs,
    integer,
    listing,
    number,
    obj,
    result_number,
    text,
)
from procedures.sun_vector.log_specs import LIGHT_EVENTS, LIGHT_SETTINGS, RESULT_FACE

RESULT_DATA = obj({
    "faces": listing(RESULT_FACE, MAX_FACES, 1),
    "poses": listing(obj({"name": NAME, "body_from_fixture": ROTATION, "error_deg": result_number(0, 360),
                          "three_sigma_deg": result_number(), "sun_error_deg": result_number(),
                          "field_error_deg": result_number(), "field_magnitude_error_pct": result_number(),
                          "tilt_deg": result_number(), "faces_used": listing(NAME, MAX_FACES), "reason": text()},
                         ["name", "body_from_fixture", "error_deg", "three_sigma_deg", "sun_error_deg",
                          "field_error_deg", "field_magnitude_error_pct", "tilt_deg", "faces_used", "reason"]),
                     1000),
    "lamp": obj({"index": integer(0, MAX_LAMPS - 1), "direction_fixture": UNIT_VECTOR},
                ["index", "direction_fixture"]),
    "lab_field_fixture_uT": FIELD_UT, "lab_field_source": text(1000), "magnetometer_calibration": MAG_CALIBRATION,
    "settings": obj({**LIGHT_SETTINGS, "sun_sigma_deg": number(1e-6, 180), "field_sigma_deg": number(1e-6, 180),
                     "mag_samples": integer(1, 10 ** 6)},
                    ["dark_readings", "threshold_sigma", "sun_sigma_deg", "field_sigma_deg", "mag_samples"])},
    ["faces", "poses", "lamp", "lab_field_fixture_uT", "lab_field_source", "settings"])

ATTITUDE_SETUP = obj({"lamp": integer(0, MAX_LAMPS - 1), "lamp_direction_fixture": UNIT_VECTOR,
                      "lab_field_fixture_uT": FIELD_UT, "lab_field_source": text(1000),
                      "poses": listing(obj({"name": NAME, "description": text(1000), "body_from_fixture": ROTATION},
                                           ["name", "description", "body_from_fixture"]), 1000, 1),
                      "magnetometer_calibration": MAG_CALIBRATION},
                     ["lamp", "lab_field_fixture_uT", "lab_field_source", "poses"])

SPECS = ProcedureSpecs(result_data=RESULT_DATA, result_main="poses",
                       events={**LIGHT_EVENTS, "attitude_setup": ATTITUDE_SETUP})


def log_specs() -> ProcedureSpecs:
    return SPECS
