"""The ``bench`` command line.

Exit codes follow the run's outcome: 0 PASS, 1 FAIL, 2 usage or
configuration error, 3 ERROR, 4 ABORTED. Every error a user can cause ends in
one sentence, never a traceback.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from rich.console import Console

from bench import __version__
from bench.errors import EXIT_ABORTED, EXIT_ERROR, EXIT_USAGE, BenchError, ConfigError
from bench.run.operator import AutoOperator, ConsoleOperator, Prompt
from bench.run.records import Outcome
from bench.safe_files import output_error
from bench.signals import cause_of, signals_live
from bench.text_safety import decodable, terminal_safe
from drivers.chip import DeviceIdentityError
from drivers.i2c import I2CError

EXIT_BY_OUTCOME = {Outcome.PASS: 0, Outcome.FAIL: 1, Outcome.ERROR: EXIT_ERROR, Outcome.ABORTED: EXIT_ABORTED}
MIN_CAPTURE_S = 0.01
MISTAKE_KINDS = ("wrong-face", "bump")


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="bench", description="adcs-bench: attitude sensor test bench")
    parser.add_argument("--version", action="version", version=f"adcs-bench {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.add_parser("procedures", help="list the procedures this bench can run")
    run = sub.add_parser("run", help="run a procedure on a unit under test")
    run.add_argument("procedure", help="procedure name (see 'bench procedures')")
    _add_run_options(run)
    run.add_argument("--capture-seconds", type=float, default=2.0,
                     help="six-position: capture time per position (s)")
    run.add_argument("--calibrate-faces", action="store_true",
                     help="sun-vector: fit each face's responsivity and write it to calibration.json")
    run.add_argument("--calibration", type=Path, action="append", default=[],
                     help="sun-vector, attitude-check: use the face responsivities (\"faces\") and the magnetometer's "
                          "hard iron (\"magnetometer\") of this calibration.json; may be repeated")
    run.add_argument("--calibrate-magnetometer", action="store_true",
                     help="attitude-check: fit the AK8963's hard iron to the poses' fields (a sphere fit) and write "
                          "it to calibration.json for the next run")
    run.add_argument("--replay", type=Path, metavar="FILE",
                     help="run again, drivers included, on the bus transactions recorded in this run.mcap")
    record = sub.add_parser("record", help="stream IMU, magnetometer and light sensors into an MCAP log")
    record.add_argument("--duration", type=float, required=True, metavar="S", help="how long to record (s)")
    record.add_argument("--rate", type=float, default=1000.0, metavar="HZ", help="IMU output rate (4..1000 Hz)")
    _add_run_options(record)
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
    check = sub.add_parser("check", help="probe every device a station file names and say what answered")
    check.add_argument("--station", type=Path, required=True, help="station file (TOML)")
    return parser


def _add_run_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--emulate", action="store_true", help="run on the emulated bench (no hardware)")
    parser.add_argument("--station", type=Path, help="station file (TOML) describing the bench's hardware")
    parser.add_argument("--profile", type=Path, help="emulation profile TOML (default: the in-spec default unit)")
    parser.add_argument("--seed", type=int, help="seed for the emulator's noise, for reproducible runs")
    parser.add_argument("--auto", action="store_true", help="emulation only: confirm every prompt automatically")
    parser.add_argument("--serial", help="unit serial number (default: the profile's; else asked for)")
    parser.add_argument("--out", type=Path, default=Path("runs"), help="folder for run folders (default ./runs)")
    parser.add_argument("--limits", type=Path, action="append", default=[],
                        help="limit override file (TOML, same format as the defaults); may be repeated")
    parser.add_argument("--emulate-mistake", action="append", default=[], metavar="KIND=N",
                        help="emulation only: the emulated technician makes a mistake at position N "
                             "(KIND: wrong-face or bump); may be repeated")
    parser.add_argument("--quiet", action="store_true", help="print only the summary")


def _mistakes(values: list[str]):
    from bench.analysis.six_position import POSITIONS
    from fixtures.six_position_jig import OperatorScript

    script = OperatorScript()
    for value in values:
        kind, _, number = value.partition("=")
        if kind not in MISTAKE_KINDS or not number.isdigit() or not 1 <= int(number) <= len(POSITIONS):
            raise ConfigError(f"--emulate-mistake '{value}' is not KIND=N with KIND one of "
                              f"{', '.join(MISTAKE_KINDS)} and N a position number 1..{len(POSITIONS)}")
        key = POSITIONS[int(number) - 1].key
        (script.wrong_face_first if kind == "wrong-face" else script.bump_during_capture).add(key)
    return script


def _ask_serial(operator) -> str:
    """A real station with no --serial: the technician types or scans it (the folder name is sanitised)."""
    for _ in range(3):
        answer = operator.ask(Prompt("serial", "Scan or type the unit's serial number, then press Enter."))
        if answer.strip():
            return decodable(answer.strip())
        operator.say("A serial number is needed to file the run.", "warning")
    raise ConfigError("no serial number was given: pass --serial or type it when asked")


def cmd_procedures(console: Console) -> int:
    from procedures import REGISTRY

    for name, (summary, _) in REGISTRY.items():
        console.print(f"{name:<16} {summary}", markup=False, highlight=False)
    return 0


def cmd_run(args, console: Console) -> int:
    """A run: preparing it may be interrupted (nothing is recorded yet); the runner decides from then on."""
    from bench.run.runner import execute
    from procedures import REGISTRY

    if args.procedure not in REGISTRY:
        raise ConfigError(f"unknown procedure '{args.procedure}': choose one of {', '.join(REGISTRY)} "
                          "(see 'bench procedures')")
    if getattr(args, "replay", None) is not None:
        return cmd_replay(args, console)
    with signals_live():
        setup, bench = _prepare_run(args, console)
    try:
        result = execute(setup)
    finally:
        close = getattr(bench, "close", None)
        if close is not None:
            close()
    return _report_run(console, result)


def _report_run(console: Console, result) -> int:
    """The summary, then the run's exit code (a full disk makes it an ERROR, whatever the measurements)."""
    from bench.reports.terminal import print_summary

    print_summary(console, result.result, result.run_dir)
    err = Console(stderr=True, highlight=False)
    if result.output_error and result.output_error != result.result.get("error"):
        _tell(err, f"error: {result.output_error}")
    if result.late_signal:
        _tell(err, f"note: {result.late_signal} after the verdict; the reports were finished and the verdict "
                   "stands")
    return EXIT_BY_OUTCOME[result.outcome]


