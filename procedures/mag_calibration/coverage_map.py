"""The live coverage map: how many field samples each cell of the sphere of field directions holds.

At a terminal the map is a small grid (:class:`bench.run.status_grid.StatusGrid`, drawn by the operator):
one row per band of elevation (north to south, so it reads like a globe's bands), one column per step of
azimuth, each cell its sample count, coloured by how full it is; above it the numbers (cells visited, the
goal, still moments, time, "Enter ends"). Where a status cannot be redrawn (a pipe, a log, ``--auto``) the
operator shows the grid's one-line form instead, paced: the numbers, then one mark per cell, "▁" to "█" for a
visited cell by how full it is, "·" for one not yet visited, " " between bands.

Directions are those of the readings about the running sphere fit's centre, on the accelerometer's axes
(the unit's frame): elevation above its x–y plane, azimuth from +x toward +y.
"""

from __future__ import annotations

import numpy as np

from bench.analysis.sphere_coverage import MIN_PER_CELL, Coverage, cell_elevation_azimuth_deg
from bench.run.status_grid import GridCell, GridRow, StatusGrid

BLOCKS = "▁▂▃▄▅▆▇█"
FULL_CELL = 8 * MIN_PER_CELL * 4  # samples at which a cell's mark is full height (and its count green)
EMPTY = "·"
CORNER = "el\\az"  # above the bands' labels: rows of elevation, columns of azimuth
AZIMUTH_COLUMNS = (8, 12, 16, 24)  # the fewest equal steps of azimuth that keep a band's cells apart


def _band_order(cells: int) -> list[list[int]]:
    """Cell indices by band of elevation (rounded to 10°, highest first), each band by azimuth."""
    elevation_azimuth = cell_elevation_azimuth_deg(cells)
    bands: dict[float, list[int]] = {}
    for i, (elevation, _) in enumerate(elevation_azimuth):
        bands.setdefault(round(float(elevation) / 10.0) * 10.0, []).append(i)
    return [sorted(bands[e], key=lambda i: elevation_azimuth[i, 1]) for e in sorted(bands, reverse=True)]


def _mark(count: int) -> str:
    if count < MIN_PER_CELL:
        return EMPTY
    return BLOCKS[min(len(BLOCKS) - 1, int(count * len(BLOCKS) / FULL_CELL))]


def coverage_map(cov: Coverage) -> str:
    """The cells' marks, band by band."""
    counts = np.asarray(cov.counts)
    return " ".join("".join(_mark(int(counts[i])) for i in band) for band in _band_order(cov.cells))


def _numbers(cov: Coverage, moments: int, moments_needed: int, goal: float, elapsed_s: float,
             timeout_s: float) -> str:
    visited = int(np.count_nonzero(cov.visited))
    return (f"{visited}/{cov.cells} cells ({cov.fraction:.0%}, ends at {goal:.0%}) · still {moments}/"
            f"{moments_needed} · {elapsed_s:.0f}/{timeout_s:g} s · Enter ends")


def coverage_status(cov: Coverage, moments: int, moments_needed: int, goal: float, elapsed_s: float,
                    timeout_s: float) -> str:
    """The one-line form: the numbers first (a narrow terminal cuts the line's end), then the map."""
    return f"{_numbers(cov, moments, moments_needed, goal, elapsed_s, timeout_s)} [{coverage_map(cov)}]"


def azimuth_columns(cells: int) -> tuple[list[float], np.ndarray]:
    """(the columns' azimuths in degrees, −180 exclusive to 180, and each cell's column): the fewest equal steps
    of azimuth at which no two cells of a band share a column (a pole's cell sits at azimuth 0)."""
    elevation_azimuth = cell_elevation_azimuth_deg(cells)
    bands = _band_order(cells)
    for k in AZIMUTH_COLUMNS:
        step = 360.0 / k
        column = (np.round(elevation_azimuth[:, 1] / step).astype(int) + k // 2 - 1) % k
        if all(len(set(column[band])) == len(band) for band in bands):
            return [-180.0 + step * (i + 1) for i in range(k)], column
    raise ValueError(f"no azimuth grid of up to {AZIMUTH_COLUMNS[-1]} columns keeps the {cells} cells apart")


def _level(count: int) -> str:
    if count == 0:
        return "empty"
    if count < MIN_PER_CELL:
        return "low"
    return "full" if count >= FULL_CELL else "some"


def count_rows(counts) -> tuple[list[str], list[tuple[str, list[int | None]]]]:
    """The map's layout for any cell counts (26 or 42 of them): the azimuth columns' headings and, band by
    band from north to south, the band's mean elevation and its counts by column (None: no cell there)."""
    counts = np.asarray(counts)
    azimuths, column = azimuth_columns(len(counts))
    elevation = cell_elevation_azimuth_deg(len(counts))[:, 0]
    rows = []
    for band in _band_order(len(counts)):
        by_column: list[int | None] = [None] * len(azimuths)
        for i in band:
            by_column[column[i]] = int(counts[i])
        rows.append((f"{float(np.mean(elevation[band])):+.0f}°", by_column))
    return [f"{a:+.0f}" if a else "0" for a in azimuths], rows


def coverage_grid(cov: Coverage, moments: int, moments_needed: int, goal: float, elapsed_s: float,
                  timeout_s: float) -> StatusGrid:
    """The map as a grid of counts, and its one-line form (:func:`coverage_status`) for where it cannot be
    drawn."""
    headings, rows = count_rows(cov.counts)
    grid_rows = tuple(GridRow(label, tuple(None if n is None else GridCell(str(n) if n else EMPTY, _level(n))
                                           for n in by_column)) for label, by_column in rows)
    return StatusGrid(
        line=coverage_status(cov, moments, moments_needed, goal, elapsed_s, timeout_s),
        title=_numbers(cov, moments, moments_needed, goal, elapsed_s, timeout_s),
        corner=CORNER, columns=tuple(headings), rows=grid_rows,
        legend=f"samples per field direction (unit frame); visited at {MIN_PER_CELL}, full at {FULL_CELL}")
