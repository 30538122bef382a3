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

from rich.console import Console
from rich.table import Table

import procedures
from bench.cli import calibration_commands
from bench.cli.parsers import DEFAULT_OUT, build_parser
from bench.cli.procedure_options import (
    changed_flags,
    emulation_only_flags,
    emulation_only_names,
    options_from_args,
)
from bench.cli.replay_name import not_a_log_file, with_logged_procedure
from bench.errors import EXIT_ABORTED, EXIT_ERROR, EXIT_USAGE, BenchError, ConfigError, OperatorAbort
from bench.run.operator import AutoOperator, ConsoleOperator, Prompt
from bench.run.records import Outcome
from bench.run.terminal_keys import hung_up
from bench.safe_files import output_error, unnamed_or
from bench.signals import cause_of, signals_live
from bench.text_safety import decodable, safe_text, terminal_safe, wrap_words
from drivers.chip import DeviceIdentityError
from drivers.i2c import I2CError

EXIT_BY_OUTCOME = {Outcome.PASS: 0, Outcome.FAIL: 1, Outcome.ERROR: EXIT_ERROR, Outcome.ABORTED: EXIT_ABORTED}


def _build_parser() -> argparse.ArgumentParser:
    parser = build_parser(procedures.all())
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    parser.calibration_parser = calibration_commands.add_parser(commands)
    return parser


def _ask_serial(operator) -> str:
    """A real station with no --serial: the technician types or scans it (the folder name is sanitised)."""
    from bench.log.specs import MAX_NAME  # deferred like the run's other modules (_setup): it loads numpy

    for _ in range(3):
        answer = operator.ask(Prompt("serial", "Scan or type the unit's serial number, then press Enter."))
        serial = decodable(answer.strip())
        if len(serial) > MAX_NAME:
            operator.say(f"A serial number is at most {MAX_NAME} characters; that was {len(serial)}.", "warning")
        elif serial:
            return serial
        else:
            operator.say("A serial number is needed to file the run.", "warning")
    raise ConfigError("no serial number was given: pass --serial or type it when asked")


NAME_COLUMN = 16  # characters of `bench procedures`' name column, as the listing has always aligned it


def cmd_procedures(console: Console) -> int:
    """One line per procedure; a summary longer than the terminal wraps under itself, not to column 0."""
    grid = Table.grid(padding=(0, 1, 0, 0))
    grid.add_column(no_wrap=True, min_width=NAME_COLUMN)
    grid.add_column(overflow="fold")
    for d in procedures.all():
        also = f" (also 'bench {d.alias}')" if d.alias else ""
        grid.add_row(safe_text(d.name), safe_text(f"{d.summary}{also}"))
    console.print(grid)
    return 0


def cmd_run(args, console: Console) -> int:
    """A run: preparing it may be interrupted (nothing is recorded yet); the runner decides from then on."""
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    from bench.run.runner import execute

    descriptor = procedures.get(args.procedure)
    args.replay = args.replay or getattr(args, "replay_log", None)  # `bench run --replay LOG NAME`, or NAME first
    if args.replay is not None:
        return cmd_replay(args, console, descriptor)
    operator = AutoOperator(None if args.quiet else console) if args.auto else ConsoleOperator(console)
    try:
        try:
            with signals_live():
                setup, bench = _prepare_run(args, console, descriptor, operator)
        except (OperatorAbort, KeyboardInterrupt) as exc:  # at the serial prompt: said as a run's abort is
            operator.settle()  # on a line of its own, not after the prompt's '>'
            raise OperatorAbort(f"{exc if isinstance(exc, OperatorAbort) else cause_of(exc)} before the run "
                                "started; nothing was recorded") from None
        try:
            result = execute(setup)
        finally:
            bench.close()
    finally:
        getattr(operator, "close", operator.settle)()  # the terminal gets its echo back, whatever happened
    return _report_run(console, result)


