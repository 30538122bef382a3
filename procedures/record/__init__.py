"""The streaming capture ('bench record'): one folder (procedure, replay, limits)."""

from procedures.record.descriptor import DESCRIPTOR

__all__ = ["DESCRIPTOR"]
