"""Runs a procedure's steps, turns whatever happens into a record, and leaves the run's files.

However the run ends (pass, fail, hardware fault, the technician stopping
it, Ctrl-C, a bug) the log is finished properly, result.json is written from
the record, and the outcome comes from :func:`bench.run.records.decide_outcome`.

Signals (Ctrl-C, SIGTERM, SIGHUP; see :mod:`bench.signals`): a step can be
interrupted, and then the run ends ABORTED with the cause; everything else the
runner does (opening the folder and the log, ending a step, cleaning up,
finishing the log, writing the reports) holds a signal until it is done. One
that comes after the last step ended is only noted: the verdict exists, the
reports are finished and the verdict stands.

A full disk (or an I/O error) is an ERROR named as such: the log stops where
the disk did (``bench log recover`` salvages it), no output is left half
written, and a result.json that would contradict the exit code is withdrawn.
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import platform
import traceback
from contextlib import suppress
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from bench import __version__
from bench.config.limits import apply_limits
from bench.errors import BenchError, OperatorAbort
from bench.log.runlog import RunLog
from bench.log.schema import RESULT
from bench.log.specs import run_channels
from bench.log.writer_process import WriterBug, usable_cores
from bench.reports import write_reports
from bench.reports.result import build_result
from bench.run.advice import Advice, RunPlace
from bench.run.clock import iso_time
from bench.run.context import RunContext
from bench.run.descriptor import ProcedureDescriptor
from bench.run.procedure import Procedure, StepSkipped, declared_measurements
from bench.run.recording_bus import RecordingBus
from bench.run.records import Outcome, RunRecord, StepRecord, decide_outcome
from bench.run.retrying_bus import RetryingBus
from bench.run.rundir import check_filed_name, make_run_dir
from bench.run.unit_file import own_sections, replacement_warnings, unit_calibration, written_sentence
from bench.safe_files import OutputError, output_error, unnamed_or, write_text_atomic
from bench.signals import cause_of, signals_blocked, signals_live, take_pending
from drivers.chip import DeviceIdentityError
from drivers.i2c import I2CError, LinkFaultError, max_read_bytes
from drivers.watlow_f4 import ChamberError

DISK_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS, errno.EIO})


@dataclass
class RunSetup:
    procedure: Procedure
    descriptor: ProcedureDescriptor  # the procedure's default limits and report section
    out_root: Path
    serial: str
    station: str
    clock: Any
    operator: Any
    bus: Any  # the station's I2C transport; wrapped in a RecordingBus here
    bus_name: str
    fixture: Any
    emulated: bool
    metadata: dict[str, str] = field(default_factory=dict)
    limit_overrides: list[Path] = field(default_factory=list)
    where: str = ""  # how the command line named the bench ("--emulate", "--station FILE"); "" gives no advice
    carried_calibration: dict[str, Any] = field(default_factory=dict)  # the --calibration files' sections

    def __post_init__(self) -> None:  # whatever gave them (a flag, a prompt, a profile, a station file)
        check_filed_name("serial number", self.serial)
        check_filed_name("station name", self.station)


@dataclass
class RunResult:
    record: RunRecord
    outcome: Outcome
    run_dir: Path
    result: dict[str, Any]
    output_error: str | None = None  # the run's files could not all be written (the outcome is then ERROR)
    late_signal: str | None = None  # a stop signal that came after the verdict existed (the verdict stands)
    advice: Advice | None = None  # the cause and the next command, for the terminal (see bench.run.advice)


def describe_failure(exc: BaseException, step: str) -> str:
    """One sentence for the technician naming what failed and what to do."""
    if isinstance(exc, BenchError):
        return str(exc)
    if isinstance(exc, (DeviceIdentityError, LinkFaultError, ChamberError)):  # their sentence names the device
        return str(exc)
    if _disk_error(exc):
        return str(output_error(exc, unnamed_or(exc)))
    if isinstance(exc, I2CError):
        where = f" at address 0x{exc.address:02x}" if exc.address is not None else ""
        return (f"I2C communication failed{where} during '{step}' ({exc}): check the unit's power and "
                "wiring, then run again")
    return (f"internal error during '{step}' ({type(exc).__name__}: {exc}): this is a bench software bug, "
            "please report it with the run folder")


def _disk_error(exc: BaseException) -> bool:
    """A full, read-only or failing disk: named as such, and no traceback.txt (it is not a bug)."""
    return isinstance(exc, OSError) and exc.errno in DISK_ERRNOS


def sha256_of(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def execute(setup: RunSetup) -> RunResult:
    """Run ``setup``'s procedure and leave its folder; stop signals are taken only inside the steps."""
    with signals_blocked():
        return _execute(setup)


