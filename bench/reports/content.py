"""What report.md and report.html both say about a run, as plain tables and sentences.

The run's reason to stop (its error or abort) is said once, in the outcome sentence at the top: the step
that ended the run points to it instead of repeating it, and a warning that only restates it is left out.
A run that ended early still shows the measurements it took and which steps were done, and which of the
procedure's items (positions, poses...) were done or skipped: a procedure that takes items in turn keeps
``data.<items>_done`` and ``data.<items>_skipped`` (lists of their names) in its result from the first one on.
"""

from __future__ import annotations

from typing import Any

from bench.reports.section import ReportTable
from bench.reports.text import format_limits, format_measurement, format_value

ENDED_HERE = "the run ended here (see the reason above)"
NO_MEASUREMENT = "No measurement was taken."


def _stop_reason(result: dict[str, Any]) -> str | None:
    return result.get("aborted") or result.get("error")


def _restates(text: str, reason: str | None) -> bool:
    """``text`` says nothing but ``reason`` (e.g. "aborted: <reason>" or the reason itself)."""
    if not reason or not text:
        return False
    return text.strip().rstrip(".").endswith(reason.strip().rstrip("."))


def measurement_table(result: dict[str, Any]) -> ReportTable:
    """Every measurement the run took, each to its resolution."""
    return ReportTable("Measurements", ["measurement", "value", "unit", "limits", "outcome"],
                       [[m["name"], format_measurement(m), m["unit"], format_limits(m), m["outcome"]]
                        for m in result["measurements"]])


def steps_table(result: dict[str, Any]) -> ReportTable:
    reason = _stop_reason(result)
    rows = []
    for s in result["steps"]:
        note = s["message"]
        if s["outcome"] in ("ERROR", "ABORTED") and _restates(note, reason):
            note = ENDED_HERE
        rows.append([s["title"], s["outcome"], note])
    return ReportTable("Steps", ["step", "outcome", "note"], rows)


def steps_done_sentence(result: dict[str, Any]) -> str | None:
    """For a run that ended early: how many steps were done and which measurements were taken."""
    if result["outcome"] not in ("ERROR", "ABORTED"):
        return None
    steps = result["steps"]
    done = [s for s in steps if s["outcome"] in ("PASS", "FAIL")]
    taken = len(result["measurements"])
    sentence = f"{len(done)} of {len(steps)} steps were done before the run ended"
    ended = next((s for s in steps if s["outcome"] in ("ERROR", "ABORTED")), None)
    if ended is not None:
        sentence += f" in '{ended['title']}'"
    if taken:
        return sentence + f"; the {taken} measurement{'s' if taken != 1 else ''} taken until then are below."
    return sentence + "; no measurement had been taken yet."


DONE, SKIPPED = "_done", "_skipped"


def _names(value: Any) -> list[str] | None:
    """A list of item names from the result (which may come from a damaged log): None unless it is a list."""
    return [str(v) for v in value] if isinstance(value, list) else None


def items_sentences(result: dict[str, Any]) -> list[str]:
    """Which items were done and which skipped: both for a run that ended early (what was done is in its log),
    the skipped ones for a run that went to its end; one sentence per kind of item, in the result's order."""
    data = result.get("data")
    if not isinstance(data, dict):
        return []
    early = result["outcome"] in ("ERROR", "ABORTED")
    kinds = dict.fromkeys(key.removesuffix(DONE).removesuffix(SKIPPED) for key in data
                          if isinstance(key, str) and key.endswith((DONE, SKIPPED)) and _names(data[key]) is not None)
    sentences = []
    for kind in kinds:
        label = kind.replace("_", " ")
        done, skipped = _names(data.get(kind + DONE)), _names(data.get(kind + SKIPPED)) or []
        parts = []
        if early and done is not None:
            parts.append(f"{label.capitalize()} done before the run ended: {', '.join(done) or 'none'}"
                         + (" (their data are in the log)" if done else ""))
        if skipped:
            parts.append(f"{label} skipped: {', '.join(skipped)}" if parts else
                         f"{label.capitalize()} skipped: {', '.join(skipped)}")
        if parts:
            sentences.append("; ".join(parts) + ".")
    return sentences


def report_warnings(result: dict[str, Any]) -> list[str]:
    """The run's warnings, without those that only restate why it stopped (said once, at the top), and each
    warning once (five wrong placements give one line with its count, not five)."""
    reason = _stop_reason(result)
    kept: dict[str, int] = {}  # each warning once, in the order first given, with how often it came
    for w in result.get("warnings", []):
        if not _restates(w, reason):
            kept[w] = kept.get(w, 0) + 1
    return [w if n == 1 else f"{w} ({n} times)" for w, n in kept.items()]


def run_facts(result: dict[str, Any]) -> list[tuple[str, str]]:
    return [("Procedure", f"{result['title']} ({result['procedure']})"), ("Unit serial", result["dut"]["serial"]),
            ("Station", result["station"]["name"]), ("Software", f"adcs-bench {result['software']['version']}"),
            ("Started", str(result["started"])), ("Duration", f"{format_value(result['duration_s'])} s"),
            ("Log", f"{(result.get('log') or {}).get('file', 'run.mcap')} "
                    f"(sha256 {(result.get('log') or {}).get('sha256', 'n/a')})")]
