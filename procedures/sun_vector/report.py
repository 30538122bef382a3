"""The sun-vector report section: sky plot of truth and estimate per lamp, per-face counts table."""

from __future__ import annotations

import io
from typing import Any

import numpy as np

from bench.reports.limit_lines import draw_limits
from bench.reports.section import ReportFigure, ReportSection, ReportTable
from bench.reports.text import format_resolved
from bench.text_safety import plot_label


def azimuth_elevation_deg(v) -> tuple[float, float]:
    """Azimuth from +X toward +Y and elevation above the body XY plane, in degrees."""
    x, y, z = np.asarray(v, float) / np.linalg.norm(v)
    return float(np.degrees(np.arctan2(y, x))), float(np.degrees(np.arcsin(np.clip(z, -1, 1))))


def section(result: dict[str, Any]) -> ReportSection | None:
    data = result.get("data") or {}
    lamps = data.get("lamps") or []
    if not lamps:
        return None
    faces = [f["face"] for f in data.get("faces", [])]
    estimates = ReportTable("Sun vector per lamp (body frame)",
                            ["lamp", "truth az/el (°)", "estimate az/el (°)", "error (°)", "faces used", "note"],
                            [])
    for lamp in lamps:
        truth = "{:.1f} / {:.1f}".format(*azimuth_elevation_deg(lamp["truth_body"]))
        est = ("{:.1f} / {:.1f}".format(*azimuth_elevation_deg(lamp["estimate_body"]))
               if lamp["estimate_body"] else "undetermined")
        estimates.rows.append([str(lamp["index"]), truth, est, format_resolved(lamp["error_deg"], DEG_RESOLUTION),
                               " ".join(lamp["faces_used"]), lamp.get("reason", "")])
    counts = ReportTable("Clear counts per face (mean reading; gain and integration as auto-ranged)",
                         ["lamp", *faces], [])
    for lamp in lamps:
        row = [str(lamp["index"])]
        for face in faces:
            f = lamp["faces"].get(face)
            row.append("n/a" if f is None else
                       f"{f['clear']:.0f} (x{f['gain']}, {(256 - f['atime']) * 2.4:.0f} ms)"
                       + (" SAT" if f["saturated"] else ""))
        counts.rows.append(row)
    dark = ReportTable("Faces", ["face", "identified", "dark counts (154 ms, x1)", "responsivity used", "problem"],
                       [[f["face"], "yes" if f["identified"] else "no", format_resolved(f["dark_counts"], 0.001),
                         format_resolved(f["responsivity_used"], 0.0001), f["problem"]] for f in data.get("faces", [])])
    tables = [estimates, counts, dark]
    cal = data.get("face_calibration")
    if cal:
        tables.append(ReportTable("Face calibration (fitted responsivity, relative, mean 1)",
                                  ["face", "responsivity", "dark offset (counts at 154 ms, x1)"],
                                  [[k, f"{v['responsivity']:.4f}", f"{v['dark_offset_counts']:.1f}"]
                                   for k, v in cal.items()]))
    paragraphs = [f"Face responsivities: {data.get('responsivity_source', 'nominal')}. RMS error "
                  f"{format_resolved(data.get('rms_error_deg'), DEG_RESOLUTION)}°, largest "
                  f"{format_resolved(data.get('max_error_deg'), DEG_RESOLUTION)}°."]
    figures = [ReportFigure("Sky plot", _sky_plot(lamps),
                            "Azimuth and elevation in the body frame of each lamp's true direction "
                            "(circles) and of the estimate (crosses), joined by a line.")]
    if any(lamp["error_deg"] is not None for lamp in lamps):
        figures.append(ReportFigure("Sun-vector error per lamp", error_plot_png(lamps, result),
                                    "Each determined lamp's error against its own limit (dashed); the RMS over "
                                    "the lamps (dotted) is what the RMS limit holds, not any one lamp."))
    return ReportSection("Sun-vector test", paragraphs, tables, figures)


DEG_RESOLUTION = 0.001  # degrees: the tables' angles, as the light.*_deg measurements are reported


def error_plot(lamps, result):
    """The figure: a bar per lamp, the per-lamp limit as a dashed line, the RMS with its limit as a dotted
    line (:func:`bench.reports.limit_lines.draw_limits`)."""
    import matplotlib  # deferred: matplotlib costs ~0.5 s and only a report with a figure needs it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # deferred, as above; after use("Agg")

    errors = [np.nan if lamp["error_deg"] is None else lamp["error_deg"] for lamp in lamps]
    fig, ax = plt.subplots(figsize=(8, 3.4), layout="constrained")
    x = np.arange(len(lamps))
    ax.bar(x, errors, width=0.6, color="tab:blue", label="lamp error")
    draw_limits(ax, result.get("measurements", []), "error_deg", errors)
    ax.set_xticks(x, [plot_label(lamp["index"]) for lamp in lamps])
    ax.set_xlabel("lamp")
    ax.set_ylabel("angle between estimate and truth (°)")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8)
    return fig


def error_plot_png(lamps, result) -> bytes:
    import matplotlib.pyplot as plt  # deferred: error_plot has chosen the Agg backend

    fig = error_plot(lamps, result)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()


def _sky_plot(lamps) -> bytes:
    import matplotlib  # deferred: matplotlib costs ~0.5 s and only a report with a figure needs it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # deferred, as above; after use("Agg")

    fig, ax = plt.subplots(figsize=(8, 4.2), layout="constrained")
    for lamp in lamps:
        taz, tel = azimuth_elevation_deg(lamp["truth_body"])
        ax.plot(taz, tel, "o", color="tab:blue", markersize=7, fillstyle="none")
        ax.annotate(plot_label(lamp["index"]), (taz, tel), textcoords="offset points", xytext=(5, 5), fontsize=8)
        if lamp["estimate_body"]:
            eaz, eel = azimuth_elevation_deg(lamp["estimate_body"])
            ax.plot(eaz, eel, "x", color="tab:red", markersize=7)
            if abs(eaz - taz) < 180:
                ax.plot([taz, eaz], [tel, eel], "-", color="tab:red", linewidth=0.8)
        else:
            ax.plot(taz, tel, "s", color="tab:orange", markersize=10, fillstyle="none")
    ax.set_xlim(-180, 180)
    ax.set_ylim(-90, 90)
    ax.set_xticks(range(-180, 181, 45))
    ax.set_yticks(range(-90, 91, 30))
    ax.set_xlabel("azimuth in the body frame (°, from +X toward +Y)")
    ax.set_ylabel("elevation above body XY (°)")
    ax.grid(alpha=0.3)
    ax.plot([], [], "o", color="tab:blue", fillstyle="none", label="truth")
    ax.plot([], [], "x", color="tab:red", label="estimate")
    ax.plot([], [], "s", color="tab:orange", fillstyle="none", label="undetermined")
    ax.legend(loc="lower right", fontsize=8)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    return buf.getvalue()
