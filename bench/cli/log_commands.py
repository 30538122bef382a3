"""``bench log``: review, verify, recover, report and export run logs from the MCAP file alone."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table
from rich.text import Text

import procedures
from bench.cli.csv_export import PUBLISH_COLUMN, write_rows
from bench.cli.tables import print_table
from bench.errors import EXIT_ERROR, ConfigError
from bench.log.imu_samples import AXES, BATCH_TOPIC
from bench.log.imu_samples import TOPICS as IMU_TOPICS
from bench.log.logfile import LogError, UnknownTopic, iter_topic_times, last_message, recover, summarise, verify
from bench.log.specs import MAX_NUMBER
from bench.log.values import fail, named_procedure, validate_measurements, validate_result_document
from bench.reports.limit_lines import draw_limits
from bench.reports.text import format_limits, format_measurement, format_value
from bench.run.rundir import sanitise
from bench.safe_files import OutputError, atomic_output, refuse_overwriting_inputs
from bench.text_safety import plot_label, print_safe, safe_text, terminal_safe


def _table(title: str, columns, **column_options) -> Table:
    """A table whose title and cells are shown as plain text: a log's strings are never rich markup."""
    table = Table(title=safe_text(title), title_justify="left")
    for column in columns:
        table.add_column(column, **column_options)
    return table


def _add_row(table: Table, *cells) -> None:
    table.add_row(*(safe_text(c) for c in cells))


def _time(t: float | None) -> str:
    if t is None:
        return "n/a"
    return time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime(t))


def cmd_info(args, console: Console) -> int:
    summary = summarise(args.file, procedures.find)
    if args.json:
        print(json.dumps(summary.as_dict(), indent=2))
        return 0
    run = summary.run
    if run.get("kind") == "simulation":
        return _simulation_info(summary, console)
    print_safe(console, f"{summary.path}: {run.get('procedure', '?')} run of unit {run.get('serial', '?')} at "
                        f"station {run.get('station', '?')}, software {run.get('software_version', '?')}")
    if summary.finished:
        print_safe(console, f"outcome {summary.result.get('outcome', '?')}, from {_time(summary.start_time)} for "
                            f"{(summary.end_time or 0) - (summary.start_time or 0):.1f} s, {summary.message_count} "
                            f"messages, {summary.size_bytes} bytes")
    else:
        print_safe(console, summary.note, "bold yellow")
    console.print(_topic_table(summary))
    if any(t.topic == BATCH_TOPIC and t.messages for t in summary.topics):  # its rate is the drains', not the IMU's
        print_safe(console, f"{BATCH_TOPIC} holds a message per FIFO drain, its samples as columns; 'bench log "
                            f"export --topic {BATCH_TOPIC}' gives a row per sample.")
    if summary.measurements:
        print_table(console, "Measurements", ("measurement", "value", "unit", "limits", "outcome"),
                    [(m["name"], format_measurement(m), m["unit"], format_limits(m), m["outcome"])
                     for m in summary.measurements])
    return 0


def _topic_table(summary) -> Table:
    table = _table("Topics", ("topic", "messages", "rate (Hz)"))
    for t in summary.topics:
        _add_row(table, t.topic, str(t.messages), "" if t.rate_hz is None else f"{t.rate_hz:.1f}")
    return table


def _simulation_info(summary, console: Console) -> int:
    try:
        options = json.loads(summary.run.get("options", "{}"))
    except ValueError:
        options = {}
    print_safe(console, f"{summary.path}: {summary.run.get('study', '?')} simulation, sensors "
                        f"{options.get('suite', '?')}, seed {options.get('seed', '?')}, "
                        f"{options.get('duration_s', '?')} s simulated, {summary.message_count} messages, "
                        f"{summary.size_bytes} bytes")
    if not summary.finished:
        print_safe(console, summary.note, "bold yellow")
    console.print(_topic_table(summary))
    return 0


def cmd_verify(args, console: Console) -> int:
    problems = verify(args.file, procedures.find)
    if not problems:
        summary = summarise(args.file)
        what = "a simulation log" if summary.run.get("kind") == "simulation" else \
            "result consistent with its measurements"
        # an older log's header and run metadata are covered by no CRC: "good" must not claim them
        unsealed = "" if summary.sealed else (" (a log from before adcs-bench 0.2.0: its header and run metadata "
                                              "carry no CRC, so damage there cannot be seen)")
        print_safe(console, f"{args.file}: CRCs good, finished, {what}{unsealed}.", "bold green")
        return 0
    for p in problems:
        print_safe(console, f"{args.file}: {p}", "bold red")
    return EXIT_ERROR


