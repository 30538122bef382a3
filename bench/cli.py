"""The ``bench`` command line.

Exit codes follow the run's outcome: 0 PASS, 1 FAIL, 2 usage or
configuration error, 3 ERROR, 4 ABORTED. Every error a user can cause ends in
one sentence, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rich.console import Console

from bench import __version__
from bench.errors import EXIT_ABORTED, EXIT_ERROR, EXIT_USAGE, BenchError, ConfigError
from bench.operator import AutoOperator, ConsoleOperator, Prompt
from bench.records import Outcome

EXIT_BY_OUTCOME = {Outcome.PASS: 0, Outcome.FAIL: 1, Outcome.ERROR: EXIT_ERROR, Outcome.ABORTED: EXIT_ABORTED}
MISTAKE_KINDS = ("wrong-face", "bump")


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="bench", description="adcs-bench: attitude sensor test bench")
    parser.add_argument("--version", action="version", version=f"adcs-bench {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.add_parser("procedures", help="list the procedures this bench can run")
    run = sub.add_parser("run", help="run a procedure on a unit under test")
    run.add_argument("procedure", help="procedure name (see 'bench procedures')")
    run.add_argument("--emulate", action="store_true", help="run on the emulated bench (no hardware)")
    run.add_argument("--profile", type=Path, help="emulation profile TOML (default: the in-spec default unit)")
    run.add_argument("--seed", type=int, help="seed for the emulator's noise, for reproducible runs")
    run.add_argument("--auto", action="store_true", help="emulation only: confirm every prompt automatically")
    run.add_argument("--serial", help="unit serial number (default: the profile's; else asked for)")
    run.add_argument("--out", type=Path, default=Path("runs"), help="folder for run folders (default ./runs)")
    run.add_argument("--capture-seconds", type=float, default=2.0,
                     help="six-position: capture time per position (s)")
    run.add_argument("--calibrate-faces", action="store_true",
                     help="sun-vector: fit each face's responsivity and write it to calibration.json")
    run.add_argument("--calibration", type=Path,
                     help="sun-vector: use the face responsivities of this calibration.json")
    run.add_argument("--limits", type=Path, action="append", default=[],
                     help="limit override file (TOML, same format as the defaults); may be repeated")
    run.add_argument("--emulate-mistake", action="append", default=[], metavar="KIND=N",
                     help="emulation only: the emulated technician makes a mistake at position N "
                          "(KIND: wrong-face or bump); may be repeated")
    run.add_argument("--quiet", action="store_true", help="print only the summary")
    return parser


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
            return answer.strip()
        operator.say("A serial number is needed to file the run.", "warning")
    raise ConfigError("no serial number was given: pass --serial or type it when asked")


def cmd_procedures(console: Console) -> int:
    from procedures import REGISTRY

    for name, (summary, _) in REGISTRY.items():
        console.print(f"{name:<16} {summary}", markup=False, highlight=False)
    return 0


def cmd_run(args, console: Console) -> int:
    from bench.reports.terminal import print_summary
    from bench.runner import execute
    from bench.session import ProcedureOptions, emulated_setup
    from fixtures import DEFAULT_PROFILE
    from fixtures.profile import load_profile
    from procedures import REGISTRY

    if args.procedure not in REGISTRY:
        raise ConfigError(f"unknown procedure '{args.procedure}': choose one of {', '.join(REGISTRY)} "
                          "(see 'bench procedures')")
    if not args.emulate:
        if args.auto or args.profile or args.emulate_mistake:
            raise ConfigError("--auto, --profile and --emulate-mistake only make sense with --emulate")
        raise ConfigError("this version drives the emulated bench only: add --emulate (real stations, "
                          "configured with --station, are not there yet; see the README)")
    if not 0 < args.capture_seconds <= 600:
        raise ConfigError(f"--capture-seconds must be above 0 and at most 600, not {args.capture_seconds:g}")
    if args.procedure != "sun-vector" and (args.calibrate_faces or args.calibration):
        raise ConfigError("--calibrate-faces and --calibration belong to the sun-vector procedure")
    script = _mistakes(args.emulate_mistake)
    profile = load_profile(args.profile or DEFAULT_PROFILE)
    operator = AutoOperator(None if args.quiet else console) if args.auto else ConsoleOperator(console)
    options = ProcedureOptions(capture_seconds=args.capture_seconds, calibrate_faces=args.calibrate_faces,
                               calibration=args.calibration)
    setup, _ = emulated_setup(args.procedure, profile, args.out, seed=args.seed, operator=operator, script=script,
                           serial=args.serial, options=options, limit_overrides=args.limits, ask_serial=_ask_serial)
    result = execute(setup)
    print_summary(console, result.result, result.run_dir)
    return EXIT_BY_OUTCOME[result.outcome]


def main(argv: list[str] | None = None) -> int:
    parser = _build_parser()
    args = parser.parse_args(argv)
    console = Console(highlight=False)
    err = Console(stderr=True, highlight=False)
    try:
        if args.command == "procedures":
            return cmd_procedures(console)
        if args.command == "run":
            return cmd_run(args, console)
        parser.print_help()
        return EXIT_USAGE
    except BenchError as exc:
        err.print(f"error: {exc}", markup=False, soft_wrap=True)
        return exc.exit_code
    except KeyboardInterrupt:
        err.print("aborted: Ctrl-C pressed before the run started; nothing was recorded", markup=False, soft_wrap=True)
        return EXIT_ABORTED


if __name__ == "__main__":
    sys.exit(main())
