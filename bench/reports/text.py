"""Number and limit formatting shared by every report.

A measurement's value is shown to its declared resolution (``"resolution"`` in its result entry, in its
unit; a log from before resolutions takes the unit's default), so floating-point dust such as 1.272e-14
where the computation meant 0 reads as 0, and a column of one measurement has one number of decimals.
"""

from __future__ import annotations

import math
from typing import Any

from bench.run.records import default_resolution, usable_resolution

MAX_DECIMALS = 9  # a resolution finer than 1e-9 of the unit is shown to 9 decimals


def format_value(value: float | None) -> str:
    """A number without a declared resolution: four significant decimals, or scientific when tiny or huge."""
    if value is None:
        return "n/a"
    if value == 0:
        return "0"
    magnitude = abs(value)
    if magnitude >= 1e5 or magnitude < 1e-3:
        return f"{value:.4g}"
    return f"{value:.4f}".rstrip("0").rstrip(".") if magnitude < 10 else f"{value:.3f}"


def decimals_of(resolution: float) -> int:
    """Decimals that show a step of ``resolution``: 0.001 -> 3, 0.25 -> 2, 1 -> 0, 10 -> 0."""
    if resolution >= 1:
        return 0
    return min(MAX_DECIMALS, max(0, math.ceil(-math.log10(resolution) - 1e-9)))


def format_resolved(value: float | None, resolution: float) -> str:
    """``value`` rounded to a multiple of ``resolution`` and shown with the decimals that step needs; what
    rounds to zero is "0" (never "-0.000"); a magnitude of 1e9 or more is shown in scientific notation."""
    if value is None or isinstance(value, bool) or not isinstance(value, (int, float)):
        return "n/a"
    if not math.isfinite(value):
        return "n/a"
    if abs(value) >= 1e9:
        return f"{value:.6g}"
    rounded = round(value / resolution) * resolution
    if rounded == 0:
        return "0"
    return f"{rounded:.{decimals_of(resolution)}f}"


def resolution_of(m: dict[str, Any]) -> float:
    """The measurement's declared resolution, or its unit's default."""
    declared = usable_resolution(m.get("resolution"))
    return declared if declared is not None else default_resolution(str(m.get("unit", "")))


def format_measurement(m: dict[str, Any]) -> str:
    """A measurement's value (its result entry) to its resolution."""
    return format_resolved(m.get("value"), resolution_of(m))


def format_limits(m: dict[str, Any]) -> str:
    low, high = m.get("low"), m.get("high")
    if low is None and high is None:
        return "none"
    if low is None:
        return f"≤ {high:g}"
    if high is None:
        return f"≥ {low:g}"
    return f"{low:g} … {high:g}"


LISTED_FAILURES = 3  # a FAIL outside more limits than this is counted in the verdict, the table naming them


def outcome_sentence(result: dict[str, Any]) -> str:
    """The outcome in one sentence (terminal and reports alike); a FAIL outside many limits is counted rather
    than listed: the measurement table beside it names them."""
    outcome = result["outcome"]
    if outcome == "PASS":
        return "PASS: every measurement is within its limits."
    if outcome == "FAIL":
        failed = [m["name"] for m in result["measurements"] if m["outcome"] != "PASS"]
        if len(failed) > LISTED_FAILURES:
            return f"FAIL: {len(failed)} of {len(result['measurements'])} measurements outside their limits."
        return f"FAIL: outside limits: {', '.join(failed)}."
    if outcome == "ABORTED":
        return f"ABORTED: {result.get('aborted') or 'stopped by the operator'}."
    return f"ERROR: {result.get('error') or 'the run did not complete'}"
