"""What a thermal log holds for its re-analysis and report (the result's data and the setpoint_done events) and
the topics it writes: the IMU's samples and /fixture/state (the jig's placement, the chamber's state at every
set point)."""

from __future__ import annotations

from bench.log import specs as s
from bench.log.schema import FIXTURE_STATE, IMU_SAMPLES

MAX_SETPOINTS = 200
TEMPERATURE = s.number(-300.0, 300.0)
LEG = s.text(10, enum=["up", "down", "warm-up"])
COUNTS = s.vector(3, s.number(-32768.0, 32767.0))
# a set point's six-position round (an automated jig): each position's mean raw counts, what re-analysis fits
POSITION_MEAN = s.obj({"position": s.NAME, "expected_g": s.vector(3, s.number(-1.001, 1.001)),
                       "accel_counts": COUNTS, "samples": s.integer(1, 10 ** 9), "die_c": TEMPERATURE},
                      ["position", "expected_g", "accel_counts"])
SIX_POSITION = s.obj({"lsb_per_g": s.number(1.0, 1e6), "die_c": TEMPERATURE,
                      "positions": s.listing(POSITION_MEAN, 6, 6),
                      "zero_g_offset_mg": s.vector(3, s.result_number()),
                      "sensitivity_error_pct": s.vector(3, s.result_number()),
                      "max_position_residual_mg": s.result_number()},
                     ["lsb_per_g", "die_c", "positions"])
POINT = s.obj({"index": s.integer(0, MAX_SETPOINTS), "set_point_c": s.number(-300.0, 300.0, null=True),
               "leg": LEG, "air_c": s.number(-300.0, 300.0, null=True), "soak_s": s.number(0.0, 1e7),
               "position": s.NAME, "expected_g": s.vector(3, s.number(-1.001, 1.001)),
               "samples": s.integer(1, 10 ** 9), "die_c": TEMPERATURE, "gyro_dps": s.vector(3, s.number(-1e4, 1e4)),
               "accel_g": s.vector(3, s.number(-100.0, 100.0)), "mag_uT": s.FIELD_UT,
               "mag_samples": s.integer(1, 10 ** 9), "six_position": SIX_POSITION},
              ["leg", "die_c", "gyro_dps", "accel_g", "expected_g", "mag_uT"])
LINEAR = s.obj({"intercept": s.result_number(), "intercept_sigma": s.result_number(),
                "slope_sigma": s.result_number(), "residual_rms": s.result_number()},
               ["intercept", "residual_rms"])
POLYNOMIAL = s.obj({"order": s.integer(0, 3), "coefficients": s.vector(4, s.result_number()),
                    "standard_errors": s.vector(4, s.result_number()), "residual_rms": s.result_number(),
                    "cv_scores": s.listing(s.result_number(), 4)},
                   ["order", "coefficients", "standard_errors", "residual_rms"])
LINEARS = s.obj({a: LINEAR for a in "xyz"}, list("xyz"))
FIT = s.obj({"reference_c": TEMPERATURE, "gyro": s.obj({a: POLYNOMIAL for a in "xyz"}, list("xyz")),
             "accel": LINEARS, "mag": LINEARS, "accel_fixed_pose": LINEARS, "accel_scale": LINEARS,
             "accel_route": s.text(20, enum=["six-position"])},
            ["reference_c", "gyro", "accel", "mag"])
RESULT_DATA = s.obj({"setpoints": s.listing(POINT, MAX_SETPOINTS),
                     "setpoints_done": s.listing(s.NAME, MAX_SETPOINTS), "fit": FIT,
                     "resumed_from": s.text(s.MAX_PATH)})
PLAN = s.obj({"setpoints": s.listing(s.obj({"set_point_c": s.number(-300.0, 300.0, null=True), "leg": LEG},
                                           ["set_point_c", "leg"]), MAX_SETPOINTS, 1),
              "resumed_from": s.text(s.MAX_PATH, null=True), "six_position": s.BOOL}, ["setpoints"])

SPECS = s.ProcedureSpecs(result_data=RESULT_DATA, result_main="setpoints",
                         events={"setpoint_done": POINT, "plan": PLAN}, topics=(IMU_SAMPLES, FIXTURE_STATE))


def log_specs() -> s.ProcedureSpecs:
    return SPECS
