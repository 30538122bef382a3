"""What `bench simulate attitude` writes: simulation.mcap, summary.json, report.html and report.md.

The report draws the seed's Fig. 4.2 (attitude errors) and Fig. 4.3 (angular-rate errors) against time,
with the filter's ±3σ. The attitude errors are the components of the error rotation in the body frame
(for small errors, the roll, pitch and yaw errors about the body axes), the frame the filter's covariance
is in, so the bounds belong to the curves they are drawn with; Euler-angle differences would not have
bounds of their own and blow up near gimbal lock.
"""

from __future__ import annotations

import base64
import io
import json
import time
from dataclasses import asdict
from html import escape
from pathlib import Path
from typing import Any

import numpy as np

from bench.log import schema as topics
from bench.log.runlog import RunLog
from bench.safe_files import write_bytes_atomic, write_text_atomic
from bench.simulation.attitude_study import StudyResult
from bench.simulation.sensors import SUN_REF, dipole_field_nt

DEG = np.pi / 180
AXES = ("x", "y", "z")


class _FixedClock:
    def __init__(self, t: float):
        self.t = t

    def now(self) -> float:
        return self.t


def _list(a) -> list:
    return [float(x) for x in np.ravel(a)]


def write_log(result: StudyResult, path: Path, started: float, stats: dict[str, Any]) -> None:
    """Every truth sample, sensor sample, QUEST solution and filter state of run 0, as JSON on MCAP."""
    metadata = {"kind": "simulation", "study": "attitude", "options": json.dumps(asdict(result.options)),
                "sensors": json.dumps(asdict(result.suite)), "started": f"{started:.6f}"}
    clock = _FixedClock(started)  # set to each step's simulated time: the time its messages are logged at
    written = tuple(t for t in topics.SIMULATION_TOPICS  # only what this study writes: no star tracker, no channel
                    if t is not topics.SIM_STAR_TRACKER or result.measurements.star_tracker is not None)
    log = RunLog(path, clock, metadata, topics=written)
    try:
        m = result.measurements
        t = result.t_s
        att_err = result.attitude_error_rad()[0]
        rate_err = result.rate_error_rad_s()[0]
        rate_sigma = result.rate_sigma_rad_s()[0]
        bias_err = result.bias_error_rad_s()[0]
        sigma = np.sqrt(np.diagonal(result.covariance[0], axis1=-2, axis2=-1))
        nees = result.nees()[0]
        vector_at = {int(k): i for i, k in enumerate(m.vector_index)}
        star_at = {int(k): i for i, k in enumerate(m.star_tracker_index)} if m.star_tracker is not None else {}
        quest_err = result.quest_error_rad()[0]
        for k, tk in enumerate(t):
            at = clock.t = started + float(tk)
            log.write(topics.SIM_TRUTH, {"t_s": float(tk), "quaternion": _list(result.q_true[k]),
                                         "rate_rad_s": _list(result.rate_true_rad_s[k]),
                                         "gyro_bias_rad_s": _list(result.bias_true_rad_s[0, k])}, at)
            if k > 0:
                log.write(topics.SIM_GYRO, {"t_s": float(tk), "rate_rad_s": _list(m.gyro_rad_s[0, k - 1]),
                                            "interval_s": result.suite.gyro_interval_s}, at)
            if k in vector_at:
                i = vector_at[k]
                log.write(topics.SIM_VECTORS, {"t_s": float(tk), "sun_body": _list(m.sun_body[0, i]),
                                               "sun_ref": _list(SUN_REF), "field_body_nt": _list(m.mag_body_nt[0, i]),
                                               "field_ref_nt": _list(dipole_field_nt(tk))}, at)
                log.write(topics.SIM_QUEST, {"t_s": float(tk), "quaternion": _list(result.q_quest[0, i]),
                                             "covariance_rad2": _list(result.quest_covariance[0, i]),
                                             "error_rad": _list(quest_err[i]),
                                             "error_deg": float(np.linalg.norm(quest_err[i]) / DEG)}, at)
            if k in star_at:
                log.write(topics.SIM_STAR_TRACKER, {"t_s": float(tk),
                                                    "quaternion": _list(m.star_tracker[0, star_at[k]])}, at)
            log.write(topics.SIM_ESTIMATE, {
                "t_s": float(tk), "quaternion": _list(result.q_est[0, k]),
                "gyro_bias_rad_s": _list(result.bias_est_rad_s[0, k]), "sigma": _list(sigma[k]),
                "attitude_error_rad": _list(att_err[k]), "gyro_bias_error_rad_s": _list(bias_err[k]),
                "nees": float(nees[k])}, at)
            if k > 0:
                log.write(topics.SIM_RATE_ESTIMATE, {"t_s": float(tk), "rate_rad_s": _list(result.rate_est_rad_s[0, k]),
                                                     "error_rad_s": _list(rate_err[k]),
                                                     "sigma_rad_s": _list(rate_sigma[k])}, at)
    finally:
        log.close({"kind": "simulation", "statistics": json.dumps(stats)})


