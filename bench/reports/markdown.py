"""report.md: the run as a page of Markdown, for a pull request or a ticket."""

from __future__ import annotations

from typing import Any

from bench.reports.section import ReportSection, ReportTable
from bench.reports.text import format_limits, format_value, outcome_sentence
from bench.text_safety import markdown_inline as md


def _row(cells) -> str:
    """One table row; every cell is escaped, so no value can end its cell or format the page."""
    return "| " + " | ".join(md(c) for c in cells) + " |"


def _table(table: ReportTable) -> list[str]:
    lines = [f"### {md(table.title)}", "", _row(table.headers), "|" + "---|" * len(table.headers)]
    lines += [_row(row) for row in table.rows]
    return lines + [""]


def measurement_table(result: dict[str, Any]) -> ReportTable:
    return ReportTable("Measurements", ["measurement", "value", "unit", "limits", "outcome"],
                       [[m["name"], format_value(m["value"]), m["unit"], format_limits(m), m["outcome"]]
                        for m in result["measurements"]])


def run_facts(result: dict[str, Any]) -> list[tuple[str, str]]:
    return [("Procedure", f"{result['title']} ({result['procedure']})"), ("Unit serial", result["dut"]["serial"]),
            ("Station", result["station"]["name"]), ("Software", f"adcs-bench {result['software']['version']}"),
            ("Started", str(result["started"])), ("Duration", f"{format_value(result['duration_s'])} s"),
            ("Log", f"{(result.get('log') or {}).get('file', 'run.mcap')} "
                    f"(sha256 {(result.get('log') or {}).get('sha256', 'n/a')})")]


def markdown_report(result: dict[str, Any], section: ReportSection | None) -> str:
    lines = [f"# {md(result['title'] or result['procedure'])}: {md(result['outcome'])}", "",
             md(outcome_sentence(result)), ""]
    lines += [f"- **{md(k)}**: {md(v)}" for k, v in run_facts(result)]
    lines.append("")
    for w in result.get("warnings", []):
        lines.append(f"> Warning: {md(w)}")
    lines += ["", "## Steps", "", "| step | outcome | note |", "|---|---|---|"]
    lines += [_row([s["title"], s["outcome"], s["message"]]) for s in result["steps"]]
    lines += ["", "## Results", ""]
    lines += _table(measurement_table(result))
    if section is not None:
        lines += [f"## {md(section.title)}", ""]
        lines += [md(p) + "\n" for p in section.paragraphs]
        for table in section.tables:
            lines += _table(table)
        if section.figures:
            lines += ["Plots: see report.html.", ""]
    return "\n".join(lines)