def _execute(setup: RunSetup) -> RunResult:
    procedure = setup.procedure
    steps = procedure.steps()
    specs = apply_limits(declared_measurements(procedure), setup.descriptor.default_limits, setup.limit_overrides)
    clock = setup.clock
    started = clock.now()
    run_dir = make_run_dir(setup.out_root, started, procedure.name, setup.serial)
    metadata = {
        "procedure": procedure.name, "serial": setup.serial, "station": setup.station,
        "software_version": __version__, "start_time": iso_time(started), "start_time_unix": repr(started),
        "emulated": str(setup.emulated).lower(), "python": platform.python_version(),
        "max_read_bytes": str(max_read_bytes(setup.bus)), **setup.metadata,
    }
    log = RunLog(run_dir / "run.mcap", clock, metadata, **run_channels(setup.descriptor),
                 separate_process=bool(getattr(procedure, "separate_log_writer", False)) and usable_cores() >= 2)
    record = RunRecord(procedure.name, setup.serial, setup.station, __version__, started, procedure.title)
    record.steps = [StepRecord(s.name, s.title) for s in steps]
    recording = RecordingBus(setup.bus, log, clock, setup.bus_name)
    ctx = RunContext(clock=clock, operator=setup.operator, log=log, bus=recording, fixture=setup.fixture,
                     record=record, specs=specs, run_dir=run_dir, emulated=setup.emulated)

    def on_retry(address: int, attempt: int, exc: Exception) -> None:
        ctx.event("i2c_retry", f"retry {attempt} of a transaction with 0x{address:02x} after: {exc}",
                  show=False, address=address, attempt=attempt, error=str(exc))

    ctx.bus = RetryingBus(recording, clock, on_retry)
    if log.writer_fallback:
        ctx.event("log_writer_inline", f"{log.writer_fallback}: the log is written by the run's own process",
                  level="warning", show=False)
    try:
        _run_steps(ctx, steps, record, run_dir)
    finally:
        _settle(setup.operator)
        _cleanup(procedure, ctx)
    finished = _finish(ctx, log, record, run_dir, setup.descriptor, setup.carried_calibration)
    finished.advice = _with_calibration_written(_advice(procedure, finished, setup.where), finished,
                                                setup.carried_calibration, setup.where)
    return finished


def _with_calibration_written(advice: Advice | None, finished: RunResult, carried: dict[str, Any],
                              where: str) -> Advice | None:
    """The advice with the line that says what calibration the run wrote, when its procedure says none."""
    own = own_sections(finished.record.calibration, carried)
    if not where or finished.output_error or not own or (advice is not None and advice.calibration) or \
            not (finished.run_dir / "calibration.json").is_file():
        return advice
    return replace(advice or Advice(), calibration=written_sentence(own, carried, finished.run_dir))


def _settle(operator) -> None:
    """End a status line or an unanswered prompt (Ctrl-C, standard input closed) before the verdict is printed."""
    settle = getattr(operator, "settle", None)
    if settle is not None:
        with suppress(OSError, ValueError):  # the terminal may be gone (SIGHUP): nothing to end
            settle()


def _advice(procedure: Procedure, finished: RunResult, where: str) -> Advice | None:
    """The procedure's advice for the end of the run; none when it has none to give, or fails to (a bug in
    advice must not cost a finished run its verdict: the reports are written and the exit code stands)."""
    advise = getattr(procedure, "advice", None)
    if advise is None or not where or finished.output_error:
        return None
    try:
        return advise(finished.result, RunPlace(where, finished.run_dir))
    except Exception:  # see above: the run is finished; only the hint is lost
        return None


def _cleanup(procedure: Procedure, ctx: RunContext) -> None:
    cleanup = getattr(procedure, "cleanup", None)
    if cleanup is None:
        return
    try:
        cleanup(ctx)
    except Exception as exc:  # the unit may be gone; the record already says why
        with suppress(OutputError):  # the disk may be gone too; the log's failure says so
            ctx.event("cleanup_failed", f"cleanup after the run failed: {exc}", level="warning", show=False)


def _finish(ctx: RunContext, log: RunLog, record: RunRecord, run_dir: Path, descriptor: ProcedureDescriptor,
            carried: dict[str, Any]) -> RunResult:
    """The verdict, into the log and the reports; a full disk on the way makes it an ERROR that says so. A run
    that calibrated logs its sections stamped with their provenance and the carried ones beside them."""
    record.ended = ctx.clock.now()
    if record.calibration is not None:
        for sentence in replacement_warnings(own_sections(record.calibration, carried), carried):
            with suppress(OutputError):  # the log's failure, kept in log.failure
                ctx.event("calibration_replaced", sentence, level="warning")
        record.calibration = unit_calibration(record.calibration, carried, record.procedure, run_dir, record.ended)
    result = build_result(record, decide_outcome(record))
    try:
        log.write(RESULT, result)
        log.close(result_metadata(result))
    except OutputError:  # the log's failure, kept in log.failure
        pass
    except WriterBug:  # a bug met by the log's writer process at the close: the log keeps what came before it
        _write_traceback(run_dir)
    if log.failure is not None:
        record.error = str(log.failure)
        result = build_result(record, decide_outcome(record))
    elif log.bug is not None and not record.error:
        record.error = (f"{log.bug}: a bench software bug (traceback.txt has its traceback; the log holds what "
                        "came before it)")
        result = build_result(record, decide_outcome(record))
    outcome = Outcome(result["outcome"])
    result["log"] = {"file": log.path.name, "sha256": sha256_of(log.path)}
    problem = _write_outputs(run_dir, result, log, descriptor)
    if problem is not None:
        outcome = Outcome.ERROR
    return RunResult(record, outcome, run_dir, result, output_error=problem, late_signal=take_pending())


