"""The result document (result.json), built from a run record. Every report is made from it."""

from __future__ import annotations

import socket
from typing import Any

from bench.run.clock import iso_time
from bench.run.records import Outcome, RunRecord

RESULT_SCHEMA = "adcs-bench/result/1"


def build_result(record: RunRecord, outcome: Outcome) -> dict[str, Any]:
    return {
        "schema": RESULT_SCHEMA,
        "procedure": record.procedure,
        "title": record.title,
        "outcome": outcome.value,
        "dut": {"serial": record.serial},
        "station": {"name": record.station},
        "host": _hostname(),  # the computer that ran the bench (junit.xml's hostname)
        "software": {"name": "adcs-bench", "version": record.software_version},
        "started": iso_time(record.started),
        "ended": iso_time(record.ended),
        "duration_s": None if record.ended is None else round(record.ended - record.started, 6),
        "error": record.error,
        "aborted": record.aborted,
        "warnings": record.stated_warnings(),
        "steps": [s.as_dict() for s in record.steps],
        "measurements": [m.as_dict() for m in record.measurements],
        "data": record.data,
        "calibration": record.calibration,
    }


def _hostname() -> str:
    """This computer's name, or 'localhost' when it has none (as JUnit readers expect)."""
    try:
        return socket.gethostname() or "localhost"
    except OSError:
        return "localhost"
