"""What a magnetometer calibration's log holds for its re-analysis and report (the result's data and the
events read back) and the topics it writes: the IMU's samples and the magnetometer's."""

from __future__ import annotations

from bench.log import specs as s
from bench.log.schema import IMU_SAMPLES, MAG_SAMPLE

VEC3 = s.listing(s.result_number(), 3, 3)
CAPTURE = s.obj({"sample_rate_hz": s.number(1.0, 32000.0), "accel_range_g": s.integer(2, 16),
                 "magnetometer_path": s.text(20, enum=["bypass", "i2c-master"]), "cells": s.integer(26, 42),
                 "coverage_goal": s.number(0.0, 1.0), "timeout_s": s.number(0.0, 1e6),
                 "field_samples": s.integer(0, 10 ** 9), "overflowed_samples": s.integer(0, 10 ** 9),
                 "accel_samples": s.integer(0, 10 ** 9)},
                ["sample_rate_hz", "cells"])
FIT = s.obj({"matrix": s.listing(VEC3, 3, 3), "hard_iron_uT": VEC3, "cell_counts": s.listing(s.integer(0, 10 ** 9),
                                                                                               42, 26),
             "cells": s.integer(26, 42), "sphere_hard_iron_uT": VEC3, "still_moments": s.integer(0, 10 ** 6),
             "semi_axes_uT": VEC3},
            ["matrix", "hard_iron_uT", "cell_counts", "cells"])
RESULT_DATA = s.obj({"capture": CAPTURE, "fit": FIT}, ["capture"])

SPECS = s.ProcedureSpecs(
    result_data=RESULT_DATA, result_main="fit",
    events={"capture_done": s.obj({"field_samples": s.integer(0, 10 ** 9), "overflowed": s.integer(0, 10 ** 9),
                                   "accel_lsb_per_g": s.number(1.0, 1e6), "rate_hz": s.number(1.0, 32000.0),
                                   "cells": s.integer(26, 42), "survey_field_uT": s.number(0.0, 1e4, null=True),
                                   "emulated_hands": s.BOOL,
                                   "accel_calibration": s.obj({"matrix": s.MATRIX3, "offset": s.vector(3)},
                                                              ["matrix", "offset"], null=True),
                                   "accel_from_moments": s.obj({"matrix": s.MATRIX3, "offset": s.vector(3)},
                                                               ["matrix", "offset"], null=True)},
                                  ["field_samples", "accel_lsb_per_g", "rate_hz", "cells"]),
            "stopped_by_technician": s.obj({"tick": s.integer(1, 10 ** 7), "elapsed_s": s.number(0.0, 1e7)},
                                           ["tick"])},
    topics=(IMU_SAMPLES, MAG_SAMPLE), prompts=True)


def log_specs() -> s.ProcedureSpecs:
    return SPECS
