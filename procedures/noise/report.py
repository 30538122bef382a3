"""The noise report section: the fitted terms per axis and the Allan plot, made from ``result["data"]`` alone.

The plot is log-log, one panel per sensor axis: the overlapping Allan deviation with its confidence band, the
three fitted lines (N/√τ, slope −½; the floor 0.664·B, slope 0; K·√(τ/3), slope +½) and the datasheet's
noise density as N/√τ, dashed, so a unit above the datasheet line at short τ is seen at once.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from bench.reports.section import ReportFigure, ReportSection, ReportTable

AXES = "xyz"
FLOOR = 0.664  # the Allan floor of flicker noise is 0.664·B (IEEE Std 952)
SENSORS = (("gyro", "Gyro", "°/s", "(°/s)/√Hz", "(°/s)/√s", "gyro_dps_per_rthz", 1e-5),
           ("accel", "Accelerometer", "µg", "µg/√Hz", "µg/√s", "accel_ug_per_rthz", 0.1))


def _value(x: float | None, sigma: float | None, step: float) -> str:
    if x is None:
        return "n/a"
    digits = max(0, -int(np.floor(np.log10(step))))
    return f"{x:.{digits}f}" + (f" ± {sigma:.{digits}f}" if sigma is not None else "")


def _rate_random_walk(t: dict[str, Any], step: float) -> str:
    if t["rate_random_walk_is_upper_bound"]:
        return f"≤ {_value(t['rate_random_walk'], None, step / 100)}"
    return _value(t["rate_random_walk"], t.get("rate_random_walk_sigma"), step / 100)


def _bias_instability(t: dict[str, Any], step: float) -> str:
    if t.get("bias_instability_is_upper_bound"):  # no floor seen (logs before the flag have none: a number)
        return f"≤ {_value(t['bias_instability'], None, step / 10)}"
    return _value(t["bias_instability"], t.get("bias_instability_sigma"), step / 10)


def _table(data: dict[str, Any], sensor: str, title: str, unit: str, n_unit: str, k_unit: str,
           step: float) -> ReportTable:
    rows = []
    for axis in AXES:
        t = data["noise"][sensor][axis]
        rows.append([axis, _value(t["random_walk"], t.get("random_walk_sigma"), step),
                     _bias_instability(t, step),
                     _value(t.get("floor_tau_s"), None, 0.1), _rate_random_walk(t, step)])
    return ReportTable(f"{title}: noise terms (1σ)", ["axis", f"N ({n_unit})", f"B ({unit})", "floor at τ (s)",
                                                      f"K ({k_unit})"], rows)


def _soak_words(data: dict[str, Any]) -> str:
    """The soak before the capture and the die's drift over it, as far as the run logged them."""
    soak, capture = data.get("soak"), data["capture"]
    words = "" if not soak else f", after a soak of {soak['soak_s'] / 60:.0f} min"
    if capture.get("die_start_c") is not None:
        words += f" (die {capture['die_start_c']:.2f} → {capture['die_end_c']:.2f} °C over the capture)"
    return words


def section(result: dict[str, Any]) -> ReportSection | None:
    data = result.get("data") or {}
    if not data.get("allan"):
        return None
    capture = data["capture"]
    paragraphs = [f"{capture['samples']} samples at {capture['sample_rate_hz']:g} Hz "
                  f"({capture['samples'] / capture['sample_rate_hz']:g} s) at rest, {capture['position']}, "
                  f"{capture.get('temperature_c', float('nan')):.1f} °C, after {capture.get('restarts', 0)} "
                  f"restarts{_soak_words(data)}. The three lines N²/τ + (0.664·B)² + K²·τ/3 are fitted together "
                  "to the Allan variance, each τ weighted by its degrees of freedom: N is read at τ = 1 s on the "
                  "−½ line through the τ where white noise dominates, B from the fitted floor / 0.664 (from the "
                  "white line and the floor alone where K is a bound), K at τ = 3 s on the fitted +½ line; K is "
                  "an upper bound (≤) where the capture is too short for the slope to rise above the floor."]
    tables = [_table(data, sensor, title, unit, n_unit, k_unit, step)
              for sensor, title, unit, n_unit, k_unit, _, step in SENSORS]
    figure = ReportFigure("Allan deviation", _plot(data),
                          "Overlapping Allan deviation per axis with its confidence band; the fitted −½, 0 and +½ "
                          "lines (the +½ line dotted where K is only an upper bound); the datasheet's noise "
                          "density dashed.")
    return ReportSection("Noise (Allan deviation)", paragraphs, tables, [figure])


def _panel(ax, curve: dict[str, Any], terms: dict[str, Any], datasheet: float | None, unit: str) -> None:
    tau = np.asarray(curve["tau_s"], dtype=float)
    adev = np.asarray(curve["adev"], dtype=float)
    ax.fill_between(tau, np.asarray(curve["lower"], dtype=float), np.asarray(curve["upper"], dtype=float),
                    color="tab:blue", alpha=0.25, linewidth=0)
    ax.loglog(tau, adev, color="tab:blue", label="σ(τ)")
    ax.loglog(tau, terms["random_walk"] / np.sqrt(tau), color="tab:green", linewidth=0.9, label="N/√τ")
    ax.loglog(tau, np.full_like(tau, FLOOR * terms["bias_instability"]), color="tab:orange", linewidth=0.9,
              label="0.664·B")
    ax.loglog(tau, terms["rate_random_walk"] * np.sqrt(tau / 3.0), color="tab:red", linewidth=0.9,
              linestyle=":" if terms["rate_random_walk_is_upper_bound"] else "-", label="K·√(τ/3)")
    if datasheet:
        ax.loglog(tau, datasheet / np.sqrt(tau), color="black", linestyle="--", linewidth=0.8, label="datasheet")
    low, high = np.nanmin(adev[adev > 0]) / 3, np.nanmax(adev) * 3
    ax.set_ylim(low, high)
    ax.set_xlabel("τ (s)")
    ax.set_ylabel(unit)
    ax.grid(which="major", alpha=0.3)


def _plot(data: dict[str, Any]) -> bytes:
    import matplotlib  # deferred: matplotlib costs ~0.5 s and only a report with a figure needs it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # deferred, as above; after use("Agg")

    # laid out by hand: the constrained layout engine doubled the time of a figure of six log-log panels
    fig, axes = plt.subplots(2, 3, figsize=(11.5, 7.4))
    fig.subplots_adjust(left=0.07, right=0.98, top=0.95, bottom=0.15, wspace=0.32, hspace=0.38)
    for row, (sensor, title, unit, *_, key, _) in enumerate(SENSORS):
        for col, axis in enumerate(AXES):
            ax = axes[row, col]
            _panel(ax, data["allan"][sensor]["axes"][axis], data["noise"][sensor][axis],
                   (data.get("datasheet") or {}).get(key), unit)
            ax.set_title(f"{title} {axis.upper()}")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="lower center", ncols=5, frameon=False)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()
