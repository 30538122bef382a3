"""The ``bench`` command line.

Exit codes follow the run's outcome: 0 PASS, 1 FAIL, 2 usage or
configuration error, 3 ERROR, 4 ABORTED. Every error a user can cause ends in
one sentence, never a traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from dataclasses import replace
from pathlib import Path

from rich.console import Console

import procedures
from bench import __version__
from bench.cli.procedure_options import (
    BenchParser,
    add_options,
    changed_flags,
    emulation_only_flags,
    emulation_only_names,
    options_from_args,
)
from bench.errors import EXIT_ABORTED, EXIT_ERROR, EXIT_USAGE, BenchError, ConfigError
from bench.run.operator import AutoOperator, ConsoleOperator, Prompt
from bench.run.records import Outcome
from bench.safe_files import output_error
from bench.signals import cause_of, signals_live
from bench.text_safety import decodable, terminal_safe
from drivers.chip import DeviceIdentityError
from drivers.i2c import I2CError

EXIT_BY_OUTCOME = {Outcome.PASS: 0, Outcome.FAIL: 1, Outcome.ERROR: EXIT_ERROR, Outcome.ABORTED: EXIT_ABORTED}


def _build_parser() -> argparse.ArgumentParser:
    descriptors = procedures.all()
    parser = BenchParser(prog="bench", description="adcs-bench: attitude sensor test bench")
    parser.descriptors = descriptors
    parser.add_argument("--version", action="version", version=f"adcs-bench {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.add_parser("procedures", help="list the procedures this bench can run")
    _add_run(sub, descriptors)
    _add_emulate(sub)
    _add_log(sub)
    _add_simulate(sub)
    check = sub.add_parser("check", help="probe every device a station file names and say what answered")
    check.add_argument("--station", type=Path, required=True, help="station file (TOML)")
    return parser


def _add_run(sub, descriptors) -> None:
    """``bench run <procedure>``, one subcommand per descriptor with its own flags; and the aliases."""
    run = sub.add_parser("run", help="run a procedure on a unit under test")
    names = run.add_subparsers(dest="procedure", metavar="PROCEDURE", required=True,
                               help="procedure name (see 'bench procedures')")
    for d in descriptors:
        p = names.add_parser(d.name, help=d.summary, description=d.summary)
        _add_run_options(p)
        add_options(p, d)
        p.set_defaults(runs_procedure=True)
    for d in descriptors:
        if d.alias is not None:
            p = sub.add_parser(d.alias, help=d.summary, description=f"the same as 'bench run {d.name}'")
            add_options(p, d)
            _add_run_options(p)
            p.set_defaults(runs_procedure=True, procedure=d.name)


def _add_emulate(sub) -> None:
    emulate = sub.add_parser("emulate", help="serve the emulated unit and fixtures on pseudo-terminals")
    emulate.add_argument("--profile", type=Path, help="emulation profile TOML (default: the default unit)")
    emulate.add_argument("--serve", action="append", default=[], metavar="ENDPOINT",
                         help="buspirate, slcan or light-panel; may be repeated")
    emulate.add_argument("--seed", type=int, help="seed for the emulator's noise")
    emulate.add_argument("--station-out", type=Path, help="write a station file for these endpoints here")
    emulate.add_argument("--nack-rate", type=float, default=0.0, help="fault: NACK this fraction of transactions")
    emulate.add_argument("--drop-rate", type=float, default=0.0, help="fault: drop this fraction of reply bytes")
    emulate.add_argument("--corrupt-rate", type=float, default=0.0,
                         help="fault: corrupt this fraction of reply bytes")
    emulate.add_argument("--stop-after", type=float, metavar="S", help="fault: the unit stops answering after S s")
    emulate.add_argument("--who-am-i", type=lambda text: int(text, 0), metavar="0xNN",
                         help="fault: the MPU-9250 answers WHO_AM_I with this value")


def _add_log(sub) -> None:
    log = sub.add_parser("log", help="review, verify, recover, report or export a run log (MCAP)")
    logs = log.add_subparsers(dest="log_command", metavar="LOG_COMMAND")
    p = logs.add_parser("info", help="what the log holds, from its summary")
    p.add_argument("file", type=Path)
    p.add_argument("--json", action="store_true")
    p = logs.add_parser("verify", help="CRCs, finished, result consistent with the measurements")
    p.add_argument("file", type=Path)
    p = logs.add_parser("recover", help="write a finished MCAP with every complete record of a damaged one")
    p.add_argument("file", type=Path)
    p.add_argument("-o", "--output", type=Path, required=True)
    p = logs.add_parser("report", help="regenerate the run's reports from the log alone")
    p.add_argument("file", type=Path)
    p.add_argument("-o", "--output", type=Path, help="folder (default: the log's)")
    p = logs.add_parser("export", help="one topic as CSV or JSON lines")
    p.add_argument("file", type=Path)
    p.add_argument("--topic", required=True)
    p.add_argument("--format", default="csv")
    p.add_argument("-o", "--output", type=Path)
    p = logs.add_parser("plot", help="a time series of one field, with its measurement limits")
    p.add_argument("file", type=Path)
    p.add_argument("--topic", required=True)
    p.add_argument("--field", required=True, help="e.g. accel_g, accel_g.2, error_deg")
    p.add_argument("-o", "--output", type=Path, help="PNG file (default: next to the log)")
    p = logs.add_parser("reanalyze", help="re-run the analysis on the logged samples; exit 1 if the outcome changes")
    p.add_argument("file", type=Path)
    p = logs.add_parser("campaign", help="one row per run under a folder, pass rate, spread of key results")
    p.add_argument("folder", type=Path)
    p.add_argument("--json", action="store_true")


def _add_simulate(sub) -> None:
    simulate = sub.add_parser("simulate", help="simulation studies of the attitude algorithms (seed section 4)")
    simulate.add_argument("study", help="the study to run: attitude")
    simulate.add_argument("--duration", type=float, default=600.0, metavar="S", help="simulated time (s), default 600")
    simulate.add_argument("--sensors", default="tabletsat",
                          help="sensor set: tabletsat (seed Table 5.1) or tabletsat-no-star-tracker")
    simulate.add_argument("--seed", type=int, default=0, help="seed for the truth and the sensor noise")
    simulate.add_argument("--rate-deg-s", default="1.5,-2,3", metavar="X,Y,Z",
                          help="initial body rate (°/s), default 1.5,-2,3")
    simulate.add_argument("--runs", type=int, default=1,
                          help="Monte Carlo runs (statistics over all; log and plots show the first)")
    simulate.add_argument("--out", type=Path, default=Path("runs"), help="folder for result folders (default ./runs)")


def _add_run_options(parser: argparse.ArgumentParser) -> None:
    """The options every procedure's run takes."""
    parser.add_argument("--emulate", action="store_true", help="run on the emulated bench (no hardware)")
    parser.add_argument("--station", type=Path, help="station file (TOML) describing the bench's hardware")
    parser.add_argument("--profile", type=Path, help="emulation profile TOML (default: the in-spec default unit)")
    parser.add_argument("--seed", type=int, help="seed for the emulator's noise, for reproducible runs")
    parser.add_argument("--auto", action="store_true", help="emulation only: confirm every prompt automatically")
    parser.add_argument("--serial", help="unit serial number (default: the profile's; else asked for)")
    parser.add_argument("--out", type=Path, default=Path("runs"), help="folder for run folders (default ./runs)")
    parser.add_argument("--limits", type=Path, action="append", default=[],
                        help="limit override file (TOML, same format as the defaults); may be repeated")
    parser.add_argument("--quiet", action="store_true", help="print only the summary")
    parser.add_argument("--replay", type=Path, metavar="FILE",
                        help="run again, drivers included, on the bus transactions recorded in this run.mcap")


