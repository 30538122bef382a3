"""report.md: the run as a page of Markdown, for a pull request or a ticket."""

from __future__ import annotations

from typing import Any

from bench.reports.section import ReportSection, ReportTable
from bench.reports.text import format_limits, format_value, outcome_sentence


def _table(table: ReportTable) -> list[str]:
    def esc(cell: str) -> str:
        return str(cell).replace("|", "\\|").replace("\n", " ")

    lines = [f"### {table.title}", "", "| " + " | ".join(esc(h) for h in table.headers) + " |",
             "|" + "---|" * len(table.headers)]
    lines += ["| " + " | ".join(esc(c) for c in row) + " |" for row in table.rows]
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
    lines = [f"# {result['title'] or result['procedure']}: {result['outcome']}", "", outcome_sentence(result), ""]
    lines += [f"- **{k}**: {v}" for k, v in run_facts(result)]
    lines.append("")
    for w in result.get("warnings", []):
        lines.append(f"> Warning: {w}")
    lines += ["", "## Steps", "", "| step | outcome | note |", "|---|---|---|"]
    lines += [f"| {s['title']} | {s['outcome']} | {s['message']} |" for s in result["steps"]]
    lines += ["", "## Results", ""]
    lines += _table(measurement_table(result))
    if section is not None:
        lines += [f"## {section.title}", ""]
        lines += [p + "\n" for p in section.paragraphs]
        for table in section.tables:
            lines += _table(table)
        if section.figures:
            lines += ["Plots: see report.html.", ""]
    return "\n".join(lines)
