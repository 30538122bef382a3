"""Limits on a plot of logged values, each drawn as what it limits.

A limit on each value (a lamp's error ≤ 5°) is a horizontal line the values can be held to one by one.
A limit on an RMS over them (the RMS error ≤ 2°) is not: drawn as a line across the values it would say
that any value above 2° fails, which is false. It is drawn as the RMS of the plotted values (a dotted line
at that height, labelled with the RMS limit), which is what the limit is held against.
"""

from __future__ import annotations

import math
from typing import Any

from bench.text_safety import plot_label


def is_rms(name: str) -> bool:
    """The measurement is an RMS over several values (its name has a part starting with "rms_")."""
    return any(part.startswith("rms_") for part in str(name).split("."))


def rms(values) -> float | None:
    finite = [float(v) for v in values if isinstance(v, (int, float)) and math.isfinite(v)]
    return math.sqrt(sum(v * v for v in finite) / len(finite)) if finite else None


def _limit_text(m: dict[str, Any]) -> str:
    low, high = m.get("low"), m.get("high")
    if low is not None and high is not None:
        return f"{low:g} … {high:g}"
    return f"≤ {high:g}" if high is not None else f"≥ {low:g}"


def draw_limits(ax, measurements: list[dict[str, Any]], leaf: str, values) -> None:
    """On ``ax``, the limits of the measurements whose names hold ``leaf`` (a plotted field's last name),
    each once: a per-value limit as a dashed line, an RMS limit as the plotted values' RMS (``values``)."""
    drawn: set = set()
    for m in measurements:
        if not leaf or leaf not in m["name"]:
            continue
        unit = m.get("unit", "")
        if is_rms(m["name"]):
            value = rms(values)
            if value is None or ("rms", m["name"]) in drawn or (m.get("low") is None and m.get("high") is None):
                continue
            drawn.add(("rms", m["name"]))
            ax.axhline(value, color="tab:purple", linestyle=":", linewidth=1.2,
                       label=plot_label(f"RMS of these values {value:.3g} {unit} (RMS limit {_limit_text(m)} {unit})"))
            continue
        for bound in ("low", "high"):
            if m.get(bound) is not None and (bound, m[bound]) not in drawn:
                drawn.add((bound, m[bound]))
                ax.axhline(m[bound], color="tab:red", linestyle="--", linewidth=0.8,
                           label=plot_label(f"{bound} limit {m[bound]:g} {unit} (each value)"))
