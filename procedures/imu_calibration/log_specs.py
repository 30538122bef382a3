"""What an imu-calibration log holds for its re-analysis and report (the result's data and the capture_done
event) and the topics it writes: the IMU's samples."""

from __future__ import annotations

from bench.log import specs as s
from bench.log.schema import IMU_SAMPLES

FIT = {"matrix": s.MATRIX3, "offset": s.vector(3), "matrix_std_error": s.MATRIX3, "offset_std_error": s.vector(3)}
ACCEL = s.obj({**FIT, "residual_rms_g": s.result_number(0.0), "orientations": s.integer(0, 10 ** 6)},
              ["matrix", "offset"])
GYRO = s.obj({**FIT, "residual_rms_deg": s.result_number(0.0), "turns": s.integer(0, 10 ** 6)}, ["matrix", "offset"])
CAPTURE = s.obj({"samples": s.integer(1, 10 ** 9), "sample_rate_hz": s.number(1.0, 8000.0),
                 "init_s": s.number(0.0, 1e6), "temperature_c": s.number(-300, 300),
                 "gyro_range_dps": {"type": "integer", "enum": [250, 500, 1000, 2000]},
                 "accel_range_g": {"type": "integer", "enum": [2, 4, 8, 16]}},
                ["samples", "sample_rate_hz", "gyro_range_dps", "accel_range_g"])
RESULT_DATA = s.obj({"orientations_done": s.listing(s.NAME, 10_000), "capture": CAPTURE, "accel": ACCEL,
                     "gyro": GYRO, "intervals": s.listing(s.listing(s.integer(0, 10 ** 9), 2, 2), 10_000),
                     "threshold_multiple": s.number(0.0, 1e6)},
                    ["orientations_done"])  # a run stopped before its capture has only the first

SPECS = s.ProcedureSpecs(
    result_data=RESULT_DATA, result_main="orientations_done",
    events={"capture_done": s.obj({"samples": s.integer(1, 10 ** 9), "first_sample_time": s.TIME,
                                   "init_s": s.number(0.0, 1e6)}, ["samples", "first_sample_time", "init_s"])},
    topics=(IMU_SAMPLES,))


def log_specs() -> s.ProcedureSpecs:
    return SPECS
