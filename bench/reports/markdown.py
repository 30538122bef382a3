"""report.md: the run as a page of Markdown, for a pull request or a ticket.

Its plots are PNG files beside it (written by :func:`bench.reports.write_reports`), linked by name, so the
page shows them wherever the run folder is opened (a Markdown viewer, a forge, a ticket's attachments).
"""

from __future__ import annotations

from typing import Any

from bench.reports.content import (
    NO_MEASUREMENT,
    items_sentences,
    measurement_table,
    report_warnings,
    run_facts,
    steps_done_sentence,
    steps_table,
)
from bench.reports.section import ReportSection, ReportTable
from bench.reports.text import outcome_sentence
from bench.text_safety import markdown_inline as md

__all__ = ["markdown_report", "measurement_table", "run_facts"]


def _row(cells) -> str:
    """One table row; every cell is escaped, so no value can end its cell or format the page."""
    return "| " + " | ".join(md(c) for c in cells) + " |"


def _table(table: ReportTable, level: str = "###") -> list[str]:
    lines = [f"{level} {md(table.title)}", "", _row(table.headers), "|" + "---|" * len(table.headers)]
    lines += [_row(row) for row in table.rows]
    return lines + [""]


def _figures(section: ReportSection, files: list[str]) -> list[str]:
    """Each figure as an image link to its PNG (``files``, in the section's order) with its caption."""
    lines = []
    for figure, name in zip(section.figures, files, strict=False):
        lines += [f"![{md(figure.title)}]({name})", "", f"*{md(figure.title)}.* {md(figure.caption)}".rstrip(), ""]
    return lines


def markdown_report(result: dict[str, Any], section: ReportSection | None,
                    figure_files: list[str] | None = None) -> str:
    """The page; ``figure_files`` are the PNG names of the section's figures (none: no plot is linked)."""
    lines = [f"# {md(result['title'] or result['procedure'])}: {md(result['outcome'])}", "",
             md(outcome_sentence(result)), ""]
    lines += [f"- **{md(k)}**: {md(v)}" for k, v in run_facts(result)]
    lines.append("")
    for w in report_warnings(result):
        lines.append(f"> Warning: {md(w)}")
    lines.append("")
    lines += _table(steps_table(result), "##")
    done = steps_done_sentence(result)
    if done is not None:
        lines += [md(done), ""]
    for sentence in items_sentences(result):
        lines += [md(sentence), ""]
    lines += ["## Results", ""]
    lines += _table(measurement_table(result)) if result["measurements"] else [NO_MEASUREMENT, ""]
    if section is not None:
        lines += [f"## {md(section.title)}", ""]
        lines += [md(p) + "\n" for p in section.paragraphs]
        for table in section.tables:
            lines += _table(table)
        lines += _figures(section, figure_files or [])
    return "\n".join(lines)