def _ask_serial(operator) -> str:
    """A real station with no --serial: the technician types or scans it (the folder name is sanitised)."""
    for _ in range(3):
        answer = operator.ask(Prompt("serial", "Scan or type the unit's serial number, then press Enter."))
        if answer.strip():
            return decodable(answer.strip())
        operator.say("A serial number is needed to file the run.", "warning")
    raise ConfigError("no serial number was given: pass --serial or type it when asked")


def cmd_procedures(console: Console) -> int:
    for d in procedures.all():
        also = f" (also 'bench {d.alias}')" if d.alias else ""
        console.print(f"{d.name:<16} {d.summary}{also}", markup=False, highlight=False)
    return 0


def cmd_run(args, console: Console) -> int:
    """A run: preparing it may be interrupted (nothing is recorded yet); the runner decides from then on."""
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    from bench.run.runner import execute

    descriptor = procedures.get(args.procedure)
    if args.replay is not None:
        return cmd_replay(args, console, descriptor)
    with signals_live():
        setup, bench = _prepare_run(args, console, descriptor)
    try:
        result = execute(setup)
    finally:
        bench.close()
    return _report_run(console, result)


def _report_run(console: Console, result) -> int:
    """The summary, then the run's exit code (a full disk makes it an ERROR, whatever the measurements)."""
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    from bench.reports.terminal import print_summary

    print_summary(console, result.result, result.run_dir, result.advice)
    err = Console(stderr=True, highlight=False)
    if result.output_error and result.output_error != result.result.get("error"):
        _tell(err, f"error: {result.output_error}")
    if result.late_signal:
        _tell(err, f"note: {result.late_signal} after the verdict; the reports were finished and the verdict "
                   "stands")
    return EXIT_BY_OUTCOME[result.outcome]


