"""Report sections per procedure, looked up by procedure name."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from bench.reports.section import ReportSection
from procedures.attitude_check.report import attitude_check_section
from procedures.six_position.report import six_position_section
from procedures.sun_vector.report import sun_vector_section

SECTIONS: dict[str, Callable[[dict[str, Any]], ReportSection | None]] = {
    "six-position": six_position_section,
    "sun-vector": sun_vector_section,
    "attitude-check": attitude_check_section,
}


def section_for(result: dict[str, Any]) -> ReportSection | None:
    make = SECTIONS.get(result["procedure"])
    return make(result) if make is not None else None
