"""A status that is a small table (a coverage map): several lines redrawn in place at a terminal, one line
everywhere else.

A procedure builds a :class:`StatusGrid` and hands it to its operator (``operator.status_grid``); it never
draws on the terminal itself, so the same procedure runs under a test's scripted operator, ``--auto`` and a
log. Each grid carries its own one-line form (``line``): that is what a pipe, a log file or a terminal too
small for the grid shows, paced like any status line. :func:`grid_lines` lays the grid out as rich
:class:`~rich.text.Text` lines no wider than the terminal, each cell coloured by how full it is.
"""

from __future__ import annotations

from dataclasses import dataclass

from rich.text import Text

from bench.text_safety import terminal_safe

# how full a cell is, and its colour: nothing yet, some but not enough to count, counted, as full as needed
LEVEL_STYLES = {"empty": "dim", "low": "red", "some": "yellow", "full": "bold green"}
CELL_GAP = 1  # spaces before each column
MAX_ROWS = 30  # a grid taller than this is never drawn whole (the line form is shown)


@dataclass(frozen=True)
class GridCell:
    text: str  # what the cell shows (its count)
    level: str  # one of LEVEL_STYLES


@dataclass(frozen=True)
class GridRow:
    label: str
    cells: tuple[GridCell | None, ...]  # None: no cell at this column in this row


@dataclass(frozen=True)
class StatusGrid:
    """``title`` above the grid, the column headings, the rows, and ``legend`` below; ``line`` the whole as
    one status line."""

    line: str
    title: str
    corner: str  # above the rows' labels: what the rows and columns are ("el\\az")
    columns: tuple[str, ...]
    rows: tuple[GridRow, ...]
    legend: str = ""


def _cut(text: Text, width: int) -> Text:
    text.truncate(max(1, width), overflow="ellipsis")
    return text


def grid_lines(grid: StatusGrid, width: int) -> list[Text] | None:
    """The grid as lines at most ``width`` columns wide, or None when its table itself does not fit (the title
    and the legend are cut to the width; a cell never is). Every column is as wide as the widest cell or
    heading, so that the columns line up row under row."""
    if len(grid.rows) > MAX_ROWS or any(len(r.cells) != len(grid.columns) for r in grid.rows):
        return None
    label_w = max([len(grid.corner)] + [len(r.label) for r in grid.rows])
    cell_w = max([len(h) for h in grid.columns] + [len(c.text) for r in grid.rows for c in r.cells if c is not None])
    if label_w + len(grid.columns) * (cell_w + CELL_GAP) > width:
        return None
    lines = [_cut(Text(terminal_safe(grid.title)), width)]
    heading = Text()
    heading.append(terminal_safe(grid.corner).ljust(label_w), style="dim")
    for name in grid.columns:
        heading.append(" " * CELL_GAP + terminal_safe(name).rjust(cell_w), style="dim")
    lines.append(heading)
    for row in grid.rows:
        line = Text()
        line.append(terminal_safe(row.label).ljust(label_w), style="dim")
        for cell in row.cells:
            line.append(" " * CELL_GAP)
            if cell is None:
                line.append(" " * cell_w)
            else:
                line.append(terminal_safe(cell.text).rjust(cell_w), style=LEVEL_STYLES.get(cell.level, ""))
        lines.append(line)
    if grid.legend:
        lines.append(_cut(Text(terminal_safe(grid.legend), style="dim"), width))
    return lines