def cmd_recover(args, console: Console) -> int:
    refuse_overwriting_inputs(args.output, [args.file])  # before anything is opened: a link to the log is the log
    r = recover(args.file, args.output)
    if r.damage_offset is None:
        where = "no damage found"
    elif not r.located:
        where = f"the log is damaged: {r.problem}"
    else:
        where = f"the damage begins at byte {r.damage_offset} of {r.size_bytes} ({r.problem})"
    print_safe(console, f"saved {r.messages} messages and {r.metadata} metadata records to {args.output}; {where}"
                        f"{_left_out(r.skipped_chunks)}.")
    return 0


SKIPPED_LISTED = 5  # chunks named one by one; more are counted


def _left_out(skipped: list[tuple[int, str]]) -> str:
    """The damaged chunks recover left out, each by its byte offset (the first few, then a count)."""
    if not skipped:
        return ""
    named = ", ".join(f"byte {offset}" for offset, _ in skipped[:SKIPPED_LISTED])
    more = f" and {len(skipped) - SKIPPED_LISTED} more" if len(skipped) > SKIPPED_LISTED else ""
    return f"; {len(skipped)} damaged chunk{'s' if len(skipped) != 1 else ''} left out (at {named}{more})"


def _refuse_simulation(path: Path, what: str) -> None:
    if summarise(path).run.get("kind") == "simulation":
        raise LogError(f"{path} is a simulation log, not a run: it has no result to {what}; its report is the "
                       "report.html beside it, and 'bench simulate' with the same options and seed remakes it")


def cmd_report(args, console: Console) -> int:
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    from bench.reports import write_reports
    from bench.run.runner import sha256_of

    path = Path(args.file)
    _refuse_simulation(path, "make a report from")
    result = last_message(path, "/result")
    if result is None:
        raise LogError(f"{path} holds no /result message: the run did not end, so there is no report to remake")
    descriptor = named_procedure(procedures.find, result)  # a log of a procedure not installed: no section
    validate_result_document(result, f"{path}: the /result message", descriptor)  # before any file is written
    result["log"] = {"file": path.name, "sha256": sha256_of(path)}
    out = Path(args.output) if args.output else path.parent
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the folder {terminal_safe(out)} for the reports ({exc.strerror}): give "
                          "another folder with -o") from None
    try:
        written = write_reports(out, result, log=path, section=descriptor.section if descriptor else None)
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        raise LogError(f"{terminal_safe(path)}: the logged result is incomplete or damaged ({type(exc).__name__}: "
                       f"{terminal_safe(exc)}), so no report can be made from it") from None
    print_safe(console, f"wrote {', '.join(p.name for p in written)} to {out}")
    return 0


class _TerminalSafeWriter:
    """Standard output when it is a terminal: the exported data is shown with its control characters
    escaped, so a logged string cannot drive the terminal (a pipe or a file gets the data as it is)."""

    def __init__(self, stream):
        self.stream = stream

    def write(self, text: str) -> int:
        return self.stream.write(terminal_safe(text.replace("\r\n", "\n"), multiline=True))


def _topic_messages(path, topic: str, sample_order: bool = False):
    """iter_topic_times, with a --topic the log lacks refused as a usage mistake (exit 2), as a wrong --format
    is: the log is fine, the command line is not."""
    try:
        yield from iter_topic_times(path, topic, sample_order=sample_order)
    except UnknownTopic as exc:
        raise ConfigError(str(exc)) from None


def cmd_export(args, console: Console) -> int:
    """To -o (written atomically, never over the log; a link the user gives is followed) or to stdout."""
    if args.format not in ("csv", "jsonl"):
        raise ConfigError(f"--format is csv or jsonl, not {terminal_safe(repr(args.format))}")

    def rows():  # a CSV reads the topic twice: its header from every message, then the rows; each message
        # gives its sample time beside the time the bench received it (issue 13's MCAP time contract)
        return ((t, {PUBLISH_COLUMN: p, **m}) for t, p, m in _topic_messages(args.file, args.topic))

    if not args.output:
        write_rows(_TerminalSafeWriter(sys.stdout) if sys.stdout.isatty() else sys.stdout, rows, args.format)
        return 0
    with atomic_output(args.output, inputs=[args.file], text=True, newline="", follow_symlink=True) as out:
        count = write_rows(out, rows, args.format)
    noun = "samples" if args.topic in IMU_TOPICS else "messages"  # an IMU topic is exported sample by sample
    print_safe(console, f"exported {count} {noun} of {args.topic} to {args.output}")
    return 0