def _write_outputs(run_dir: Path, result: dict[str, Any], log: RunLog, descriptor: ProcedureDescriptor) -> str | None:
    """Write the reports; on failure, one sentence, and no result.json left that contradicts the exit code.

    The log's own failure, when there was one, is the sentence (it came first and says what to do).
    """
    before = set(os.listdir(run_dir))
    try:
        write_reports(run_dir, result, section=descriptor.section)
    except OutputError as exc:
        problem = str(exc)
    except OSError as exc:  # a writer that is not atomic: what it began in the folder may be truncated
        for name in set(os.listdir(run_dir)) - before:
            (run_dir / name).unlink(missing_ok=True)
        problem = str(output_error(exc, run_dir / (Path(exc.filename).name if exc.filename else "the reports"),
                                   f"remake the reports with 'bench log report {log.path}'"))
    else:
        return None
    if result["outcome"] != Outcome.ERROR.value:
        (run_dir / "result.json").unlink(missing_ok=True)
    return str(log.failure) if log.failure is not None else problem


def _run_steps(ctx: RunContext, steps, record: RunRecord, run_dir: Path) -> None:
    try:
        for step, step_record in zip(steps, record.steps, strict=True):
            if not _run_step(ctx, step, step_record, record, run_dir):
                return
    except OutputError as exc:  # the log could not write an event between the steps: the disk
        record.error = record.error or str(exc)


def _run_step(ctx: RunContext, step, step_record: StepRecord, record: RunRecord, run_dir: Path) -> bool:
    """Run one step (the only place a stop signal is taken); False when the run must end here."""
    ctx.current_step = step.name
    ctx.allowed = {m.name for m in step.measurements}
    step_record.started = ctx.clock.now()
    ctx.event("step_started", step.title, show=False)
    first_measurement = len(record.measurements)
    try:
        with signals_live():
            step.run(ctx)
    except (OperatorAbort, KeyboardInterrupt) as exc:
        reason = str(exc) if isinstance(exc, OperatorAbort) else cause_of(exc)
        record.aborted = reason
        _end_step(ctx, step_record, Outcome.ABORTED, f"aborted: {reason}")
        return False
    except StepSkipped as exc:  # at the technician's choice: the run goes on without this step's measurements
        _end_step(ctx, step_record, Outcome.SKIPPED, str(exc))
        return True
    except Exception as exc:
        message = describe_failure(exc, step.title)
        if not isinstance(exc, (BenchError, I2CError, DeviceIdentityError, ChamberError)) and not _disk_error(exc):
            _write_traceback(run_dir)
        record.error = message
        _end_step(ctx, step_record, Outcome.ERROR, message)
        return False
    taken = record.measurements[first_measurement:]
    missing = ctx.allowed - {m.name for m in taken}
    if missing:
        record.error = f"step '{step.title}' did not record {', '.join(sorted(missing))}: a bench software bug"
        _end_step(ctx, step_record, Outcome.ERROR, record.error)
        return False
    failed = [m.name for m in taken if m.outcome is not Outcome.PASS]
    _end_step(ctx, step_record, Outcome.FAIL if failed else Outcome.PASS,
              f"outside limits: {', '.join(failed)}" if failed else "")
    return True


def _write_traceback(run_dir: Path) -> None:
    """traceback.txt for a bug, whole or not at all (a disk too full for it is no reason to stop)."""
    with suppress(OutputError, OSError):
        write_text_atomic(run_dir / "traceback.txt", traceback.format_exc())


def _end_step(ctx: RunContext, step_record: StepRecord, outcome: Outcome, message: str) -> None:
    step_record.outcome = outcome
    step_record.ended = ctx.clock.now()
    step_record.message = message
    level = {"ERROR": "error", "ABORTED": "warning", "SKIPPED": "warning"}.get(outcome.value, "info")
    ctx.event("step_ended", message or outcome.value, level=level, show=False, outcome=outcome.value)


def result_metadata(result: dict[str, Any]) -> dict[str, str]:
    """The MCAP ``result`` metadata: enough for ``bench log info`` and campaigns without reading messages."""
    return {"outcome": result["outcome"], "end_time": str(result["ended"]), "procedure": result["procedure"],
            "serial": str(result["dut"]["serial"]), "error": result.get("error") or "",
            "aborted": result.get("aborted") or "",
            "measurements": json.dumps(result["measurements"], separators=(",", ":"))}
