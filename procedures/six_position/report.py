"""The six-position report section: per-position table, the error budget and the raw-versus-calibrated plot."""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from bench.reports.section import ReportFigure, ReportSection, ReportTable
from bench.reports.text import format_resolved
from bench.text_safety import plot_label


def _signed(x: float) -> str:
    """A component in g to 0.1 mg; one that rounds to zero is 0.0000, never -0.0000 or +0.0000."""
    text = f"{x:+.4f}"
    return "0.0000" if float(text) == 0 else text


def _vector(v) -> str:
    return "[" + ", ".join(_signed(x) for x in v) + "]"


def section(result: dict[str, Any]) -> ReportSection | None:
    data = result.get("data") or {}
    positions = data.get("positions") or []
    if not positions:
        return None
    rows = []
    for p in positions:
        rows.append([
            p["key"], p["seed_label"], _vector(p["expected_g"]), _vector(p["raw_g"]),
            _vector(p["calibrated_g"]) if p.get("calibrated_g") else "n/a",
            format_resolved(p.get("residual_mg"), 0.001), str(p["samples"]), format_resolved(p["temperature_c"], 0.01),
            str(p.get("attempts", 1)), str(p.get("captures_discarded", 0)),
        ])
    tables = [ReportTable("Positions", ["position", "seed Table 1", "expected (g)", "raw / S (g)",
                                        "calibrated (g)", "residual (mg)", "samples", "T (°C)",
                                        "placements", "captures discarded"], rows)]
    cal = data.get("calibration")
    paragraphs = []
    if cal:
        m = np.array(cal["matrix"])
        tables.append(ReportTable("Calibration: calibrated_g = matrix · raw_counts + offset",
                                  ["row", "matrix (g/count)", "offset (g)", "offset std error (g)"],
                                  [[str(i), "  ".join(f"{x:.6e}" for x in m[i]), f"{cal['offset'][i]:+.6f}",
                                    f"{cal['offset_std_error'][i]:.2e}"] for i in range(3)]))
        paragraphs.append("The standard errors are 1σ, from each capture's mean uncertain by its own "
                          "autocorrelation: behind the DLPF successive samples are not independent.")
    budget = data.get("error_budget")
    if budget:
        tables.append(_budget_table(budget))
        paragraphs.append(_budget_note(budget))
    figures = []
    if all(p.get("calibrated_g") for p in positions):
        figures.append(ReportFigure("Raw and calibrated readings per position", _plot(positions),
                                    "Error of each axis against the seed's Table 1 reading, before "
                                    "(raw counts / nominal sensitivity) and after calibration."))
    else:
        paragraphs.append("No calibration was computed, so there is no before/after plot.")
    return ReportSection("Six-position calibration", paragraphs, tables, figures)


BUDGET_SOURCES = (("noise", "noise (each capture's mean, by its autocorrelation)"),
                  ("jig", "jig (faces square to ±{accuracy:g}°, uniform)"),
                  ("temperature", "temperature (±{tempco:g} mg/°C over {span:.2f} °C)"))


def _budget_table(budget: dict[str, Any]) -> ReportTable:
    """One row per source and the root sum of squares: the standard uncertainty each leaves in the offsets and
    in a calibrated 1 g reading."""
    rows = []
    for key, label in BUDGET_SOURCES:
        source = budget["sources"].get(key)
        label = label.format(accuracy=budget.get("jig_accuracy_deg") or 0.0, tempco=budget["tempco_mg_per_c"],
                             span=budget["temperature_span_c"])
        if source is None:
            rows.append([label.split(" (")[0] + " (accuracy not stated)", "n/a", "n/a"])
            continue
        rows.append([label, _mg(source["offset_mg"]), f"{source['reading_mg']:.3f}"])
    combined = budget["combined"]
    rows.append(["combined (root sum of squares)", _mg(combined["offset_mg"]), f"{combined['reading_mg']:.3f}"])
    return ReportTable("Error budget (standard uncertainties)",
                       ["source", "offset x, y, z (mg)", "1 g reading, worst position (mg)"], rows)


def _mg(values) -> str:
    return ", ".join(f"{v:.3f}" for v in values)


def _budget_note(budget: dict[str, Any]) -> str:
    """What the budget assumes, in a sentence or two, and what to do when the jig is not stated."""
    reference = budget.get("reference_temperature_c")
    at = f" It holds at {reference:.2f} °C, the positions' mean die temperature." if reference is not None else ""
    if budget["sources"].get("jig") is None:
        return ("The jig's accuracy is not stated (station [jig] face_accuracy_deg), so the budget leaves out the "
                "error a jig's tilted faces add, which the fit's residuals cannot show." + at)
    return ("Each source propagated through the same 12-parameter fit; a jig's tilted faces bias the calibration "
            "without raising its residuals." + at)


def _plot(positions) -> bytes:
    import matplotlib  # deferred: matplotlib costs ~0.5 s and only a report with a figure needs it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # deferred, as above; after use("Agg")

    keys = [plot_label(p["key"]) for p in positions]
    expected = np.array([p["expected_g"] for p in positions])
    raw = np.array([p["raw_g"] for p in positions]) - expected
    cal = np.array([p["calibrated_g"] for p in positions]) - expected
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 3.8), layout="constrained")
    x = np.arange(len(keys))
    for ax, values, title in ((axes[0], raw, "raw / nominal sensitivity − expected"),
                              (axes[1], cal, "calibrated − expected")):
        for i, axis in enumerate("xyz"):
            ax.bar(x + (i - 1) * 0.27, values[:, i] * 1000.0, width=0.27, label=axis)
        ax.set_xticks(x, keys)
        ax.set_ylabel("mg")
        ax.set_title(title)
        ax.axhline(0.0, color="black", linewidth=0.6)
        ax.grid(axis="y", alpha=0.3)
    fig.legend(*axes[0].get_legend_handles_labels(), title="axis", loc="outside right center")
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()
