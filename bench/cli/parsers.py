"""The ``bench`` command line's parsers: every command, its options and its help.

Built from the procedures' descriptors without importing any procedure's code (a
descriptor names its entries lazily), and from the log schema's topics, so that
``bench --help`` and a refused procedure name answer at once. The conventions
the technician relies on are kept in one place here: the output folder is
``-o``, ``--out`` or ``--output`` for every command that writes one; a metavar
says what to type (SECONDS, FILE, FOLDER); every help page has a description.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bench import __version__
from bench.cli.procedure_options import BenchParser, add_options
from bench.log.foxglove import FRAMEWORK_TWINS
from bench.log.schema import ALL_TOPICS, EARLIER_TOPICS, SIMULATION_TOPICS
from bench.run.descriptor import ProcedureDescriptor

DEFAULT_OUT = Path("runs")  # where run folders go unless --out says otherwise
OUTPUT_FLAGS = ("-o", "--out", "--output")  # one spelling for every command that writes a folder or a file
EXPORT_FORMATS = ("csv", "jsonl")
REPLAY_HELP = "run again, drivers included, on the bus transactions recorded in this run.mcap"


def known_topics(descriptors: list[ProcedureDescriptor] = ()) -> tuple[str, ...]:
    """The topics the log schema defines (a run's, then a simulation's), then the Foxglove twins every log has
    and those of ``descriptors``' procedures (their log specs), for the help of --topic."""
    names = [t.name for t in ALL_TOPICS + EARLIER_TOPICS + SIMULATION_TOPICS] + [twin.topic.name
                                                                                  for twin in FRAMEWORK_TWINS]
    for d in descriptors:
        specs = d.log_specs() if d.log_specs else None
        if specs is not None:
            names += [t.name for t in specs.topics or ()] + [twin.topic.name for twin in specs.foxglove]
    return tuple(dict.fromkeys(names))


class TopicHelp:
    """--topic's help, made only when a help page is printed: the procedures' Foxglove topics come from their log
    specs, whose import (numpy among it) a command that prints no help must not pay. argparse expands a help
    with ``%``, tests it with ``strip``; this answers both."""

    def __init__(self, what: str, descriptors: list[ProcedureDescriptor]):
        self.what, self.descriptors = what, descriptors

    def __str__(self) -> str:
        topics = ", ".join(known_topics(self.descriptors))
        return f"{self.what}: one of {topics} ('bench log info LOG' lists those a log holds)"

    def strip(self) -> str:
        return str(self).strip()

    def __mod__(self, params) -> str:
        return str(self) % params


def build_parser(descriptors: list[ProcedureDescriptor]) -> BenchParser:
    parser = BenchParser(prog="bench", description="adcs-bench: attitude sensor test bench")
    parser.descriptors = descriptors
    parser.add_argument("--version", action="version", version=f"adcs-bench {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.add_parser("procedures", help="list the procedures this bench can run",
                   description="list the procedures this bench can run, one line each")
    _add_run(sub, descriptors)
    _add_emulate(sub)
    parser.log_parser = _add_log(sub, descriptors)
    _add_simulate(sub)
    check = sub.add_parser("check", help="probe every device a station file names and say what answered",
                           description="probe every device a station file names and say what answered where "
                                       "(exit 3 if one did not)")
    check.add_argument("--station", required=True, type=Path, metavar="FILE|NAME",
                       help="station file (TOML), or the name of a packaged one such as 'emulated'")
    return parser


def _add_run(sub, descriptors: list[ProcedureDescriptor]) -> None:
    """``bench run <procedure>``, one subcommand per descriptor with its own flags; and the aliases.

    ``bench run --replay LOG`` needs no procedure name: the log records it (``replay_log``; a name given
    as well must agree with the log).
    """
    run = sub.add_parser("run", help="run a procedure on a unit under test",
                         description="run a procedure on a unit under test; 'bench run PROCEDURE --help' lists "
                                     "its options")
    run.add_argument("--replay", type=Path, metavar="LOG", dest="replay_log",
                     help=REPLAY_HELP + " (the procedure name may be left out: the log records it)")
    names = run.add_subparsers(dest="procedure", metavar="PROCEDURE", help="procedure name (see 'bench procedures')")
    for d in descriptors:
        p = names.add_parser(d.name, help=d.summary, description=d.summary)
        _add_run_options(p)
        add_options(p, d)
        p.set_defaults(runs_procedure=True)
    for d in descriptors:
        if d.alias is not None:
            p = sub.add_parser(d.alias, help=d.summary, description=f"{d.summary}; the same as 'bench run {d.name}'")
            add_options(p, d)
            _add_run_options(p)
            p.set_defaults(runs_procedure=True, procedure=d.name)