def _prepare_run(args, console: Console):
    """(RunSetup, bench) from the command line, after checking it."""
    from bench.config.station import load_station
    from bench.run.session import ProcedureOptions, emulated_setup, station_limits, station_setup
    from fixtures import DEFAULT_PROFILE
    from fixtures.profile import load_profile

    station = load_station(args.station) if args.station else None
    emulated = args.emulate or (station is not None and station.emulated)
    if not emulated and (args.auto or args.profile or args.emulate_mistake):
        raise ConfigError("--auto, --profile and --emulate-mistake only make sense with --emulate or an "
                          "emulated station")
    if args.emulate and station is not None and not station.emulated:
        raise ConfigError(f"--emulate and the station file {args.station} (transport "
                          f"{station.bus.transport}) contradict each other: give one of them")
    if station is None and not args.emulate:
        raise ConfigError("say where to run: --emulate for the emulated bench, or --station FILE for a station "
                          "(examples in fixtures/stations/)")
    if not MIN_CAPTURE_S <= args.capture_seconds <= 600:  # ten samples at the IMU's 1 kHz, at the least
        raise ConfigError(f"--capture-seconds must be from {MIN_CAPTURE_S:g} to 600 s, not {args.capture_seconds:g}")
    if args.procedure != "sun-vector" and args.calibrate_faces:
        raise ConfigError("--calibrate-faces belongs to the sun-vector procedure")
    if args.procedure != "attitude-check" and args.calibrate_magnetometer:
        raise ConfigError("--calibrate-magnetometer belongs to the attitude-check procedure")
    if args.procedure not in ("sun-vector", "attitude-check") and args.calibration:
        raise ConfigError("--calibration belongs to the sun-vector and attitude-check procedures")
    if args.emulate_mistake and args.procedure != "six-position":
        raise ConfigError("--emulate-mistake belongs to the six-position procedure (on the attitude check, type "
                          "'pose NAME' at a prompt to set the emulated unit in another pose)")
    script = _mistakes(args.emulate_mistake)
    operator = AutoOperator(None if args.quiet else console) if args.auto else ConsoleOperator(console)
    options = ProcedureOptions(capture_seconds=args.capture_seconds, calibrate_faces=args.calibrate_faces,
                               calibration=tuple(args.calibration),
                               calibrate_magnetometer=getattr(args, "calibrate_magnetometer", False),
                               duration_s=getattr(args, "duration", 10.0),
                               rate_hz=getattr(args, "rate", 1000.0))
    serial = None if args.serial is None else decodable(args.serial)
    common = dict(operator=operator, serial=serial, options=options, limit_overrides=args.limits,
                  ask_serial=_ask_serial, seed=args.seed, script=script)
    if station is not None and args.profile is None:
        setup, bench = station_setup(args.procedure, station, args.out, **common)
    elif station is not None:  # an emulated station with another profile: the station's name and limits stay
        common["limit_overrides"] = station_limits(station, args.procedure) + list(args.limits)
        setup, bench = emulated_setup(args.procedure, load_profile(args.profile), args.out, station=station.name,
                                      attitude_setup=station.attitude, **common)
    else:
        setup, bench = emulated_setup(args.procedure, load_profile(args.profile or DEFAULT_PROFILE), args.out,
                                      **common)
    return setup, bench