def cmd_campaign(args, console: Console) -> int:
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    from bench.log.campaign import campaign, campaign_document
    from bench.reports.campaign_view import print_campaign

    rows = campaign(args.folder, procedures.key_results, procedures.find)
    doc = campaign_document(rows, procedures.key_results)
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    print_campaign(console, args.folder, rows, doc)
    return 0


def cmd_plot(args, console: Console) -> int:
    import matplotlib  # deferred: matplotlib takes a second to import and only plot and reports need it

    matplotlib.use("Agg")
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    import matplotlib.pyplot as plt

    out = Path(args.output) if args.output else Path(args.file).with_name(plot_file_name(args.topic, args.field))
    refuse_overwriting_inputs(out, [args.file])
    image_format = _image_format(out)
    times, values, fields, number = [], [], set(), 0
    for number, (_, t, message) in enumerate(_topic_messages(args.file, args.topic, sample_order=True), start=1):
        value = _field(message, args.field)
        if value is None:
            if not values:  # the names are needed only for the sentence that no message has the field
                fields |= numeric_fields(message)
            continue
        times.append(t / 1e9)
        values.append(_plottable(value, f"{args.file}: {args.topic} message {number}", args.field))
    if not values:  # a --field the topic's messages do not have is a usage mistake (exit 2); no data is not
        raise (ConfigError if fields else LogError)(_no_such_field(args.file, args.topic, args.field, fields, number))
    t0 = times[0]
    fig, ax = plt.subplots(figsize=(9, 4), layout="constrained")
    data = [v if isinstance(v, list) else [v] for v in values]
    width = max(len(v) for v in data)
    for i in range(width):
        ax.plot([t - t0 for t, v in zip(times, data, strict=True) if len(v) > i],
                [v[i] for v in data if len(v) > i], ".-" if len(values) < 200 else "-", linewidth=0.8,
                markersize=3, label=plot_label(f"{args.field}[{i}]" if width > 1 else args.field))
    draw_limits(ax, validate_measurements(summarise(args.file, procedures.find).measurements,
                                          f"{args.file}: the result metadata"),
                args.field.split(".")[-1].split("[")[0], [x for v in data for x in v])
    ax.set_xlabel("time since the first message (s)")
    ax.set_ylabel(plot_label(args.field))
    ax.set_title(plot_label(f"{args.topic} {args.field}"))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    # the default name sits in the run folder, so a link planted there is never followed; an -o is the user's
    with atomic_output(out, inputs=[args.file], follow_symlink=bool(args.output)) as fh:
        fig.savefig(fh, format=image_format, dpi=110)
    plt.close(fig)
    print_safe(console, f"wrote {out} ({len(values)} points)")
    return 0


def _image_format(out: Path) -> str:
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    from matplotlib.backend_bases import FigureCanvasBase  # deferred, as in cmd_plot

    image_format = out.suffix.lstrip(".").lower() or "png"
    supported = FigureCanvasBase.get_supported_filetypes()
    if image_format not in supported:
        raise ConfigError(f"-o {terminal_safe(out)}: matplotlib cannot write .{terminal_safe(image_format)} files; "
                          f"give a name ending in one of .{', .'.join(sorted(supported))}")
    return image_format


def plot_file_name(topic: str, field: str) -> str:
    """The default plot name, next to the log: topic and field reduced to safe characters (as a run
    folder's serial is), so no --topic or --field can name a file outside the log's folder."""
    return f"{sanitise(topic, 'topic')}_{sanitise(field.replace('.', '_'), 'field')}.png"


