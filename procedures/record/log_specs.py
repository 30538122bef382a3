"""What a streaming capture's log holds beyond the framework's topics: the samples of every sensor it streams,
and with --calibration the calibrated samples beside them and the calibration applied (its replay reads it)."""

from __future__ import annotations

from bench.log import specs as s
from bench.log.schema import IMU_CALIBRATED, IMU_SAMPLES, LIGHT_READING, MAG_CALIBRATED, MAG_SAMPLE

UNIT_CALIBRATION = {**s.UNIT_CALIBRATION,
                    "properties": {**s.UNIT_CALIBRATION["properties"],
                                   "accel_range_g": {"type": "integer", "enum": [2, 4, 8, 16]},
                                   "gyro_range_dps": {"type": "integer", "enum": [250, 500, 1000, 2000]}},
                    "required": [*s.UNIT_CALIBRATION["required"], "accel_range_g", "gyro_range_dps"]}

SPECS = s.ProcedureSpecs(topics=(IMU_SAMPLES, MAG_SAMPLE, LIGHT_READING, IMU_CALIBRATED, MAG_CALIBRATED),
                         events={"unit_calibration": UNIT_CALIBRATION}, prompts=False)  # it asks nothing


def log_specs() -> s.ProcedureSpecs:
    return SPECS
