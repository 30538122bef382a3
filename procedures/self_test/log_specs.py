"""What a self-test log holds for its re-analysis and report (the result's data and the events read back) and
the topics it writes: the IMU's samples of the two captures."""

from __future__ import annotations

from bench.log import specs as s
from bench.log.schema import IMU_SAMPLES
from procedures.self_test.analysis import ABSOLUTE, FACTORY, MAG_AXES, OFF, ON

CODES = s.listing(s.integer(0, 255), 3, 3)
COUNTS = s.listing(s.integer(-32768, 32767), 3, 3)
AXIS_ROW = s.obj({"sensor": s.text(20, enum=["gyro", "accel", "magnetometer"]),
                  "axis": s.text(4, enum=["x", "y", "z", *MAG_AXES]), "code": s.integer(0, 255),
                  "otp_lsb": s.result_number(0, 1e6), "response_lsb": s.result_number(), "response": s.result_number(),
                  "unit": s.text(10, enum=["dps", "mg", "uT"]), "ratio": s.result_number(),
                  "criterion": s.text(20, enum=[FACTORY, ABSOLUTE]), "raw_counts": s.integer(-32768, 32767),
                  "asa": s.integer(0, 255), "adjusted_counts": s.result_number(), "bits": s.integer(14, 16),
                  "range_lsb": s.listing(s.integer(-32768, 32767), 2, 2)},
                 ["sensor", "axis", "response", "unit"])
RESULT_DATA = s.obj({"imu": s.obj({"gyro_range_dps": {"type": "integer", "enum": [250, 500, 1000, 2000]},
                                   "accel_range_g": {"type": "integer", "enum": [2, 4, 8, 16]},
                                   "sample_rate_hz": s.number(1.0, 32000.0), "dlpf_cfg": s.integer(0, 7),
                                   "accel_dlpf_cfg": s.integer(0, 7), "samples": s.integer(1, 10 ** 6)},
                                  ["gyro_range_dps", "accel_range_g"]),
                     "axes": s.listing(AXIS_ROW, 9)}, ["imu"])

SPECS = s.ProcedureSpecs(
    result_data=RESULT_DATA, result_main="axes",
    events={"capture_done": s.obj({"phase": s.text(20, enum=[OFF, ON]), "samples": s.integer(1, 10 ** 6),
                                   "first_sample_time": s.TIME}, ["phase", "samples", "first_sample_time"]),
            "trim_codes": s.obj({"gyro": CODES, "accel": CODES}, ["gyro", "accel"]),
            "mag_self_test": s.obj({"raw_counts": COUNTS, "asa": CODES, "bits": {"type": "integer", "enum": [14, 16]},
                                    "overflow": s.BOOL}, ["raw_counts", "asa", "bits"])},
    topics=(IMU_SAMPLES,), prompts=False)


def log_specs() -> s.ProcedureSpecs:
    return SPECS
