"""report.html: one self-contained page (styles and plots inline), readable offline."""

from __future__ import annotations

import base64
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
from bench.text_safety import html_safe

_CSS = """
body{font-family:system-ui,sans-serif;margin:2em;max-width:70em;color:#222}
table{border-collapse:collapse;margin:0.5em 0 1.5em}td,th{border:1px solid #ccc;padding:0.25em 0.6em;text-align:left}
th{background:#f2f2f2}.PASS{color:#126b12;font-weight:bold}.FAIL,.ERROR{color:#b00;font-weight:bold}
.ABORTED,.SKIPPED{color:#a60;font-weight:bold}.banner{font-size:1.4em;padding:0.4em 0.8em;border-radius:4px}
.banner.PASS{background:#e3f5e3}.banner.FAIL,.banner.ERROR{background:#fbe3e3}.banner.ABORTED{background:#fdf1dc}
figure{margin:1em 0}figcaption{color:#555;font-size:0.9em}
"""


def _table(table: ReportTable, outcome_column: str | None = None) -> str:
    head = "".join(f"<th>{html_safe(h)}</th>" for h in table.headers)
    body = []
    idx = table.headers.index(outcome_column) if outcome_column in table.headers else -1
    for row in table.rows:
        cells = []
        for i, cell in enumerate(row):
            cls = f' class="{html_safe(cell)}"' if i == idx else ""
            cells.append(f"<td{cls}>{html_safe(cell)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<h3>{html_safe(table.title)}</h3><table><tr>{head}</tr>{''.join(body)}</table>"


def html_report(result: dict[str, Any], section: ReportSection | None) -> str:
    title = f"{result['title'] or result['procedure']}: {result['dut']['serial']}"
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html_safe(title)}</title>"
             f"<style>{_CSS}</style></head><body>", f"<h1>{html_safe(title)}</h1>",
             f"<p class='banner {html_safe(result['outcome'])}'>{html_safe(outcome_sentence(result))}</p>",
             "<table>" + "".join(f"<tr><th>{html_safe(k)}</th><td>{html_safe(v)}</td></tr>"
                                 for k, v in run_facts(result)) + "</table>"]
    for w in report_warnings(result):
        parts.append(f"<p><b>Warning:</b> {html_safe(w)}</p>")
    parts.append(_table(steps_table(result), "outcome"))
    done = steps_done_sentence(result)
    if done is not None:
        parts.append(f"<p>{html_safe(done)}</p>")
    parts += [f"<p>{html_safe(sentence)}</p>" for sentence in items_sentences(result)]
    parts.append(_table(measurement_table(result), "outcome") if result["measurements"]
                 else f"<h3>Measurements</h3><p>{html_safe(NO_MEASUREMENT)}</p>")
    if section is not None:
        parts.append(f"<h2>{html_safe(section.title)}</h2>")
        parts += [f"<p>{html_safe(p)}</p>" for p in section.paragraphs]
        for fig in section.figures:
            data = base64.b64encode(fig.png).decode("ascii")
            parts.append(f"<figure><img alt='{html_safe(fig.title)}' src='data:image/png;base64,{data}'>"
                         f"<figcaption>{html_safe(fig.title)}. {html_safe(fig.caption)}</figcaption></figure>")
        parts += [_table(t) for t in section.tables]
    parts.append("</body></html>\n")
    return "\n".join(parts)