def _where(args, descriptor, options):
    """The station file (None: the emulated bench), after checking that the options agree with where the run is."""
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    from bench.config.station import load_station

    station = None
    if args.station:
        station = load_station(args.station, procedures.names(), procedures.station_sections())
    emulated = args.emulate or (station is not None and station.emulated)
    if not emulated and (args.auto or args.profile or emulation_only_flags(descriptor, options)):
        named = ["--auto", "--profile", *emulation_only_names(descriptor)]
        raise ConfigError(f"{', '.join(named[:-1])} and {named[-1]} only make sense with --emulate or an "
                          "emulated station")
    if args.emulate and station is not None and not station.emulated:
        raise ConfigError(f"--emulate and the station file {args.station} (transport "
                          f"{station.bus.transport}) contradict each other: give one of them")
    if station is None and not args.emulate:
        raise ConfigError("say where to run: --emulate for the emulated bench, or --station FILE for a station "
                          "(examples in fixtures/stations/)")
    return station


def _prepare_run(args, console: Console, descriptor):
    """(RunSetup, bench) from the command line, after checking it."""
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    from bench.run.session import emulated_setup, station_limits, station_setup
    from fixtures import DEFAULT_PROFILE
    from fixtures.profile import load_profile

    options = options_from_args(descriptor, args)
    station = _where(args, descriptor, options)
    descriptor.check(options)
    operator = AutoOperator(None if args.quiet else console) if args.auto else ConsoleOperator(console)
    serial = None if args.serial is None else decodable(args.serial)
    common = dict(operator=operator, serial=serial, options=options, limit_overrides=args.limits,
                  ask_serial=_ask_serial, seed=args.seed)
    if station is not None and args.profile is None:
        setup, bench = station_setup(descriptor, station, args.out, **common)
    elif station is not None:  # an emulated station with another profile: the station's name and limits stay
        common["limit_overrides"] = station_limits(station, descriptor.name) + list(args.limits)
        setup, bench = emulated_setup(descriptor, load_profile(args.profile), args.out, station=station.name,
                                      station_settings=station.settings, lab_field_uT=station.lab_field_uT,
                                      **common)
    else:
        setup, bench = emulated_setup(descriptor, load_profile(args.profile or DEFAULT_PROFILE), args.out,
                                      **common)
    return setup, bench


def cmd_replay(args, console: Console, descriptor) -> int:
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    from bench.log.replay import compare_with_recording, replay_setup
    from bench.run.runner import execute

    with signals_live():
        if not args.replay.is_file():  # a mistyped argument, like a missing --limits file: a usage error
            raise ConfigError(f"--replay {args.replay}: no such log file: give the run.mcap of the run to replay")
        if args.emulate or args.station or args.profile:
            raise ConfigError("--replay takes the run from its log: leave out --emulate, --station and --profile")
        given = changed_flags(descriptor, options_from_args(descriptor, args))
        given += [flag for flag, value in (("--seed", args.seed), ("--serial", args.serial)) if value is not None]
        given += ["--auto"] if args.auto else []
        if given:
            raise ConfigError(f"--replay runs the procedure with the options its log recorded: leave out "
                              f"{', '.join(given)}")
        setup, recording = replay_setup(args.replay, descriptor, args.out, None if args.quiet else console)
    result = execute(setup)
    code = _report_run(console, result)
    differences = compare_with_recording(result.result, recording)
    if result.outcome is Outcome.ERROR:
        pass
    elif differences:
        console.print("The replay differs from the recording: " + "; ".join(differences), style="bold red",
                      markup=False, soft_wrap=True)
    else:
        console.print(f"The replay reproduced all {len(result.result['measurements'])} recorded measurements.",
                      style="bold green", markup=False, soft_wrap=True)
    return code


