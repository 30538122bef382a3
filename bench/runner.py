"""Runs a procedure's steps, turns whatever happens into a record, and leaves the run's files.

However the run ends (pass, fail, hardware fault, the technician stopping
it, Ctrl-C, a bug) the log is finished properly, result.json is written from
the record, and the outcome comes from :func:`bench.records.decide_outcome`.
"""

from __future__ import annotations

import hashlib
import json
import platform
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bench import __version__
from bench.context import RunContext
from bench.errors import BenchError, OperatorAbort
from bench.limits import apply_limits
from bench.log_schema import RESULT
from bench.procedure import Procedure, declared_measurements
from bench.recording_bus import RecordingBus
from bench.records import Outcome, RunRecord, StepRecord, decide_outcome
from bench.reports import write_reports
from bench.reports.result import build_result
from bench.retrying_bus import RetryingBus
from bench.rundir import make_run_dir
from bench.runlog import RunLog
from drivers.chip import DeviceIdentityError
from drivers.i2c import I2CError


@dataclass
class RunSetup:
    procedure: Procedure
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


@dataclass
class RunResult:
    record: RunRecord
    outcome: Outcome
    run_dir: Path
    result: dict[str, Any]


def describe_failure(exc: BaseException, step: str) -> str:
    """One sentence for the technician naming what failed and what to do."""
    if isinstance(exc, BenchError):
        return str(exc)
    if isinstance(exc, DeviceIdentityError):
        return str(exc)
    if isinstance(exc, I2CError):
        where = f" at address 0x{exc.address:02x}" if exc.address is not None else ""
        return (f"I2C communication failed{where} during '{step}' ({exc}): check the unit's power and "
                "wiring, then run again")
    return (f"internal error during '{step}' ({type(exc).__name__}: {exc}): this is a bench software bug, "
            "please report it with the run folder")


def sha256_of(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def execute(setup: RunSetup) -> RunResult:
    procedure = setup.procedure
    steps = procedure.steps()
    specs = apply_limits(declared_measurements(procedure), procedure.name, setup.limit_overrides)
    clock = setup.clock
    started = clock.now()
    run_dir = make_run_dir(setup.out_root, started, procedure.name, setup.serial)
    metadata = {
        "procedure": procedure.name, "serial": setup.serial, "station": setup.station,
        "software_version": __version__, "start_time": _iso(started), "start_time_unix": repr(started),
        "emulated": str(setup.emulated).lower(), "python": platform.python_version(),
        "max_read_bytes": str(getattr(setup.bus, "max_read_bytes", 252)), **setup.metadata,
    }
    log = RunLog(run_dir / "run.mcap", clock, metadata)
    record = RunRecord(procedure.name, setup.serial, setup.station, __version__, started, procedure.title)
    record.steps = [StepRecord(s.name, s.title) for s in steps]
    recording = RecordingBus(setup.bus, log, clock, setup.bus_name)
    ctx = RunContext(clock=clock, operator=setup.operator, log=log, bus=recording, fixture=setup.fixture,
                     record=record, specs=specs, run_dir=run_dir, emulated=setup.emulated)

    def on_retry(address: int, attempt: int, exc: Exception) -> None:
        ctx.event("i2c_retry", f"retry {attempt} of a transaction with 0x{address:02x} after: {exc}",
                  show=False, address=address, attempt=attempt, error=str(exc))

    ctx.bus = RetryingBus(recording, clock, on_retry)
    try:
        _run_steps(ctx, steps, record, run_dir)
    finally:
        cleanup = getattr(procedure, "cleanup", None)
        if cleanup is not None:
            try:
                cleanup(ctx)
            except Exception as exc:  # the unit may be gone; the record already says why
                ctx.event("cleanup_failed", f"cleanup after the run failed: {exc}", level="warning", show=False)
        record.ended = clock.now()
        outcome = decide_outcome(record)
        result = build_result(record, outcome)
        log.write(RESULT, result)
        log.close(result_metadata(result))
    result["log"] = {"file": log.path.name, "sha256": sha256_of(log.path)}
    write_reports(run_dir, result)
    return RunResult(record, outcome, run_dir, result)


def _run_steps(ctx: RunContext, steps, record: RunRecord, run_dir: Path) -> None:
    for step, step_record in zip(steps, record.steps, strict=True):
        ctx.current_step = step.name
        ctx.allowed = {m.name for m in step.measurements}
        step_record.started = ctx.clock.now()
        ctx.event("step_started", step.title, show=False)
        first_measurement = len(record.measurements)
        try:
            step.run(ctx)
        except (OperatorAbort, KeyboardInterrupt) as exc:
            reason = str(exc) if isinstance(exc, OperatorAbort) else "Ctrl-C pressed"
            record.aborted = reason
            _end_step(ctx, step_record, Outcome.ABORTED, f"aborted: {reason}")
            return
        except Exception as exc:
            message = describe_failure(exc, step.title)
            if not isinstance(exc, (BenchError, I2CError, DeviceIdentityError)):
                (run_dir / "traceback.txt").write_text(traceback.format_exc())
            record.error = message
            _end_step(ctx, step_record, Outcome.ERROR, message)
            return
        taken = record.measurements[first_measurement:]
        missing = ctx.allowed - {m.name for m in taken}
        if missing:
            record.error = f"step '{step.title}' did not record {', '.join(sorted(missing))}: a bench software bug"
            _end_step(ctx, step_record, Outcome.ERROR, record.error)
            return
        failed = [m.name for m in taken if m.outcome is not Outcome.PASS]
        _end_step(ctx, step_record, Outcome.FAIL if failed else Outcome.PASS,
                  f"outside limits: {', '.join(failed)}" if failed else "")


def _end_step(ctx: RunContext, step_record: StepRecord, outcome: Outcome, message: str) -> None:
    step_record.outcome = outcome
    step_record.ended = ctx.clock.now()
    step_record.message = message
    level = {"ERROR": "error", "ABORTED": "warning"}.get(outcome.value, "info")
    ctx.event("step_ended", message or outcome.value, level=level, show=False, outcome=outcome.value)


def result_metadata(result: dict[str, Any]) -> dict[str, str]:
    """The MCAP ``result`` metadata: enough for ``bench log info`` and campaigns without reading messages."""
    return {"outcome": result["outcome"], "end_time": str(result["ended"]), "procedure": result["procedure"],
            "serial": str(result["dut"]["serial"]), "error": result.get("error") or "",
            "aborted": result.get("aborted") or "",
            "measurements": json.dumps(result["measurements"], separators=(",", ":"))}


def _iso(t: float) -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S", time.gmtime(t)) + f".{int((t % 1) * 1000):03d}Z"
