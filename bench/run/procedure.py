"""What a procedure is: named steps, each declaring the measurements it takes.

A procedure module builds a list of :class:`Step`; the runner executes them
against a :class:`~bench.run.context.RunContext`. A step function may only record
the measurements it declared, and a recorded value outside its limits fails
the step by itself; a step the technician chose to skip raises :class:`StepSkipped`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from bench.run.records import MeasurementSpec

if TYPE_CHECKING:
    from bench.run.context import RunContext


@dataclass(frozen=True)
class Step:
    name: str
    title: str
    run: Callable[[RunContext], None]
    measurements: tuple[MeasurementSpec, ...] = ()


class Procedure(Protocol):
    """A procedure's run. It may also say ``separate_log_writer`` (true: its run log is written by a process of
    its own when the host has a second core, bench.log.writer_process; for a procedure whose log, not its
    analysis, is most of its work); without it the log is written in the run's process."""

    name: str  # as typed on the command line (its descriptor's name)
    title: str

    def steps(self) -> list[Step]: ...


class StepSkipped(Exception):  # noqa: N818 (a step's way to end, not an error)
    """Raised by a step the technician chose to go on without: the step ends SKIPPED with this sentence, the
    measurements it declared are not taken, and the run goes on. Whether a run may pass without it is the
    procedure's to judge (a count of skipped items that its limits bound, for instance)."""


def declared_measurements(procedure: Procedure) -> list[MeasurementSpec]:
    return [spec for step in procedure.steps() for spec in step.measurements]
