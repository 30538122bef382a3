"""A procedure's own part of a report: tables and figures made from ``result['data']``.

Kept as plain data so the Markdown and HTML writers render any procedure's
section the same way.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class ReportTable:
    title: str
    headers: list[str]
    rows: list[list[str]]


@dataclass(frozen=True)
class ReportFigure:
    title: str
    png: bytes
    caption: str = ""


@dataclass(frozen=True)
class ReportSection:
    title: str
    paragraphs: list[str] = field(default_factory=list)
    tables: list[ReportTable] = field(default_factory=list)
    figures: list[ReportFigure] = field(default_factory=list)
