"""The thermal report section: the set points' table, the fitted coefficients and the plots of bias and offsets
against the die temperature with their fits, all made from ``result["data"]`` alone. A run on an automated jig
adds each set point's six-position calibration, the sensitivity's drift and the one-pose figures beside them."""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from bench.reports.section import ReportFigure, ReportSection, ReportTable

AXES = "xyz"


def _cell(value, fmt: str) -> str:
    return "n/a" if value is None else format(value, fmt)


def _setpoint_rows(points: list[dict[str, Any]]) -> list[list[str]]:
    return [[str(i + 1), _cell(p.get("set_point_c"), "g"), p["leg"], _cell(p.get("air_c"), ".2f"),
             f"{p['die_c']:.2f}", _cell(p.get("soak_s") and p["soak_s"] / 60.0, ".1f"),
             ", ".join(f"{v:+.4f}" for v in p["gyro_dps"]),
             ", ".join(f"{(a - e) * 1000:+.2f}" for a, e in zip(p["accel_g"], p["expected_g"], strict=True)),
             ", ".join(f"{v:+.2f}" for v in p["mag_uT"])] for i, p in enumerate(points)]


def _coefficient_rows(fit: dict[str, Any]) -> list[list[str]]:
    rows = []
    for a in AXES:
        g = fit["gyro"][a]
        rows.append([f"gyro {a}", str(g["order"]), "  ".join(f"{c:+.3e} ± {e:.1e}" for c, e in
                                                               zip(g["coefficients"], g["standard_errors"],
                                                                   strict=True)),
                     f"{g['residual_rms']:.2e} °/s"])
    for sensor, unit in (("accel", "mg"), ("mag", "µT")):
        for a in AXES:
            f = fit[sensor][a]
            slope = f.get("slope_mg_per_c", f.get("slope_uT_per_c"))
            rows.append([f"{sensor} {a}", "1", f"{f['intercept']:+.3f} {unit}, {slope:+.4f} ± "
                         f"{f.get('slope_sigma', 0.0):.1e} {unit}/°C", f"{f['residual_rms']:.3e} {unit}"])
    return rows


def _six_position_rows(points: list[dict[str, Any]]) -> list[list[str]]:
    return [[str(i + 1), f"{p['six_position']['die_c']:.2f}",
             ", ".join(f"{v:+.2f}" for v in p["six_position"].get("zero_g_offset_mg", [])),
             ", ".join(f"{v:+.4f}" for v in p["six_position"].get("sensitivity_error_pct", [])),
             _cell(p["six_position"].get("max_position_residual_mg"), ".2f")]
            for i, p in enumerate(points) if p.get("six_position")]


def _six_position_tables(points: list[dict[str, Any]], fit: dict[str, Any] | None) -> list[ReportTable]:
    """The six positions' calibration per set point, and (fitted) the sensitivity's drift and the one-pose
    offset tempcos it replaced."""
    rows = _six_position_rows(points)
    if not rows:
        return []
    tables = [ReportTable("Six-position calibration at each set point (automated jig)",
                          ["#", "die (°C)", "zero-g offset (mg)", "sensitivity error (%)", "largest residual (mg)"],
                          rows)]
    if fit and fit.get("accel_scale"):
        tables.append(ReportTable(
            "Accelerometer from six positions, against one fixed pose", ["axis", "offset tempco (mg/°C)",
                                                                          "one pose (mg/°C)",
                                                                          "sensitivity tempco (ppm/°C)"],
            [[a, f"{fit['accel'][a]['slope_mg_per_c']:+.4f} ± {fit['accel'][a].get('slope_sigma', 0.0):.1e}",
              f"{fit['accel_fixed_pose'][a]['slope_mg_per_c']:+.4f}",
              f"{fit['accel_scale'][a]['slope_ppm_per_c']:+.1f} ± {fit['accel_scale'][a].get('slope_sigma', 0.0):.1f}"]
             for a in AXES]))
    return tables


def section(result: dict[str, Any]) -> ReportSection | None:
    data = result.get("data") or {}
    points = data.get("setpoints") or []
    if not points:
        return None
    tables = [ReportTable("Set points", ["#", "set point (°C)", "leg", "air (°C)", "die (°C)", "soak (min)",
                                         "gyro bias (°/s)", "accel offset (mg)", "field (µT)"],
                          _setpoint_rows(points))]
    paragraphs, figures = [], []
    fit = data.get("fit")
    tables += _six_position_tables(points, fit)
    if fit:
        tables.append(ReportTable(f"Fits in ΔT = T_die − {fit['reference_c']:g} °C: gyro bias_i = Σ c_k·ΔT^k; "
                                  "offsets linear", ["sensor", "order", "coefficients (c0..c3) ± 1σ", "residual"],
                                  _coefficient_rows(fit)))
        figures.append(ReportFigure("Gyro bias against the die temperature", _plot(points, fit),
                                    "Each set point's mean bias (up ●, down ○) and the fitted polynomial."))
    else:
        paragraphs.append("No fit was made: the run ended before its last set point.")
    return ReportSection("Thermal characterisation", paragraphs, tables, figures)


def _plot(points: list[dict[str, Any]], fit: dict[str, Any]) -> bytes:
    import matplotlib  # deferred: matplotlib costs ~0.5 s and only a report with a figure needs it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # deferred, as above; after use("Agg")

    die = np.array([p["die_c"] for p in points])
    bias = np.array([p["gyro_dps"] for p in points])
    up = np.array([p["leg"] != "down" for p in points])
    grid = np.linspace(die.min(), die.max(), 200)
    fig, axes = plt.subplots(1, 3, figsize=(11.0, 3.4))
    for i, (ax, a) in enumerate(zip(axes, AXES, strict=True)):
        ax.plot(die[up], bias[up, i], "o", color="C0", label="up")
        ax.plot(die[~up], bias[~up, i], "o", mfc="none", color="C1", label="down")
        curve = np.polyval(fit["gyro"][a]["coefficients"][::-1], grid - fit["reference_c"])  # Σ c_k·ΔT^k
        ax.plot(grid, curve, "-",
                color="black", linewidth=0.8, label=f"order {fit['gyro'][a]['order']}")
        ax.set_xlabel("die temperature (°C)")
        ax.set_ylabel(f"gyro {a} bias (°/s)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()
