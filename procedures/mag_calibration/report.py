"""The magnetometer calibration's report section: the correction, the coverage per cell and the sphere-fit
baseline, made from ``result["data"]`` alone."""

from __future__ import annotations

from typing import Any

from bench.reports.section import ReportSection, ReportTable
from bench.reports.text import format_resolved
from procedures.mag_calibration.coverage_map import CORNER, count_rows

AXES = "xyz"


def _correction(fit: dict[str, Any]) -> ReportTable:
    rows = [[AXES[i].upper(), *(format_resolved(v, 0.0001) for v in fit["matrix"][i]),
             format_resolved(fit["hard_iron_uT"][i], 0.01), format_resolved(fit["sphere_hard_iron_uT"][i], 0.01)]
            for i in range(3)]
    return ReportTable("Correction: calibrated_uT = matrix · (m − hard_iron_uT), accelerometer axes",
                       ["axis", "matrix x", "matrix y", "matrix z", "hard iron (µT)", "sphere fit's (µT)"], rows)


def _coverage(fit: dict[str, Any]) -> ReportTable:
    """The samples per cell as the live map lays them out: a row per band of elevation, a column per step of
    azimuth (the accelerometer's axes)."""
    headings, rows = count_rows(fit["cell_counts"])
    return ReportTable(f"Field samples per cell ({fit['cells']} cells), by elevation (rows) and azimuth "
                       "(columns), accelerometer axes", [CORNER, *headings],
                       [[label, *("" if n is None else str(n) for n in by_column)] for label, by_column in rows])


def section(result: dict[str, Any]) -> ReportSection | None:
    data = result.get("data") or {}
    fit = data.get("fit")
    if not fit:
        return None
    capture = data["capture"]
    paragraphs = [f"{capture.get('field_samples', 0)} field samples at {capture['sample_rate_hz']:g} Hz through the "
                  f"{capture.get('magnetometer_path', 'bypass')} path ({capture.get('overflowed_samples', 0)} "
                  f"overflowed, left out), {fit['still_moments']} still moments. Hard iron and a symmetric soft "
                  "iron by a constrained ellipsoid fit, then the rotation onto the accelerometer's frame from the "
                  "constancy of the dip angle at the still moments; the sphere fit (hard iron only) on the same "
                  "samples is the baseline."]
    return ReportSection("Magnetometer calibration", paragraphs, [_correction(fit), _coverage(fit)])
