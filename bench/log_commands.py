"""``bench log``: review, verify, recover, report and export run logs from the MCAP file alone."""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from bench.errors import EXIT_ERROR, ConfigError
from bench.logfile import LogError, iter_topic, last_message, recover, summarise, verify
from bench.reports.text import format_limits, format_value


def _time(t: float | None) -> str:
    if t is None:
        return "n/a"
    import time
    return time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(t))


def cmd_info(args, console: Console) -> int:
    summary = summarise(args.file)
    if args.json:
        print(json.dumps(summary.as_dict(), indent=2))
        return 0
    run = summary.run
    console.print(f"{summary.path}: {run.get('procedure', '?')} run of unit {run.get('serial', '?')} at station "
                  f"{run.get('station', '?')}, software {run.get('software_version', '?')}", markup=False)
    if summary.finished:
        console.print(f"outcome {summary.result.get('outcome', '?')}, from {_time(summary.start_time)} for "
                      f"{(summary.end_time or 0) - (summary.start_time or 0):.1f} s, {summary.message_count} messages, "
                      f"{summary.size_bytes} bytes", markup=False)
    else:
        console.print(summary.note, style="bold yellow", markup=False)
    table = Table(title="Topics", title_justify="left")
    for column in ("topic", "messages", "rate (Hz)"):
        table.add_column(column)
    for t in summary.topics:
        table.add_row(t.topic, str(t.messages), "" if t.rate_hz is None else f"{t.rate_hz:.1f}")
    console.print(table)
    if summary.measurements:
        table = Table(title="Measurements", title_justify="left")
        for column in ("measurement", "value", "unit", "limits", "outcome"):
            table.add_column(column)
        for m in summary.measurements:
            table.add_row(m["name"], format_value(m["value"]), m["unit"], format_limits(m), m["outcome"])
        console.print(table)
    return 0


def cmd_verify(args, console: Console) -> int:
    problems = verify(args.file)
    if not problems:
        console.print(f"{args.file}: CRCs good, finished, result consistent with its measurements.",
                      style="bold green", markup=False)
        return 0
    for p in problems:
        console.print(f"{args.file}: {p}", style="bold red", markup=False, soft_wrap=True)
    return EXIT_ERROR


def cmd_recover(args, console: Console) -> int:
    r = recover(args.file, args.output)
    where = "no damage found" if r.damage_offset is None else \
        f"the damage begins at byte {r.damage_offset} of {r.size_bytes} ({r.problem})"
    console.print(f"saved {r.messages} messages and {r.metadata} metadata records to {args.output}; {where}.",
                  markup=False, soft_wrap=True)
    return 0


def cmd_report(args, console: Console) -> int:
    from bench.reports import write_reports
    from bench.runner import sha256_of

    path = Path(args.file)
    result = last_message(path, "/result")
    if result is None:
        raise LogError(f"{path} holds no /result message: the run did not end, so there is no report to remake")
    result["log"] = {"file": path.name, "sha256": sha256_of(path)}
    out = Path(args.output) if args.output else path.parent
    out.mkdir(parents=True, exist_ok=True)
    try:
        written = write_reports(out, result)
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        raise LogError(f"{path}: the logged result is incomplete or damaged ({type(exc).__name__}: {exc}), so "
                       "no report can be made from it") from None
    console.print(f"wrote {', '.join(p.name for p in written)} to {out}", markup=False)
    return 0


def _flatten(message: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(message, dict):
        out = {}
        for k, v in message.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out
    if isinstance(message, list) and all(not isinstance(v, (dict, list)) for v in message):
        return {f"{prefix}{i}": v for i, v in enumerate(message)} if message else {prefix[:-1]: ""}
    return {prefix[:-1]: json.dumps(message) if isinstance(message, list) else message}


def cmd_export(args, console: Console) -> int:
    if args.format not in ("csv", "jsonl"):
        raise ConfigError(f"--format is csv or jsonl, not {args.format!r}")
    rows = ((t, m) for t, m in iter_topic(args.file, args.topic))
    out = open(args.output, "w", newline="") if args.output else sys.stdout
    count = 0
    try:
        if args.format == "jsonl":
            for t, m in rows:
                out.write(json.dumps({"log_time_ns": t, **m}) + "\n")
                count += 1
        else:
            writer = None
            for t, m in rows:
                flat = {"log_time_ns": t, **_flatten(m)}
                if writer is None:
                    writer = csv.DictWriter(out, fieldnames=list(flat), extrasaction="ignore")
                    writer.writeheader()
                writer.writerow(flat)
                count += 1
    finally:
        if args.output:
            out.close()
    if args.output:
        console.print(f"exported {count} messages of {args.topic} to {args.output}", markup=False)
    return 0