def cmd_emulate(args) -> int:
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    from bench.cli.emulate import check_output_folder, run_emulator
    from fixtures import DEFAULT_PROFILE
    from fixtures.profile import load_profile

    for name in ("nack_rate", "drop_rate", "corrupt_rate"):
        if not 0 <= getattr(args, name) <= 1:
            raise ConfigError(f"--{name.replace('_', '-')} is a fraction from 0 to 1, not {getattr(args, name):g}")
    if args.stop_after is not None and not 0 <= args.stop_after <= 365 * 24 * 3600:
        raise ConfigError(f"--stop-after is a time from 0 s to a year, not {args.stop_after:g}")
    if args.station_out is not None:
        check_output_folder(args.station_out, "--station-out")
    profile = load_profile(args.profile or DEFAULT_PROFILE)
    if args.who_am_i is not None:
        if not 0 <= args.who_am_i <= 255:
            raise ConfigError(f"--who-am-i takes a byte 0x00..0xff, not {args.who_am_i}")
        profile = replace(profile, imu=replace(profile.imu, who_am_i=args.who_am_i))
    return run_emulator(profile, args.serve, args.seed, args.station_out, args.nack_rate, args.drop_rate,
                        args.corrupt_rate, args.stop_after)


def cmd_check(args, console: Console) -> int:
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    from bench.cli.check import check_station, print_check
    from bench.config.station import load_station

    rows = check_station(load_station(args.station, procedures.names(), procedures.station_sections()))
    print_check(console, rows)
    return 0 if all(r.ok for r in rows) else EXIT_ERROR


def _dispatch(args, parser: argparse.ArgumentParser, console: Console) -> int:
    if getattr(args, "runs_procedure", False):
        return cmd_run(args, console)  # it says where a stop signal is taken
    with signals_live():
        if args.command == "procedures":
            return cmd_procedures(console)
        if args.command == "emulate":
            return cmd_emulate(args)
        if args.command == "check":
            return cmd_check(args, console)
        if args.command == "simulate":
            # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
            from bench.cli.simulate import cmd_simulate

            return cmd_simulate(args, console)
        if args.command == "log":
            # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
            from bench.cli import log_commands

            handler = getattr(log_commands, f"cmd_{args.log_command}", None) if args.log_command else None
            if handler is None:
                parser.parse_args(["log", "--help"])
            return handler(args, console)
        parser.print_help()
        return EXIT_USAGE


def _check_common(args) -> None:
    """Values several commands share, checked before anything starts."""
    seed = getattr(args, "seed", None)
    if seed is not None and not 0 <= seed < 2**64:
        raise ConfigError(f"--seed takes a whole number from 0 to 2**64-1, not {seed}")


def _tell(err: Console, text: str) -> None:
    """One sentence on stderr; if the terminal is gone (SIGHUP) there is nobody to tell."""
    try:
        err.print(terminal_safe(text), markup=False, soft_wrap=True)
    except (OSError, ValueError):
        pass


def main(argv: list[str] | None = None) -> int:
    """The command line; the ``bench`` script (:mod:`bench.entry`) calls it with the stop signals blocked."""
    console = Console(highlight=False)
    err = Console(stderr=True, highlight=False)
    args = None
    try:
        parser = _build_parser()
        for problem in procedures.problems():  # a broken plugin is left out, said once, and the rest works
            _tell(err, f"warning: {problem}")
        args = parser.parse_args(argv)
        _check_common(args)
        return _dispatch(args, parser, console)
    except BenchError as exc:
        _tell(err, f"error: {exc}")
        return exc.exit_code
    except (I2CError, DeviceIdentityError) as exc:  # hardware trouble before a run started (opening a port)
        _tell(err, f"error: {exc}")
        return EXIT_ERROR
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM or SIGHUP outside a run's steps
        recorded = "before the run started; nothing was recorded" if getattr(args, "runs_procedure", False) else ""
        _tell(err, f"aborted: {cause_of(exc)} {recorded}".rstrip())
        return EXIT_ABORTED
    except BrokenPipeError:  # the reader went away (`bench log export ... | head`): nobody is left to tell
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except OSError as exc:
        # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
        from bench.run.runner import DISK_ERRNOS  # loaded by then for a run; deferred to keep 'bench log' light

        _tell(err, f"error: {output_error(exc, Path(exc.filename or '?'))}" if exc.errno in DISK_ERRNOS
              else _internal_error(exc))
        return EXIT_ERROR
    except Exception as exc:  # a bug: still one sentence for the technician, never a traceback
        _tell(err, _internal_error(exc))
        return EXIT_ERROR


EXIT_BROKEN_PIPE = 128 + 13  # what a shell reports for a command ended by SIGPIPE, as `head` leaves it


def _silence_stdout() -> None:
    """Point stdout at /dev/null, so that the interpreter's last flush at exit has nowhere to fail."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


def _internal_error(exc: Exception) -> str:
    return (f"internal error: {type(exc).__name__}: {exc} (a bench software bug; please report it with the "
            "command you ran)")
