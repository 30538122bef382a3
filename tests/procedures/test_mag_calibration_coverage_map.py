"""The live coverage map of `bench run mag-calibration` (issue 15, procedure 1: "The terminal shows live
coverage: which parts of the sphere of field directions have been visited (for example a 26- or 42-cell map
drawn with rich), and how many samples each holds"): a grid of counts, band of elevation by row and azimuth
by column, coloured by how full each cell is; and its one-line form, unchanged, where a status cannot be
redrawn."""

import re

import numpy as np
import pytest

from bench.analysis.sphere_coverage import MIN_PER_CELL, Coverage, cell_centres, cell_elevation_azimuth_deg
from bench.run.status_grid import LEVEL_STYLES, grid_lines
from procedures.mag_calibration.coverage_map import (
    EMPTY,
    FULL_CELL,
    azimuth_columns,
    coverage_grid,
    coverage_status,
)


def known_coverage(cells, counts_by_direction):
    """A Coverage whose cells nearest the given directions hold the given counts, every other cell none."""
    counts = np.zeros(cells, dtype=int)
    for direction, count in counts_by_direction.items():
        counts[int(np.argmax(cell_centres(cells) @ np.array(direction, dtype=float)))] = count
    visited = counts >= MIN_PER_CELL
    return Coverage(counts, visited, float(np.mean(visited)), 0.0)


def cell_at(lines, row_label, column_heading):
    """The text under ``column_heading`` in the row labelled ``row_label`` (the columns are right-aligned, all
    of one width), and that row."""
    ends = [m.end() for m in re.finditer(r"\S+", lines[1].plain)][1:]  # past the corner: the columns' ends
    width = ends[1] - ends[0] - 1
    end = ends[lines[1].plain.split()[1:].index(column_heading)]
    row = next(line for line in lines[2:] if line.plain.startswith(row_label + " "))
    return row.plain[end - width:end].strip(), row


def style_of(row, text):
    start = row.plain.index(text)
    return next(str(span.style) for span in row.spans if span.start <= start < span.end)


@pytest.fixture
def grid26():
    cov = known_coverage(26, {(0, 0, 1): 150, (1, 0, 0): 40, (0, -1, 0): 2})
    return cov, grid_lines(coverage_grid(cov, 5, 12, 0.9, 31.0, 120.0), 77)


def test_each_cell_shows_its_count_in_its_band_and_azimuth(grid26):
    _, lines = grid26
    assert lines[0].plain == "2/26 cells (8%, ends at 90%) · still 5/12 · 31/120 s · Enter ends"
    assert lines[1].plain.split() == ["el\\az", "-135", "-90", "-45", "0", "+45", "+90", "+135", "+180"]
    # the bands: the poles, the corners (35°) with the edges (45°) above and below the equator, and the equator
    assert [line.plain.split()[0] for line in lines[2:7]] == ["+90°", "+40°", "+0°", "-40°", "-90°"]
    assert cell_at(lines, "+90°", "0")[0] == "150"  # +Z: the north pole
    assert cell_at(lines, "+0°", "0")[0] == "40"  # +X: on the equator at azimuth 0
    assert cell_at(lines, "+0°", "-90")[0] == "2"  # −Y
    assert cell_at(lines, "-90°", "0")[0] == EMPTY  # −Z: nothing yet
    assert cell_at(lines, "+40°", "+45")[0] == EMPTY
    assert sum(line.plain.count(EMPTY) for line in lines[2:7]) == 26 - 3  # every other cell shown, empty
    assert "visited at 3, full at 96" in lines[-1].plain


def test_a_cells_colour_says_how_full_it_is(grid26):
    _, lines = grid26
    assert style_of(cell_at(lines, "+90°", "0")[1], "150") == LEVEL_STYLES["full"]  # ≥ FULL_CELL
    assert style_of(cell_at(lines, "+0°", "0")[1], "40") == LEVEL_STYLES["some"]  # visited, not full
    assert style_of(cell_at(lines, "+0°", "-90")[1], " 2 ") == LEVEL_STYLES["low"]  # seen, not yet visited
    assert style_of(cell_at(lines, "-90°", "0")[1], EMPTY) == LEVEL_STYLES["empty"]
    assert FULL_CELL == 96


def test_the_42_cell_map_keeps_every_band_apart_and_fits_80_columns():
    azimuths, column = azimuth_columns(42)
    assert azimuths == [-150.0 + 30.0 * i for i in range(12)]
    elevation = np.round(cell_elevation_azimuth_deg(42)[:, 0] / 10.0)
    for band in set(elevation):
        assert len(set(column[elevation == band])) == np.count_nonzero(elevation == band)
    cov = known_coverage(42, {(0, 0, -1): 7})
    lines = grid_lines(coverage_grid(cov, 0, 12, 0.9, 3.0, 120.0), 77)
    assert len(lines) == 2 + 11 + 1 and all(len(line.plain) <= 77 for line in lines)
    assert cell_at(lines, "-90°", "0")[0] == "7"
    assert sum(line.plain.count(EMPTY) for line in lines[2:-1]) == 41


def test_a_terminal_too_narrow_for_the_table_gets_none():
    cov = known_coverage(42, {})
    assert grid_lines(coverage_grid(cov, 0, 12, 0.9, 3.0, 120.0), 40) is None


def test_the_one_line_form_is_the_status_line_as_before():
    cov = known_coverage(26, {(0, 0, 1): 150, (1, 0, 0): 40, (0, -1, 0): 2})
    grid = coverage_grid(cov, 5, 12, 0.9, 31.0, 120.0)
    assert grid.line == coverage_status(cov, 5, 12, 0.9, 31.0, 120.0)
    # bands north to south, each by azimuth: the pole full, +X's mark in the equator at azimuth 0, −Y not visited
    assert grid.line == ("2/26 cells (8%, ends at 90%) · still 5/12 · 31/120 s · Enter ends "
                         "[█ ········ ···▄···· ········ ·]")
