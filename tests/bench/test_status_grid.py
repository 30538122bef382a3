"""A status that is a grid (the magnetometer calibration's coverage map): at a terminal it is drawn whole and
redrawn in place, over itself, and erased before anything else is printed; where a status cannot be redrawn
(a pipe, a log, ``--auto``) and at a terminal too small for it, its one-line form is shown as any status line
is, paced; the scripted operator records the line and keeps the grid."""

import io

from rich.console import Console

from bench.run.operator import AutoOperator, ConsoleOperator, ScriptedOperator
from bench.run.status_grid import GridCell, GridRow, StatusGrid, grid_lines
from tests.terminal_screen import screen


def grid(count: int, rows: int = 3) -> StatusGrid:
    body = tuple(GridRow(f"r{i}", (GridCell(str(count), "some"), None, GridCell("·", "empty"))) for i in range(rows))
    return StatusGrid(line=f"one line {count}", title=f"title {count}", corner="r\\c", columns=("a", "b", "c"),
                      rows=body, legend="legend")


def terminal(width=80, height=40):
    out = io.StringIO()
    return out, ConsoleOperator(Console(file=out, width=width, height=height, force_terminal=True), stdin=None)


def test_at_a_terminal_the_grid_is_drawn_whole_and_redrawn_over_itself():
    out, operator = terminal()
    operator.status_grid(grid(5))
    operator.status_grid(grid(12345, rows=2))  # wider cells, one row fewer: the row left below is erased
    lines = [line for line in screen(out.getvalue(), 80) if line]
    assert lines == ["title 12345", "r\\c     a     b     c", "r0  12345           ·",
                     "r1  12345           ·", "legend"]


def test_anything_printed_next_erases_the_grid_first():
    out, operator = terminal()
    operator.status_grid(grid(5))
    operator.say("Captured 10 field samples.")
    assert [line for line in screen(out.getvalue(), 80) if line] == ["Captured 10 field samples."]


def test_a_status_line_after_a_grid_replaces_it():
    out, operator = terminal()
    operator.status_grid(grid(5))
    operator.status("fitting")
    assert [line for line in screen(out.getvalue(), 80) if line] == ["  fitting"]


def test_a_terminal_too_narrow_or_too_short_gets_the_one_line_form():
    for width, height in ((11, 40), (80, 6)):  # 8 columns free for a table 9 wide; 6 rows for 6 lines
        out, operator = terminal(width, height)
        operator.status_grid(grid(5))
        (line,) = [line for line in screen(out.getvalue(), width) if line]
        assert line == "  one line 5" if width == 80 else line == "  one l…"  # cut as any status line is


def test_off_a_terminal_the_line_form_is_printed_paced_as_any_status():
    out = io.StringIO()
    operator = ConsoleOperator(Console(file=out, width=80), stdin=None)
    operator.status_grid(grid(5))
    operator.status_grid(grid(6))  # within the pace's interval: not printed
    assert out.getvalue() == "  one line 5\n"
    auto_out = io.StringIO()
    auto = AutoOperator(Console(file=auto_out, width=80))
    auto.status_grid(grid(5))
    auto.status_grid(grid(6))
    assert auto_out.getvalue() == "  one line 5\n"


def test_the_scripted_operator_records_the_line_and_keeps_the_grid():
    operator = ScriptedOperator([])
    operator.status_grid(grid(5))
    assert operator.messages == [("status", "one line 5")] and operator.grids == [grid(5)]


def test_a_grid_whose_rows_do_not_match_its_columns_is_never_drawn():
    bad = StatusGrid("line", "title", "", ("a", "b"), (GridRow("r", (GridCell("1", "some"),)),))
    assert grid_lines(bad, 80) is None
