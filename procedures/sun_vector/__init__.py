"""The light-panel sun-vector test: one folder (procedure, analysis, replay, report, limits)."""

from procedures.sun_vector.descriptor import DESCRIPTOR

__all__ = ["DESCRIPTOR"]
