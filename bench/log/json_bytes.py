"""A log message's JSON, as every message of a run log is written: compact, numpy values as their plain kin."""

from __future__ import annotations

import json
from typing import Any

import numpy as np


def plain(value: Any) -> Any:
    """numpy scalars and arrays as the JSON numbers, booleans and lists they stand for (a field computed with
    numpy must not be able to stop a run from being logged)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"a {type(value).__name__} cannot go into the run log as JSON")


def json_bytes(message: Any) -> bytes:
    """A message's JSON as every log message is written: compact, numpy values as their plain kin."""
    return json.dumps(message, separators=(",", ":"), default=plain).encode()
