"""What a noise log holds for its re-analysis and report (the result's data and the capture_done event) and
the topics it writes: the IMU's samples and the jig's placement."""

from __future__ import annotations

from bench.log import specs as s
from bench.log.schema import FIXTURE_STATE, IMU_SAMPLES

MAX_TAUS = 10_000
CURVE = s.listing(s.result_number(0.0), MAX_TAUS)
AXIS_ALLAN = s.obj({"tau_s": s.listing(s.number(0.0, 1e7), MAX_TAUS), "adev": CURVE, "lower": CURVE,
                    "upper": CURVE, "stride": s.listing(s.integer(1, 10 ** 9), MAX_TAUS)},
                   ["tau_s", "adev", "lower", "upper"])  # stride: since the streaming ADEV (absent before)
SENSOR_ALLAN = s.obj({"unit": s.text(20), "axes": s.obj({a: AXIS_ALLAN for a in "xyz"}, list("xyz"))},
                     ["unit", "axes"])
TERMS = s.obj({"random_walk": s.result_number(), "random_walk_sigma": s.result_number(),
               "bias_instability": s.result_number(), "bias_instability_sigma": s.result_number(),
               "floor_tau_s": s.result_number(), "rate_random_walk": s.result_number(),
               "rate_random_walk_sigma": s.result_number(), "rate_random_walk_is_upper_bound": s.BOOL,
               "bias_instability_is_upper_bound": s.BOOL},
              ["random_walk", "bias_instability", "rate_random_walk", "rate_random_walk_is_upper_bound"])
SENSOR_TERMS = s.obj({a: TERMS for a in "xyz"}, list("xyz"))
CAPTURE = s.obj({"position": s.NAME, "samples": s.integer(1, 10 ** 9), "duration_s": s.number(0, 1e6),
                 "sample_rate_hz": s.number(1.0, 8000.0),
                 "gyro_range_dps": {"type": "integer", "enum": [250, 500, 1000, 2000]},
                 "accel_range_g": {"type": "integer", "enum": [2, 4, 8, 16]},
                 "first_sample_time": s.TIME, "temperature_c": s.number(-300, 300),
                 "restarts": s.integer(0, 10 ** 6), "die_start_c": s.number(-300, 300, null=True),
                 "die_end_c": s.number(-300, 300, null=True)},
                ["position", "samples", "sample_rate_hz", "gyro_range_dps", "accel_range_g"])

RESULT_DATA = s.obj({"allan": s.obj({"gyro": SENSOR_ALLAN, "accel": SENSOR_ALLAN}, ["gyro", "accel"]),
                     "noise": s.obj({"gyro": SENSOR_TERMS, "accel": SENSOR_TERMS}, ["gyro", "accel"]),
                     "datasheet": s.obj({"gyro_dps_per_rthz": s.number(0, 1e6),
                                         "accel_ug_per_rthz": s.number(0, 1e9)}),
                     "capture": CAPTURE,
                     "soak": s.obj({"soak_s": s.number(0, 1e6), "die_c": s.number(-300, 300),
                                    "rate_c_per_min": s.number(), "max_rate_c_per_min": s.number(0, 1e6),
                                    "window_s": s.number(0, 1e6)}, ["soak_s", "die_c"])},
                    ["allan", "noise", "capture"])

SPECS = s.ProcedureSpecs(
    result_data=RESULT_DATA, result_main="allan",
    events={"capture_done": s.obj({"samples": s.integer(1, 10 ** 9), "first_sample_time": s.TIME},
                                  ["samples", "first_sample_time"])},
    topics=(IMU_SAMPLES, FIXTURE_STATE))


def log_specs() -> s.ProcedureSpecs:
    return SPECS
