"""The summary table a technician sees at the end of a run."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from bench.reports.text import format_limits, format_value, outcome_sentence

_COLOURS = {"PASS": "green", "FAIL": "red", "ERROR": "red", "ABORTED": "yellow"}


def print_summary(console: Console, result: dict[str, Any], run_dir: Path) -> None:
    table = Table(title=f"{result['title']}: unit {result['dut']['serial']}", title_justify="left")
    for column, justify in (("measurement", "left"), ("value", "right"), ("unit", "left"),
                            ("limits", "left"), ("outcome", "left")):
        table.add_column(column, justify=justify)
    for m in result["measurements"]:
        colour = _COLOURS.get(m["outcome"], "")
        table.add_row(m["name"], format_value(m["value"]), m["unit"], format_limits(m),
                      f"[{colour}]{m['outcome']}[/{colour}]")
    if result["measurements"]:
        console.print(table)
    colour = _COLOURS.get(result["outcome"], "")
    console.print(outcome_sentence(result), style=f"bold {colour}", markup=False, highlight=False)
    console.print(f"Run folder: {run_dir}", markup=False, highlight=False)