def _field(message: dict, path: str):
    """``accel_g`` (a vector), ``accel_g.2``, ``accel_g[2]`` or ``fields.tilt_deg`` of a decoded message."""
    value: Any = message
    for part in path.replace("[", ".").replace("]", "").split("."):
        if isinstance(value, dict) and part in value:
            value = value[part]
        elif isinstance(value, list) and part.isdigit() and int(part) < len(value):
            value = value[int(part)]
        elif isinstance(value, list) and part in AXES and len(value) == len(AXES):  # a vector's x, y or z
            value = value[AXES.index(part)]
        else:
            return None
    if isinstance(value, (int, float)):
        return value
    if isinstance(value, list) and value and all(isinstance(v, (int, float)) for v in value):
        return value
    return None


def numeric_fields(message: Any, prefix: str = "") -> set[str]:
    """The names ``--field`` can plot in one decoded message: numbers and lists of numbers, dotted through
    objects (``fields.tilt_deg``)."""
    if isinstance(message, dict):
        return set().union(*(numeric_fields(v, f"{prefix}{k}.") for k, v in message.items()))
    name = prefix[:-1]
    if isinstance(message, bool) or not name:
        return set()
    if isinstance(message, (int, float)):
        return {name}
    if isinstance(message, list) and message and all(isinstance(v, (int, float)) for v in message):
        return {name}
    return set()


def _no_such_field(path, topic: str, field: str, fields: set[str], messages: int) -> str:
    """The sentence for a --field no message has, naming the fields the topic does have."""
    if not messages:
        return f"{path}: {topic} holds no messages, so there is nothing to plot"
    if not fields:
        return f"{path}: {topic} has no message with a numeric field, so there is nothing to plot"
    return (f"{path}: no {topic} message has a numeric field {field!r}; its fields are {', '.join(sorted(fields))} "
            "(a list's element as name.N, such as accel_g.2)")


def _plottable(value, where: str, field: str) -> float | list[float]:
    """A plotted value as floats; a number no float holds, or not finite, is named (matplotlib would fail on it)."""
    for i, v in enumerate(value if isinstance(value, list) else [value]):
        if not isinstance(v, bool) and not -MAX_NUMBER <= v <= MAX_NUMBER:  # NaN compares false too
            fail(where, (field, i) if isinstance(value, list) else (field,), v, "a finite number")
    return [float(v) for v in value] if isinstance(value, list) else float(value)


def cmd_reanalyze(args, console: Console) -> int:
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    from bench.log.reanalysis import reanalyze

    _refuse_simulation(Path(args.file), "re-analyse")
    _refuse_unfinished_analysis(Path(args.file))
    r = reanalyze(args.file, procedures.find)
    rows = [(row.name, row.unit, format_value(row.logged), format_value(row.recomputed),
             _outcomes(row.logged_outcome, row.recomputed_outcome),
             "identical" if row.identical else Text("DIFFERS", "bold red")) for row in r.rows]
    print_table(console, f"Re-analysis of {args.file} ({r.procedure})",
                ("measurement", "unit", "logged", "recomputed", "outcome", ""), rows)
    same = sum(row.identical for row in r.rows)
    print_safe(console, f"{same} of {len(r.rows)} measurements identical; outcome logged {r.logged_outcome}, "
                        f"recomputed {r.recomputed_outcome}" + (" — THE OUTCOME CHANGED" if r.outcome_changed else ""),
               "bold red" if r.outcome_changed else "bold green")
    return 1 if r.outcome_changed else 0


def _refuse_unfinished_analysis(path: Path) -> None:
    """An ABORTED or ERROR run that stopped before it measured anything: one sentence saying so and why."""
    result = last_message(path, "/result")
    if not isinstance(result, dict) or result.get("outcome") not in ("ABORTED", "ERROR"):
        return  # a finished run, or no result at all (re-analysis says that in its own words)
    if result.get("measurements"):
        return  # stopped after measuring: re-analysis compares what was measured
    why = result.get("aborted") if result.get("outcome") == "ABORTED" else result.get("error")
    because = f" ({terminal_safe(why)})" if isinstance(why, str) and why else ""
    raise LogError(f"{terminal_safe(path)}: this {terminal_safe(result.get('procedure', '?'))} run ended "
                   f"{result['outcome']}{because} before its analysis, so it has no measurements and there is "
                   "nothing to re-analyse; 'bench log info' and 'bench log report' show what it recorded")


def _outcomes(logged: str, recomputed: str) -> str:
    """One outcome when re-analysis agrees, ``logged → recomputed`` when it does not."""
    return logged if logged == recomputed else f"{logged} → {recomputed}"
