"""What a six-position log holds for its re-analysis and report (the result's data and the capture_done event),
the topics it writes and their Foxglove twin: the unit's attitude on the jig, where the jig knows it."""

from __future__ import annotations

from bench.analysis.six_position import POSITIONS
from bench.log import foxglove
from bench.log.schema import FIXTURE_STATE, IMU_SAMPLES
from bench.log.specs import (
    MATRIX3,
    MAX_NAME,
    NAME,
    ProcedureSpecs,
    integer,
    listing,
    number,
    obj,
    result_number,
    text,
    vector,
)

POSITION_KEYS = [p.key for p in POSITIONS]

RESULT_DATA = obj({
    "imu": obj({"accel_range_g": {"type": "integer", "enum": [2, 4, 8, 16]}}, ["accel_range_g"]),
    "positions": listing(obj({"key": text(MAX_NAME, enum=POSITION_KEYS), "seed_label": NAME,
                              "expected_g": vector(3), "raw_g": vector(3), "calibrated_g": vector(3, null=True),
                              "residual_mg": result_number(), "samples": integer(0, 10 ** 9),
                              "temperature_c": number(-300, 300), "attempts": integer(0, 10 ** 6),
                              "captures_discarded": integer(0, 10 ** 6)},
                             ["key", "seed_label", "expected_g", "raw_g", "samples", "temperature_c"]), 6),
    "calibration": obj({"matrix": MATRIX3, "offset": vector(3), "offset_std_error": vector(3)},
                       ["matrix", "offset", "offset_std_error"], null=True)}, ["imu"])

SPECS = ProcedureSpecs(
    result_data=RESULT_DATA, result_main="positions",
    events={"capture_done": obj({"position": text(MAX_NAME, enum=POSITION_KEYS), "samples": integer(1, 10 ** 9)},
                                ["position", "samples"])},
    topics=(IMU_SAMPLES, FIXTURE_STATE),
    # the jig's pose of the unit at each position (the emulated jig knows it; a real one logs null: none drawn)
    foxglove=(foxglove.transforms(FIXTURE_STATE.name, "/foxglove/unit_pose", parent="lab",
                                  children={"unit": "body_from_lab_quaternion"}),))


def log_specs() -> ProcedureSpecs:
    return SPECS