def _add_run_options(parser: argparse.ArgumentParser) -> None:
    """The options every procedure's run takes."""
    parser.add_argument("--emulate", action="store_true", help="run on the emulated bench (no hardware)")
    parser.add_argument("--station", type=Path, metavar="FILE|NAME",
                        help="station file (TOML) describing the bench's hardware, or a packaged one's name")
    parser.add_argument("--profile", type=Path, metavar="FILE|NAME",
                        help="emulation profile (TOML), or a packaged one's name such as 'uneven_faces' "
                             "(default: the in-spec default unit)")
    parser.add_argument("--seed", type=int, metavar="N", help="seed for the emulator's noise, for reproducible runs")
    parser.add_argument("--auto", action="store_true", help="emulation only: confirm every prompt automatically")
    parser.add_argument("--serial", metavar="SERIAL", help="unit serial number (default: the profile's; else "
                                                           "asked for)")
    parser.add_argument(*OUTPUT_FLAGS, dest="out", type=Path, default=DEFAULT_OUT, metavar="FOLDER",
                        help="folder for run folders (default ./runs)")
    parser.add_argument("--limits", type=Path, action="append", default=[], metavar="FILE",
                        help="limit override file (TOML, same format as the defaults); may be repeated")
    parser.add_argument("--quiet", action="store_true", help="print only the summary")
    parser.add_argument("--replay", type=Path, metavar="LOG", help=REPLAY_HELP)


def _add_emulate(sub) -> None:
    emulate = sub.add_parser("emulate", help="serve the emulated unit and fixtures on pseudo-terminals",
                             description="serve the emulated unit and fixtures on pseudo-terminals, for a station "
                                         "file to reach as if they were hardware")
    emulate.add_argument("--profile", type=Path, metavar="FILE|NAME",
                         help="emulation profile (TOML) or a packaged one's name (default: the default unit)")
    emulate.add_argument("--serve", action="append", default=[], metavar="ENDPOINT",
                         help="buspirate, slcan, light-panel or chamber; may be repeated")
    emulate.add_argument("--seed", type=int, metavar="N", help="seed for the emulator's noise")
    emulate.add_argument("--station-out", type=Path, metavar="FILE",
                         help="write a station file for these endpoints here")
    emulate.add_argument("--nack-rate", type=float, default=0.0, metavar="FRACTION",
                         help="fault: NACK this fraction of transactions")
    emulate.add_argument("--drop-rate", type=float, default=0.0, metavar="FRACTION",
                         help="fault: drop this fraction of reply bytes")
    emulate.add_argument("--corrupt-rate", type=float, default=0.0, metavar="FRACTION",
                         help="fault: corrupt this fraction of reply bytes")
    emulate.add_argument("--stop-after", type=float, metavar="S", help="fault: the unit stops answering after S s")
    emulate.add_argument("--who-am-i", type=lambda text: int(text, 0), metavar="0xNN",
                         help="fault: the MPU-9250 answers WHO_AM_I with this value")


def _log_command(logs, name: str, summary: str, detail: str = "") -> argparse.ArgumentParser:
    return logs.add_parser(name, help=summary, description=summary + (f"; {detail}" if detail else ""))


