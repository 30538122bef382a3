"""What a streaming capture's log holds beyond the framework's topics: the samples of every sensor it streams."""

from __future__ import annotations

from bench.log.schema import IMU_SAMPLE, LIGHT_READING, MAG_SAMPLE
from bench.log.specs import ProcedureSpecs

SPECS = ProcedureSpecs(topics=(IMU_SAMPLE, MAG_SAMPLE, LIGHT_READING), prompts=False)  # it asks nothing


def log_specs() -> ProcedureSpecs:
    return SPECS
