"""``bench log campaign``: one row per run under a folder, the pass rate, and the spread of key results.

Reads only each log's summary and metadata (``bench.logfile.summarise``), on
every core, so thousands of logs take seconds.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bench.errors import BenchError
from bench.logfile import summarise

KEY_RESULTS = {
    "six-position": ("accel.zero_g_offset.x", "accel.zero_g_offset.y", "accel.zero_g_offset.z",
                     "accel.sensitivity_error.x", "accel.sensitivity_error.y", "accel.sensitivity_error.z",
                     "accel.max_position_residual"),
    "sun-vector": ("light.rms_error_deg", "light.lamps_undetermined"),
    "attitude-check": ("attitude.rms_error_deg", "attitude.poses_undetermined", "attitude.field_magnitude_error_pct"),
    "record": ("record.imu_dropped_samples", "record.imu_rate_error_pct"),
}


@dataclass
class CampaignRow:
    file: str
    serial: str
    procedure: str
    date: str
    outcome: str
    results: dict[str, float]
    note: str = ""


def _row(path: str) -> CampaignRow | None:
    try:
        s = summarise(path)
    except BenchError as exc:
        return CampaignRow(path, "", "", "", "UNREADABLE", {}, str(exc))
    run = s.run
    if run.get("kind") == "simulation":  # `bench simulate` output is not a unit's run
        return None
    outcome = s.result.get("outcome", "UNFINISHED") if s.finished else "UNFINISHED"
    keys = KEY_RESULTS.get(run.get("procedure", ""), ())
    results = {m["name"]: m["value"] for m in s.measurements if m["name"] in keys and m["value"] is not None}
    return CampaignRow(path, run.get("serial", ""), run.get("procedure", ""), run.get("start_time", "")[:19],
                       outcome, results, "" if s.finished else s.note)


def campaign(folder: str | Path, workers: int | None = None) -> list[CampaignRow]:
    folder = Path(folder)
    if not folder.is_dir():
        raise BenchError(f"{folder} is not a folder: give the folder that holds the run folders")
    files = sorted(str(p) for p in folder.rglob("*.mcap") if p.is_file())
    if not files:
        return []
    workers = workers or os.cpu_count() or 1
    if workers == 1 or len(files) < 8:
        rows = [_row(f) for f in files]
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            rows = list(pool.map(_row, files, chunksize=max(1, len(files) // (workers * 4))))
    return [r for r in rows if r is not None]


def spread(rows: list[CampaignRow]) -> dict[str, dict[str, dict[str, float]]]:
    """Per procedure and key result: n, mean, std, min, max across the runs that have it."""
    out: dict[str, dict[str, dict[str, float]]] = {}
    for procedure, keys in KEY_RESULTS.items():
        for key in keys:
            values = np.array([r.results[key] for r in rows if r.procedure == procedure and key in r.results])
            if len(values):
                out.setdefault(procedure, {})[key] = {
                    "n": int(len(values)), "mean": float(values.mean()), "std": float(values.std(ddof=1)) if
                    len(values) > 1 else 0.0, "min": float(values.min()), "max": float(values.max())}
    return out


def campaign_document(rows: list[CampaignRow]) -> dict[str, Any]:
    judged = [r for r in rows if r.outcome in ("PASS", "FAIL")]
    passed = sum(r.outcome == "PASS" for r in judged)
    return {"runs": [r.__dict__ for r in rows], "count": len(rows), "judged": len(judged), "passed": passed,
            "pass_rate": passed / len(judged) if judged else None, "spread": spread(rows)}
