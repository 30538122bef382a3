"""The attitude check (QUEST against the fixture's poses): one folder (procedure, analysis, replay, report,
limits)."""

from procedures.attitude_check.descriptor import DESCRIPTOR

__all__ = ["DESCRIPTOR"]
