"""Everything a running step may use, and the only way it records what it did."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from bench.log.schema import FIXTURE_STATE, MEASUREMENT, OPERATOR_PROMPT, PROCEDURE_EVENT
from bench.run.operator import Operator, Prompt
from bench.run.records import Measurement, MeasurementSpec, RunRecord


class Fixture(Protocol):
    """What the framework itself asks of a procedure's fixture (a jig, a light panel, an attitude fixture):
    a name and, for :meth:`RunContext.fixture_state`, the unit's attitude when it knows it. Each procedure
    uses the rest of its own fixture's interface."""

    name: str

    def attitude_quaternion(self) -> Any: ...  # body from lab, scalar first; None when the fixture cannot tell


@dataclass
class RunContext:
    """What a step gets.

    ``bus`` is the I2C bus every driver must be given: the station's transport wrapped so that each
    transaction is recorded into the log (``/bus/transaction``, what a replay answers from) and a
    transient error is retried and logged. A driver opened on anything else would talk to the unit
    unrecorded, and the run could be neither verified nor replayed.
    """

    clock: Any
    operator: Operator
    log: Any  # bench.log.runlog.RunLog
    bus: Any  # the recording, retrying I2C bus every driver must use (see above)
    fixture: Fixture  # the procedure's fixture (jig, panel), as its descriptor's build returned it
    record: RunRecord
    specs: dict[str, MeasurementSpec]
    run_dir: Path
    emulated: bool = False
    current_step: str = ""
    allowed: set[str] = field(default_factory=set)  # measurement names the current step declared

    def measure(self, name: str, value: float) -> Measurement:
        if name not in self.allowed:
            raise RuntimeError(f"step '{self.current_step}' records '{name}', which it did not declare")
        m = self.specs[name].judge(value, self.current_step)
        self.record.measurements.append(m)
        self.log.write(MEASUREMENT, {"time": self.clock.now(), **m.as_dict()})
        return m

    def event(self, event: str, message: str, level: str = "info", show: bool = True, **fields: Any) -> None:
        """Log a procedure event; show it to the technician too unless ``show`` is False."""
        self.log.write(PROCEDURE_EVENT, {"time": self.clock.now(), "step": self.current_step, "event": event,
                                         "level": level, "message": message, "fields": fields})
        if level == "warning":
            self.record.warn(message)
        if show:
            self.operator.say(message, level)

    def log_prompt(self, prompt: Prompt, answer: str | None) -> None:
        self.log.write(OPERATOR_PROMPT, {"time": self.clock.now(), "kind": prompt.kind, "text": prompt.text,
                                         "answer": answer, "context": prompt.context})

    def ask(self, prompt: Prompt) -> str:
        """Ask the technician, logging the question and the answer (or that none came)."""
        self.log.flush()  # the wait may be long and writes nothing: what came before it goes to the disk now
        try:
            answer = self.operator.ask(prompt)
        except BaseException:
            self.log_prompt(prompt, None)
            raise
        self.log_prompt(prompt, answer)
        return answer

    def fixture_state(self, requested: str, attempt: int, placed: str | None, note: str = "") -> None:
        self.log.write(FIXTURE_STATE, {
            "time": self.clock.now(), "fixture": self.fixture.name, "requested": requested, "attempt": attempt,
            "placed": placed, "body_from_lab_quaternion": self.fixture.attitude_quaternion(), "note": note})


class LoggingOperator:
    """Wraps an operator so that prompts put through a fixture are logged like any other."""

    def __init__(self, ctx: RunContext):
        self.ctx = ctx

    def say(self, text: str, level: str = "info") -> None:
        self.ctx.operator.say(text, level)

    def ask(self, prompt: Prompt) -> str:
        return self.ctx.ask(prompt)

    def status(self, text: str) -> None:
        self.ctx.operator.status(text)

    def status_grid(self, grid) -> None:
        self.ctx.operator.status_grid(grid)