ENVELOPE_BINS = 600  # at most this many points on a drawn ±3σ curve


def sigma_envelope(t: np.ndarray, bound: np.ndarray, period_s: float,
                   bins: int = ENVELOPE_BINS) -> tuple[np.ndarray, np.ndarray]:
    """(times, upper envelope) of a non-negative bound such as 3σ: its largest value in each span of
    ``period_s`` (at least 1/``bins`` of the series), at the span's middle. The filter's σ is a sawtooth at
    its measurement updates (small at each fix, growing until the next; 1 Hz with the star tracker): drawn
    sample by sample over minutes it is a solid band that hides the error, while its envelope over one
    update period is one thin line that still bounds every sample."""
    t, bound = np.asarray(t, float), np.asarray(bound, float)
    if len(t) < 2:
        return t, bound
    span = max(period_s, (t[-1] - t[0]) / bins)
    full = max(1, int(np.floor((t[-1] - t[0]) / span)))  # a short last span joins the one before it
    index = np.minimum(np.floor((t - t[0]) / span).astype(int), full - 1)
    starts = np.flatnonzero(np.r_[True, index[1:] != index[:-1]])
    ends = np.r_[starts[1:], len(t)]
    with np.errstate(all="ignore"):
        upper = np.array([np.nanmax(bound[a:b]) if np.any(np.isfinite(bound[a:b])) else np.nan
                          for a, b in zip(starts, ends, strict=True)])
    return (t[starts] + t[ends - 1]) / 2, upper


def three_axes_figure(t, error, sigma, ylabels, title, scatter=None, ylims=None, from_index=0, period_s=1.0):
    """Three stacked time series of an error with its ±3σ envelope (and optionally QUEST's scatter): the
    figure, so a test can look at what is drawn. The error line is drawn over the bounds; ``period_s`` is the
    filter's slowest measurement update (see :func:`sigma_envelope`)."""
    import matplotlib  # deferred: matplotlib is heavy and only the report's figures need it

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # deferred too, and only after the Agg backend is chosen

    k = slice(from_index, None)
    fig, axes = plt.subplots(3, 1, figsize=(9, 7 if scatter is not None else 6), sharex=True)
    for i, ax in enumerate(axes):
        te, upper = sigma_envelope(t[k], 3 * sigma[k, i], period_s)
        ax.fill_between(te, -upper, upper, color="tab:red", alpha=0.12, linewidth=0, zorder=1)
        ax.plot(te, upper, lw=0.8, color="tab:red", label="±3σ (envelope)", zorder=2)
        ax.plot(te, -upper, lw=0.8, color="tab:red", zorder=2)
        if scatter is not None:
            ax.plot(scatter[0], scatter[1][:, i], ".", ms=2, color="0.6", label="QUEST error", zorder=2.5)
        ax.plot(t[k], error[k, i], lw=0.7, color="tab:blue", label="EKF error", zorder=3)
        if ylims is not None:
            ax.set_ylim(-ylims[i], ylims[i])
        ax.set_ylabel(ylabels[i])
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8, ncol=3)
    axes[0].set_title(title, fontsize=9)
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    return fig


def _three_axes(*args, **kwargs) -> bytes:
    """:func:`three_axes_figure` as PNG."""
    import matplotlib.pyplot as plt  # deferred: three_axes_figure has chosen the Agg backend

    fig = three_axes_figure(*args, **kwargs)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    plt.close(fig)
    return buf.getvalue()


