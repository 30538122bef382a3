"""The six-position accelerometer calibration: one folder (procedure, analysis, replay, report, limits)."""

from procedures.six_position.descriptor import DESCRIPTOR

__all__ = ["DESCRIPTOR"]
