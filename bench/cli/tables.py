"""Tables that stay readable in an 80-column terminal.

A rich table squeezed below its natural width truncates its cells with an
ellipsis (``accel.zer…``), which hides exactly what a reviewer reads: the
measurement name. So every table here keeps its first column (the name of the
row) whole and folds the other cells at word boundaries; and when even that
does not fit the terminal, the rows are printed one after the other as a
vertical list (the name, then each column as ``header value``), which fits any
width. Cells are plain text: a log's or a station file's strings are never
rich markup.
"""

from __future__ import annotations

from collections.abc import Sequence

from rich.console import Console
from rich.measure import Measurement
from rich.padding import Padding
from rich.table import Table
from rich.text import Text

from bench.text_safety import safe_text

INDENT = 2  # columns a vertical record's details are indented under its name


Row = Sequence["str | Text"]  # plain text, or a Text the caller styled (an outcome in colour)


def table(title: str, columns: Sequence[str], rows: Sequence[Row]) -> Table:
    """The rich table: the first column never wrapped nor cut, the others folded at word boundaries."""
    out = Table(title=safe_text(title), title_justify="left")
    for i, column in enumerate(columns):
        if i == 0:
            out.add_column(column, no_wrap=True)
        else:
            out.add_column(column, overflow="fold")
    for row in rows:
        out.add_row(*(c if isinstance(c, Text) else safe_text(c) for c in row))
    return out


UNBOUNDED = 100_000  # columns: measured without the terminal's width, which rich would clamp the measure to


def fits(console: Console, rich_table: Table) -> bool:
    """Whether the table fits the terminal with its first column whole and no word of another column cut."""
    needed = Measurement.get(console, console.options.update_width(UNBOUNDED), rich_table)
    return needed.minimum <= console.width


def print_table(console: Console, title: str, columns: Sequence[str], rows: Sequence[Row], *,
                whole_words: bool = True) -> None:
    """A table if it fits the terminal, else the same rows as a vertical list.

    ``whole_words=False`` keeps the table whenever its first column fits, folding a long word of another
    column across lines (a device's identification string has no spaces to wrap at).
    """
    wide = table(title, columns, rows)
    if fits(console, wide) or (not whole_words and _first_column_fits(console, wide)):
        console.print(wide)
        return
    console.print(safe_text(title, "italic"))
    for row in rows:
        console.print(safe_text(_plain(row[0]), "bold"), overflow="fold")
        details = Text("; ").join(_detail(header, cell) for header, cell in zip(columns[1:], row[1:], strict=True)
                                  if _plain(cell))
        console.print(Padding(details, (0, 0, 0, INDENT)))


def _first_column_fits(console: Console, rich_table: Table) -> bool:
    widths = [Measurement.get(console, console.options.update_width(UNBOUNDED), cell).maximum
              for cell in rich_table.columns[0].cells]
    others = 4 * len(rich_table.columns)  # a border and padding per column, and a few characters of each cell
    return max(widths, default=0) + others <= console.width


def _plain(cell: str | Text) -> str:
    return cell.plain if isinstance(cell, Text) else cell


def _detail(header: str, cell: str | Text) -> Text:
    """``header value`` of a vertical record (the value keeps its style)."""
    value = cell if isinstance(cell, Text) else safe_text(cell)
    return Text.assemble(safe_text(f"{header} " if header else ""), value)
