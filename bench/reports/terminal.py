"""The summary table a technician sees at the end of a run.

Its texts (serial, names, units, messages) may come from a technician or a
log, so each is shown as plain, terminal-safe text: no escape sequence reaches
the terminal and no rich markup in a value is interpreted.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from bench.reports.text import format_limits, format_measurement, outcome_sentence
from bench.text_safety import safe_text

_COLOURS = {"PASS": "green", "FAIL": "red", "ERROR": "red", "ABORTED": "yellow"}


def print_summary(console: Console, result: dict[str, Any], run_dir: Path) -> None:
    table = Table(title=safe_text(f"{result['title']}: unit {result['dut']['serial']}"), title_justify="left")
    for column, justify in (("measurement", "left"), ("value", "right"), ("unit", "left"),
                            ("limits", "left"), ("outcome", "left")):
        table.add_column(column, justify=justify)
    for m in result["measurements"]:
        table.add_row(safe_text(m["name"]), safe_text(format_measurement(m)), safe_text(m["unit"]),
                      safe_text(format_limits(m)), safe_text(m["outcome"], _COLOURS.get(m["outcome"], "")))
    if result["measurements"]:
        console.print(table)
    colour = _COLOURS.get(result["outcome"], "")
    console.print(safe_text(outcome_sentence(result), f"bold {colour}".strip()), highlight=False)
    console.print(safe_text(f"Run folder: {run_dir}"), highlight=False)
