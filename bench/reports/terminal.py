"""The summary a technician sees at the end of a run: the table, the verdict, its cause and what to do next.

Its texts (serial, names, units, messages) may come from a technician or a
log, so each is shown as plain, terminal-safe text: no escape sequence reaches
the terminal and no rich markup in a value is interpreted.

A calibrating run has two verdicts, shown apart: the calibration it wrote
(where, and how good it is) and the unit as measured, whose outcome is the
exit code's. A FAIL over many measurements is counted, not listed (the table
above lists them), so that the cause and the next command stay in view.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from bench.reports.text import format_limits, format_measurement, outcome_sentence
from bench.run.advice import Advice
from bench.text_safety import safe_text

_COLOURS = {"PASS": "green", "FAIL": "red", "ERROR": "red", "ABORTED": "yellow"}


def print_summary(console: Console, result: dict[str, Any], run_dir: Path, advice: Advice | None = None) -> None:
    table = Table(title=safe_text(f"{result['title']}: unit {result['dut']['serial']}"), title_justify="left")
    for column, justify in (("measurement", "left"), ("value", "right"), ("unit", "left"),
                            ("limits", "left"), ("outcome", "left")):
        table.add_column(column, justify=justify)
    for m in result["measurements"]:
        table.add_row(safe_text(m["name"]), safe_text(format_measurement(m)), safe_text(m["unit"]),
                      safe_text(format_limits(m)), safe_text(m["outcome"], _COLOURS.get(m["outcome"], "")))
    if result["measurements"]:
        console.print(table)
    for line, style in summary_lines(result, advice):  # a command is not wrapped: it must copy whole
        console.print(safe_text(line, style), highlight=False, soft_wrap=line.startswith(("Next: ", "Then: ")))
    console.print(safe_text(f"Run folder: {run_dir}"), highlight=False)


def summary_lines(result: dict[str, Any], advice: Advice | None) -> list[tuple[str, str]]:
    """(text, style) of the lines under the table: the calibration written, the verdict, its cause, the next
    command."""
    colour = _COLOURS.get(result["outcome"], "")
    verdict = outcome_sentence(result)  # as the reports give it
    if advice is None:
        return [(verdict, f"bold {colour}".strip())]
    lines = []
    if advice.calibration:
        written = not advice.calibration.lower().startswith("no ")
        lines.append((f"Calibration: {advice.calibration}.", "bold green" if written else "bold yellow"))
        verdict = f"Unit as measured: {verdict}"
    lines.append((verdict, f"bold {colour}".strip()))
    if advice.cause:
        lines.append((f"Cause: {advice.cause}.", ""))
    if advice.next_command:
        lines.append((f"Next: {advice.next_command}", "bold"))
    if advice.then_command:
        lines.append((f"Then: {advice.then_command}", "bold"))
    return lines