def update_period_s(result: StudyResult) -> float:
    """The filter's slowest measurement update: the period its σ saw-tooths with."""
    suite = result.suite
    star = suite.star_tracker_interval_s if suite.star_tracker_sigma_rad is not None else 0.0
    return max(suite.vector_interval_s, star)


def figure_specs(result: StudyResult) -> list[tuple[str, tuple, dict[str, Any]]]:
    """The report's figures as (name, arguments and keywords of :func:`three_axes_figure`)."""
    t = result.t_s
    settled = max(1, len(t) // 20)  # the zoomed plots leave the start from QUEST out
    err, sig = result.attitude_error_rad()[0] / DEG, result.attitude_sigma_rad()[0] / DEG
    quest = result.quest_error_rad()[0] / DEG
    quest_bound = 1.2 * np.nanpercentile(np.abs(quest), 99, axis=0)
    rate, rate_sig = result.rate_error_rad_s()[0] / DEG, result.rate_sigma_rad_s()[0] / DEG
    euler, euler_sig = (x[0] / DEG for x in result.euler_error_rad())
    euler_bound = 1.5 * np.maximum(np.nanpercentile(np.abs(euler[settled:]), 99, axis=0),
                                   np.nanpercentile(3 * euler_sig[settled:], 50, axis=0))
    deg = [f"{a} (deg)" for a in AXES]
    period = {"period_s": update_period_s(result)}
    return [
        ("Fig. 4.2: attitude errors about the body axes, EKF and QUEST",
         (t, err, sig, deg, "Attitude error (estimate − truth) about the body axes, with the filter's ±3σ"),
         {"scatter": (t[result.measurements.vector_index], quest), "ylims": quest_bound, **period}),
        ("Fig. 4.2, the filter's scale",
         (t, err, sig, deg, "Attitude error of the EKF alone, with ±3σ"), {"from_index": settled, **period}),
        ("Fig. 4.2 as the seed draws it: Euler-angle errors",
         (t, euler, euler_sig, ("pitch ϑ (deg)", "yaw ψ (deg)", "roll φ (deg)"),
          "Euler-angle errors of the EKF (estimate − truth), with ±3σ through the Euler kinematics; the "
          "bounds spike where ϑ nears ±90°"), {"ylims": euler_bound, **period}),
        ("Fig. 4.3: angular-rate errors",
         (t, rate, rate_sig, [f"{a} (deg/s)" for a in AXES], "Angular-rate error (estimate − truth), with ±3σ"),
         period),
    ]


def _figures(result: StudyResult) -> list[tuple[str, bytes]]:
    return [(name, _three_axes(*args, **kwargs)) for name, args, kwargs in figure_specs(result)]


def option_rows(result: StudyResult) -> list[tuple[str, str]]:
    """The options the study ran with, each as ``bench simulate`` takes it or as the study fixed it."""
    o = result.options
    return [
        ("sensor set (--sensors)", result.suite.name), *result.suite.describe(),
        ("duration (--duration)", f"{o.duration_s:g} s"), ("seed (--seed)", str(o.seed)),
        ("Monte Carlo runs (--runs)", f"{o.runs} (statistics over all; the log and the plots show the first)"),
        ("initial body rate (--rate-deg-s)", " / ".join(f"{x:g}" for x in o.initial_rate_deg_s) + " °/s"),
        ("inertia (body frame)", " / ".join("[" + ", ".join(f"{x:g}" for x in row) + "]"
                                            for row in o.inertia_kg_m2) + " kg m²"),
        ("filter's gyro σ / true gyro σ", f"{o.filter_gyro_noise_scale:g}"),
    ]


def nees_band_row(stats: dict[str, Any]) -> tuple[str, str] | None:
    """The line the terminal prints for several runs: how often the runs' mean NEES is inside its 95 % band."""
    if stats.get("nees_steps_in_band") is None:
        return None
    lo, hi = stats["nees_band_95"]
    return (f"steps with the runs' mean NEES inside [{lo:.2f}, {hi:.2f}]", f"{100 * stats['nees_steps_in_band']:.1f} %")


def _rows(result: StudyResult, stats: dict[str, Any]) -> list[tuple[str, str]]:
    def triple(v, fmt="{:.4f}"):
        return " / ".join(fmt.format(x) for x in v)

    band = nees_band_row(stats)
    return [
        *option_rows(result),
        ("settled after", f"{stats['settled_after_s']:g} s (statistics below are from then on)"),
        ("EKF attitude error RMS x / y / z", triple(stats["ekf_attitude_rms_deg"]) + " °"),
        ("EKF attitude error, largest", f"{stats['ekf_attitude_max_deg']:.4f} °"),
        ("EKF attitude errors inside ±3σ", f"{100 * stats['ekf_attitude_within_3_sigma']:.2f} %"),
        ("EKF rate error RMS x / y / z", triple(stats["ekf_rate_rms_deg_s"], "{:.5f}") + " °/s"),
        ("EKF rate errors inside ±3σ", f"{100 * stats['ekf_rate_within_3_sigma']:.2f} %"),
        ("QUEST attitude error RMS x / y / z", triple(stats["quest_attitude_rms_deg"]) + " °"),
        ("QUEST errors inside its ±3σ", f"{100 * stats['quest_attitude_within_3_sigma']:.2f} %"),
        ("gyro bias error at the end x / y / z", triple(stats["final_bias_error_deg_s"], "{:.5f}") + " °/s"),
        ("mean NEES (6 states; 6 if consistent)", f"{stats['mean_nees']:.2f}"),
        *([band] if band is not None else []),
    ]


def summary_rows(result: StudyResult, stats: dict[str, Any]) -> list[tuple[str, str]]:
    """The report's table without the sensor description (for the terminal)."""
    return [r for r in _rows(result, stats) if r[0].startswith(("EKF", "QUEST", "gyro bias error", "mean NEES",
                                                                 "settled", "steps with the runs' mean NEES"))]


def write_report(result: StudyResult, folder: Path, stats: dict[str, Any]) -> None:
    rows = _rows(result, stats)
    figures = _figures(result)
    o = result.options
    title = f"Attitude determination study: {result.suite.name}, {o.duration_s:g} s, seed {o.seed}, " \
            f"{o.runs} run{'s' if o.runs != 1 else ''}"
    intro = ("A torque-free rigid body tumbles; the sensors of the seed's Table 5.1 observe it; QUEST solves each "
             "sun/magnetometer epoch alone and a multiplicative EKF (attitude and gyro bias) fuses them with the "
             "gyro, starting from the first QUEST solution. Errors are estimate minus truth about the body axes.")
    html = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{escape(title)}</title><style>"
            "body{font-family:system-ui,sans-serif;margin:2em;max-width:70em}td,th{border:1px solid #ccc;"
            "padding:0.2em 0.6em;text-align:left}table{border-collapse:collapse}</style></head><body>",
            f"<h1>{escape(title)}</h1><p>{escape(intro)}</p><table>"]
    html += [f"<tr><th>{escape(k)}</th><td>{escape(v)}</td></tr>" for k, v in rows]
    html.append("</table>")
    for name, png in figures:
        html.append(f"<figure><img alt='{escape(name)}' src='data:image/png;base64,"
                    f"{base64.b64encode(png).decode('ascii')}'><figcaption>{escape(name)}</figcaption></figure>")
    html.append("</body></html>\n")
    write_text_atomic(folder / "report.html", "\n".join(html))
    md = [f"# {title}", "", intro, "", "| item | value |", "|---|---|"]
    md += [f"| {k} | {v} |" for k, v in rows]
    for i, (name, png) in enumerate(figures):
        fname = f"figure_{i + 1}.png"
        write_bytes_atomic(folder / fname, png)
        md += ["", f"![{name}]({fname})"]
    write_text_atomic(folder / "report.md", "\n".join(md) + "\n")


def write_all(result: StudyResult, folder: Path, stats: dict[str, Any]) -> None:
    started = time.time()
    write_text_atomic(folder / "summary.json", json.dumps({"options": asdict(result.options), "statistics": stats},
                                                          indent=2) + "\n")
    write_log(result, folder / "simulation.mcap", started, stats)
    write_report(result, folder, stats)