def _log_file(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", type=Path, metavar="LOG", help="a run's log: the run.mcap in its run folder")


def _add_log(sub, descriptors: list[ProcedureDescriptor]) -> argparse.ArgumentParser:
    log = sub.add_parser("log", help="review, verify, recover, report or export a run log (MCAP)",
                         description="review, verify, recover, report or export a run log (MCAP); 'bench log "
                                     "COMMAND --help' tells more")
    logs = log.add_subparsers(dest="log_command", metavar="COMMAND")
    p = _log_command(logs, "info", "what the log holds, from its summary",
                     "the run, its topics with their message counts and rates, and its measurements")
    _log_file(p)
    p.add_argument("--json", action="store_true", help="the same as one JSON document")
    p = _log_command(logs, "verify", "CRCs, finished, result consistent with the measurements",
                     "exit 3 and one line per problem if not")
    _log_file(p)
    p = _log_command(logs, "recover", "write a finished MCAP with every complete record of a damaged one")
    _log_file(p)
    p.add_argument(*OUTPUT_FLAGS, dest="output", type=Path, required=True, metavar="FILE",
                   help="the recovered log (never the damaged one)")
    p = _log_command(logs, "report", "regenerate the run's reports from the log alone")
    _log_file(p)
    p.add_argument(*OUTPUT_FLAGS, dest="output", type=Path, metavar="FOLDER", help="folder (default: the log's)")
    _add_export(logs, descriptors)
    _add_plot(logs, descriptors)
    p = _log_command(logs, "reanalyze", "re-run the analysis on the logged samples; exit 1 if the outcome changes",
                     "each measurement logged and recomputed, side by side")
    _log_file(p)
    p = _log_command(logs, "campaign", "one row per run under a folder, pass rate, spread of key results",
                     "every run.mcap under the folder, searched recursively")
    p.add_argument("folder", type=Path, metavar="FOLDER", help="the folder of run folders (such as ./runs)")
    p.add_argument("--json", action="store_true", help="the same as one JSON document")
    return log


def _topic_help(what: str, descriptors: list[ProcedureDescriptor]) -> TopicHelp:
    return TopicHelp(what, descriptors)


def _add_export(logs, descriptors: list[ProcedureDescriptor]) -> None:
    p = _log_command(logs, "export", "one topic as CSV or JSON lines",
                     "to standard output, or to a file with -o; a CSV has a column for every field any message "
                     "of the topic has")
    _log_file(p)
    p.add_argument("--topic", required=True, metavar="TOPIC", help=_topic_help("the topic to export", descriptors))
    p.add_argument("--format", default="csv", metavar="{" + ",".join(EXPORT_FORMATS) + "}",
                   help="csv (the default) or jsonl, one JSON object a line")
    p.add_argument(*OUTPUT_FLAGS, dest="output", type=Path, metavar="FILE", help="file (default: standard output)")


def _add_plot(logs, descriptors: list[ProcedureDescriptor]) -> None:
    p = _log_command(logs, "plot", "a time series of one field, with its measurement limits",
                     "a PNG (or any format matplotlib writes, by the file's extension)")
    _log_file(p)
    p.add_argument("--topic", required=True, metavar="TOPIC", help=_topic_help("the topic to plot", descriptors))
    p.add_argument("--field", required=True, metavar="FIELD", help="e.g. accel_g, accel_g.2, error_deg")
    p.add_argument(*OUTPUT_FLAGS, dest="output", type=Path, metavar="FILE",
                   help="image file (default: a PNG next to the log)")


def _add_simulate(sub) -> None:
    simulate = sub.add_parser("simulate", help="simulation studies of the attitude algorithms (seed section 4)",
                              description="simulation studies of the attitude algorithms (seed section 4), written "
                                          "like a run: folder, log, report")
    simulate.add_argument("study", help="the study to run: attitude")
    simulate.add_argument("--duration", type=float, default=600.0, metavar="S", help="simulated time (s), default 600")
    simulate.add_argument("--sensors", default="tabletsat", metavar="SET",
                          help="sensor set: tabletsat (seed Table 5.1) or tabletsat-no-star-tracker")
    simulate.add_argument("--seed", type=int, default=0, metavar="N", help="seed for the truth and the sensor noise")
    simulate.add_argument("--rate-deg-s", default="1.5,-2,3", metavar="X,Y,Z",
                          help="initial body rate (°/s), default 1.5,-2,3")
    simulate.add_argument("--runs", type=int, default=1, metavar="N",
                          help="Monte Carlo runs (statistics over all; log and plots show the first)")
    simulate.add_argument("--noise-from", type=Path, default=None, metavar="FILE",
                          help="take the gyro's noise (N, K) from the \"noise\" section of this calibration.json "
                               "(bench run noise) instead of the sensor set's")
    simulate.add_argument(*OUTPUT_FLAGS, dest="out", type=Path, default=DEFAULT_OUT, metavar="FOLDER",
                          help="folder for result folders (default ./runs)")
