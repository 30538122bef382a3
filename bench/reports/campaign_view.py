"""``bench log campaign`` on a terminal: a block per log, the pass rate per unit, and the spread across units.

Each log is a line (serial, procedure, date, outcome, which of its unit's runs) with its key results folded
beneath it, whole "name value unit" items to a line, so the campaign stays readable at 80 columns as at
200. Every text comes from a log and is shown as plain, terminal-safe text.

It prints what :mod:`bench.log.campaign` found (its rows and :func:`~bench.log.campaign.campaign_document`),
which sits above the reports and hands them in: the rows are taken as they are, by their fields.
"""

from __future__ import annotations

from typing import Any

from rich.console import Console
from rich.table import Table
from rich.text import Text

from bench.reports.text import format_resolved
from bench.text_safety import safe_text, terminal_safe, wrap_words

CampaignRow = Any  # a bench.log.campaign.CampaignRow (that module is above this one: it is handed in)
INDENT = 4  # columns the key results and notes of a log are indented by
_COLOURS = {"PASS": "green", "FAIL": "red", "ERROR": "red", "ABORTED": "yellow", "UNREADABLE": "red",
            "UNFINISHED": "yellow"}
_SHORT = (("zero_g_", ""), ("sensitivity_error", "sens"), ("max_position_", "max_"))


def short_label(name: str) -> str:
    """accel.zero_g_offset.x -> offset.x, light.rms_error_deg -> rms_error_deg: enough to tell them apart."""
    parts = name.split(".")[1:] or [name]
    out = []
    for part in parts:
        for long, short in _SHORT:
            part = part.replace(long, short)
        out.append(part)
    return ".".join(out)


def _value(value: float, scale: tuple[str, float] | None) -> str:
    return format_resolved(value, scale[1]) if scale is not None else format_resolved(value, 0.0001)


def _items(row: CampaignRow) -> list[str]:
    items = []
    for name, value in row.results.items():
        unit = row.scales.get(name, ("", 0.0))[0]
        items.append(f"{short_label(name)} {_value(value, row.scales.get(name))} {unit}".rstrip())
    return items


def fold(items: list[str], width: int, gap: str = "   ") -> list[str]:
    """``items`` packed into lines of at most ``width`` columns, never breaking an item (one longer than
    ``width`` has a line of its own, which the terminal folds)."""
    lines: list[str] = []
    for item in items:
        if lines and len(lines[-1]) + len(gap) + len(item) <= width:
            lines[-1] += gap + item
        else:
            lines.append(item)
    return lines


def _heading(row: CampaignRow) -> Text:
    text = Text()
    for part in (row.serial or "?", row.procedure or "?", row.date.replace("T", " ") or "?"):
        text.append(safe_text(part))
        text.append("  ")
    text.append(safe_text(row.outcome, f"bold {_COLOURS.get(row.outcome, '')}".strip()))
    if row.run.startswith("replay"):
        text.append(safe_text(f"  {row.run.replace('replay of ', 'replay of run ')}"))
    elif row.run:
        text.append(safe_text(f"  run {row.run}"))
    if row.outcome == "UNREADABLE" or not row.serial:
        text.append(safe_text(f"  {row.file}"))
    return text


def _print_row(console: Console, row: CampaignRow) -> None:
    console.print(_heading(row), highlight=False, overflow="fold")
    body = [f"replays {row.replay_of}"] if row.replay_of else []
    body += fold(_items(row), max(20, console.width - INDENT))
    if row.note:  # a sentence: wrapped at words, its continuation lines indented under it
        body += wrap_words(terminal_safe(row.note), max(20, console.width - INDENT)).split("\n")
    for line in body:
        console.print(Text(" " * INDENT) + safe_text(line), highlight=False, overflow="fold")


def _in_unit_order(rows: list[CampaignRow]) -> list[CampaignRow]:
    """Rows grouped by unit (in the order the folder first names it), each unit's runs by start time and
    every replay after the runs; the unreadable logs last."""
    first_seen: dict[tuple[str, str], int] = {}
    for i, r in enumerate(rows):
        first_seen.setdefault((r.procedure, r.serial), i)
    return sorted(rows, key=lambda r: (r.outcome == "UNREADABLE", first_seen[(r.procedure, r.serial)],
                                       bool(r.replay_of), r.start_time, r.file))


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _percent(part: int, whole: int) -> str:
    return f" ({100 * part / whole:.0f} %)" if whole else ""


def _summary(doc: dict[str, Any]) -> list[str]:
    units = len(doc["units"])
    reruns = sum(u["runs"] - 1 for u in doc["units"])
    return [
        f"{_count(doc['count'], 'log')}: {_count(units, 'unit')}, {_count(reruns, 're-run')}, "
        f"{_count(doc['replays'], 'replay')} (not counted), {doc['unreadable']} unreadable"
        + (f", {doc['unfinished']} unfinished" if doc.get("unfinished") else ""),
        f"Latest result per unit: {doc['passed']} of {_count(doc['judged'], 'judged unit')} passed"
        + _percent(doc["passed"], doc["judged"]),
        f"First-pass yield: {doc['first_pass_passed']} of {_count(units, 'unit')} passed on their first run"
        + _percent(doc["first_pass_passed"], units),
    ]


def _scales(rows: list[CampaignRow]) -> dict[str, tuple[str, float]]:
    scales: dict[str, tuple[str, float]] = {}
    for r in rows:
        for name, scale in r.scales.items():
            scales.setdefault(name, scale)
    return scales


def _spread_table(procedure: str, keys: dict[str, dict[str, float]], scales) -> Table:
    table = Table(title=safe_text(procedure), title_justify="left")
    for column in ("result", "n", "mean", "std", "min", "max"):
        table.add_column(column, justify="left" if column == "result" else "right", overflow="fold")
    for key, s in keys.items():
        scale = scales.get(key)
        label = f"{short_label(key)} ({scale[0]})" if scale and scale[0] else short_label(key)
        table.add_row(safe_text(label), safe_text(str(s["n"])),
                      *(safe_text(_value(s[k], scale)) for k in ("mean", "std", "min", "max")))
    return table


def print_campaign(console: Console, folder: Any, rows: list[CampaignRow], doc: dict[str, Any]) -> None:
    """The campaign ``doc`` (:func:`bench.log.campaign.campaign_document` of ``rows``) for a person."""
    console.print(safe_text(f"Campaign: {folder}", "bold"), highlight=False, overflow="fold")
    for row in _in_unit_order(rows):
        _print_row(console, row)
    console.print()
    for line in _summary(doc):
        console.print(safe_text(line), highlight=False)
    scales = _scales(rows)
    if doc["spread"]:
        console.print(safe_text("Spread across units (one result per unit: its latest judged run):"),
                      highlight=False)
    for procedure, keys in doc["spread"].items():
        console.print(_spread_table(procedure, keys, scales))