def _report_run(console: Console, result) -> int:
    """The summary, then the run's exit code (a full disk makes it an ERROR, whatever the measurements)."""
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    from bench.reports.terminal import print_summary

    try:
        print_summary(console, result.result, result.run_dir, result.advice)
    except OSError as exc:  # the terminal hung up (SIGHUP ended the run): the reports hold it all
        if not hung_up(exc, console.file):
            raise
        _silence_stdout()  # the interpreter's last flush at exit has nowhere to fail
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
    from bench.config.station import load_station, packaged_names, station_file

    station = None
    if args.station:
        station = load_station(station_file(args.station), procedures.names(), procedures.station_sections())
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
                          f"(or a packaged one by name: {', '.join(packaged_names())})")
    return station


def _prepare_run(args, console: Console, descriptor, operator):
    """(RunSetup, bench) from the command line, after checking it."""
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    from bench.config.station import profile_file
    from bench.run.advice import run_options
    from bench.run.rundir import check_filed_name
    from bench.run.session import emulated_setup, station_limits, station_setup
    from fixtures import DEFAULT_PROFILE
    from fixtures.profile import load_profile

    options = options_from_args(descriptor, args)
    station = _where(args, descriptor, options)
    descriptor.check(options)
    serial = None if args.serial is None else check_filed_name("serial number given with --serial",
                                                                  decodable(args.serial))
    common = dict(operator=operator, serial=serial, options=options, limit_overrides=args.limits,
                  ask_serial=_ask_serial, seed=args.seed)
    profile = load_profile(profile_file(args.profile) if args.profile else DEFAULT_PROFILE)
    if station is not None and args.profile is None:
        setup, bench = station_setup(descriptor, station, args.out, **common)
    elif station is not None:  # an emulated station with another profile: the station's name and limits stay
        common["limit_overrides"] = station_limits(station, descriptor.name) + list(args.limits)
        setup, bench = emulated_setup(descriptor, profile, args.out, station=station.name,
                                      station_settings=station.settings, lab_field_uT=station.lab_field_uT,
                                      **common)
    else:
        setup, bench = emulated_setup(descriptor, profile, args.out, **common)
    setup.where = run_options(emulate=args.emulate, station=args.station, profile=args.profile, serial=serial,
                              out=None if args.out == DEFAULT_OUT else str(args.out),
                              limits=tuple(str(f) for f in args.limits))
    return setup, bench


def cmd_replay(args, console: Console, descriptor) -> int:
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    from bench.log.replay import compare_with_recording, replay_setup
    from bench.run.runner import execute

    with signals_live():
        if not args.replay.is_file():
            raise not_a_log_file(args.replay)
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
    elif not result.result["measurements"]:  # a run stopped before it measured: nothing to reproduce
        console.print("The replay ended where the recording did; the recording holds no measurement to compare.",
                      markup=False, soft_wrap=True)
    else:
        console.print(f"The replay reproduced all {len(result.result['measurements'])} recorded measurements.",
                      style="bold green", markup=False, soft_wrap=True)
    return code


def cmd_emulate(args) -> int:
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    from bench.cli.emulate import check_output_folder, run_emulator
    from bench.config.station import profile_file
    from fixtures import DEFAULT_PROFILE
    from fixtures.profile import load_profile

    for name in ("nack_rate", "drop_rate", "corrupt_rate"):
        if not 0 <= getattr(args, name) <= 1:
            raise ConfigError(f"--{name.replace('_', '-')} is a fraction from 0 to 1, not {getattr(args, name):g}")
    if args.stop_after is not None and not 0 <= args.stop_after <= 365 * 24 * 3600:
        raise ConfigError(f"--stop-after is a time from 0 s to a year, not {args.stop_after:g}")
    if args.station_out is not None:
        check_output_folder(args.station_out, "--station-out")
    profile = load_profile(profile_file(args.profile) if args.profile else DEFAULT_PROFILE)
    if args.who_am_i is not None:
        if not 0 <= args.who_am_i <= 255:
            raise ConfigError(f"--who-am-i takes a byte 0x00..0xff, not {args.who_am_i}")
        profile = replace(profile, imu=replace(profile.imu, who_am_i=args.who_am_i))
    return run_emulator(profile, args.serve, args.seed, args.station_out, args.nack_rate, args.drop_rate,
                        args.corrupt_rate, args.stop_after)