def cmd_replay(args, console: Console) -> int:
    from bench.log.replay import compare_with_recording, replay_setup
    from bench.run.runner import execute

    with signals_live():
        if args.emulate or args.station or args.profile:
            raise ConfigError("--replay takes the run from its log: leave out --emulate, --station and --profile")
        setup, recording = replay_setup(args.replay, args.procedure, args.out, None if args.quiet else console)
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
    from bench.cli.check import check_station, print_check
    from bench.config.station import load_station

    rows = check_station(load_station(args.station))
    print_check(console, rows)
    return 0 if all(r.ok for r in rows) else EXIT_ERROR


def _dispatch(args, parser: argparse.ArgumentParser, console: Console) -> int:
    if args.command in ("run", "record"):
        return _run_or_record(args, console)  # it says where a stop signal is taken
    with signals_live():
        if args.command == "procedures":
            return cmd_procedures(console)
        if args.command == "emulate":
            return cmd_emulate(args)
        if args.command == "check":
            return cmd_check(args, console)
        if args.command == "simulate":
            from bench.cli.simulate import cmd_simulate

            return cmd_simulate(args, console)
        if args.command == "log":
            from bench.cli import log_commands

            handler = getattr(log_commands, f"cmd_{args.log_command}", None) if args.log_command else None
            if handler is None:
                parser.parse_args(["log", "--help"])
            return handler(args, console)
        parser.print_help()
        return EXIT_USAGE


def _run_or_record(args, console: Console) -> int:
    if args.command == "record":
        if not 0 < args.duration <= 24 * 3600:
            raise ConfigError(f"--duration must be above 0 s and at most a day, not {args.duration:g}")
        if not 4 <= args.rate <= 1000:
            raise ConfigError(f"--rate must be between 4 and 1000 Hz, not {args.rate:g}")
        args.procedure, args.capture_seconds, args.calibrate_faces, args.calibration = "record", 2.0, False, []
        args.calibrate_magnetometer = False
    return cmd_run(args, console)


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
    parser = _build_parser()
    args = parser.parse_args(argv)
    console = Console(highlight=False)
    err = Console(stderr=True, highlight=False)
    try:
        _check_common(args)
        return _dispatch(args, parser, console)
    except BenchError as exc:
        _tell(err, f"error: {exc}")
        return exc.exit_code
    except (I2CError, DeviceIdentityError) as exc:  # hardware trouble before a run started (opening a port)
        _tell(err, f"error: {exc}")
        return EXIT_ERROR
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM or SIGHUP outside a run's steps
        recorded = "before the run started; nothing was recorded" if args.command in ("run", "record") else ""
        _tell(err, f"aborted: {cause_of(exc)} {recorded}".rstrip())
        return EXIT_ABORTED
    except OSError as exc:
        from bench.run.runner import DISK_ERRNOS  # loaded by then for a run; deferred to keep 'bench log' light

        _tell(err, f"error: {output_error(exc, Path(exc.filename or '?'))}" if exc.errno in DISK_ERRNOS
              else _internal_error(exc))
        return EXIT_ERROR
    except Exception as exc:  # a bug: still one sentence for the technician, never a traceback
        _tell(err, _internal_error(exc))
        return EXIT_ERROR


def _internal_error(exc: Exception) -> str:
    return (f"internal error: {type(exc).__name__}: {exc} (a bench software bug; please report it with the "
            "command you ran)")
