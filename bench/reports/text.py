"""Number and limit formatting shared by every report."""

from __future__ import annotations

from typing import Any


def format_value(value: float | None) -> str:
    if value is None:
        return "n/a"
    if value == 0:
        return "0"
    magnitude = abs(value)
    if magnitude >= 1e5 or magnitude < 1e-3:
        return f"{value:.4g}"
    return f"{value:.4f}".rstrip("0").rstrip(".") if magnitude < 10 else f"{value:.3f}"


def format_limits(m: dict[str, Any]) -> str:
    low, high = m.get("low"), m.get("high")
    if low is None and high is None:
        return "none"
    if low is None:
        return f"≤ {high:g}"
    if high is None:
        return f"≥ {low:g}"
    return f"{low:g} … {high:g}"


def outcome_sentence(result: dict[str, Any]) -> str:
    outcome = result["outcome"]
    if outcome == "PASS":
        return "PASS: every measurement is within its limits."
    if outcome == "FAIL":
        failed = [m["name"] for m in result["measurements"] if m["outcome"] != "PASS"]
        return f"FAIL: outside limits: {', '.join(failed)}."
    if outcome == "ABORTED":
        return f"ABORTED: {result.get('aborted') or 'stopped by the operator'}."
    return f"ERROR: {result.get('error') or 'the run did not complete'}"