def cmd_check(args, console: Console) -> int:
    # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
    from bench.cli.check import check_station, print_check
    from bench.config.station import load_station, station_file

    rows = check_station(load_station(station_file(args.station), procedures.names(), procedures.station_sections()))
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
        if args.command == "run":  # `bench run` with neither a procedure nor --replay
            parser.refuse("bench run", "the following arguments are required: PROCEDURE")
        if args.command == "check":
            return cmd_check(args, console)
        if args.command == "simulate":
            # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
            from bench.cli.simulate import cmd_simulate

            return cmd_simulate(args, console)
        if args.command == "calibration":
            return calibration_commands.cmd_calibration(args, console, parser.calibration_parser)
        if args.command == "log":
            # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
            from bench.cli import log_commands

            handler = getattr(log_commands, f"cmd_{args.log_command}", None) if args.log_command else None
            if handler is None:  # `bench log` alone: its usage, as `bench` alone gives the top one
                parser.log_parser.print_help()
                return EXIT_USAGE
            return handler(args, console)
        parser.print_help()
        return EXIT_USAGE


def _check_common(args) -> None:
    """Values several commands share, checked before anything starts."""
    seed = getattr(args, "seed", None)
    if seed is not None and not 0 <= seed < 2**64:
        raise ConfigError(f"--seed takes a whole number from 0 to 2**64-1, not {seed}")


def _sentence(text: str) -> str:
    """``text`` ended with a full stop, as the verdict line inside a run is written."""
    return text.strip().rstrip(".") + "."


def _tell(err: Console, text: str) -> None:
    """One sentence on stderr, wrapped at words on a terminal (one line into a pipe or a file, for scripts); if
    the terminal is gone (SIGHUP) there is nobody to tell."""
    shown = terminal_safe(text)
    try:
        err.print(wrap_words(shown, err.width) if err.is_terminal else shown, markup=False, soft_wrap=True)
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
        args = parser.parse_args(with_logged_procedure(sys.argv[1:] if argv is None else list(argv),
                                                       procedures.names()))
        _check_common(args)
        return _dispatch(args, parser, console)
    except OperatorAbort as exc:  # labelled as inside a run: "ABORTED: Ctrl-C pressed …"
        _tell(err, f"ABORTED: {_sentence(str(exc))}")
        return exc.exit_code
    except BenchError as exc:
        _tell(err, f"error: {exc}")
        return exc.exit_code
    except (I2CError, DeviceIdentityError) as exc:  # hardware trouble before a run started (opening a port)
        _tell(err, f"error: {exc}")
        return EXIT_ERROR
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM or SIGHUP outside a run's steps
        if getattr(args, "runs_procedure", False):  # labelled as inside a run
            _tell(err, f"ABORTED: {_sentence(f'{cause_of(exc)} before the run started; nothing was recorded')}")
        else:
            _tell(err, f"aborted: {cause_of(exc)}")
        return EXIT_ABORTED
    except BrokenPipeError:  # the reader went away (`bench log export ... | head`): nobody is left to tell
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except OSError as exc:
        # deferred: each command loads only what it runs (a run's numerics and drivers cost ~0.35 s)
        from bench.run.runner import DISK_ERRNOS  # loaded by then for a run; deferred to keep 'bench log' light

        _tell(err, f"error: {output_error(exc, unnamed_or(exc))}" if exc.errno in DISK_ERRNOS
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
