"""What the end of a run tells the technician beyond the verdict: the cause and the next command.

A verdict alone ("FAIL: outside limits: nine names") leaves the technician to
find the cause in what scrolled away. A procedure that knows better than its
limits (a magnetometer judged uncalibrated, a calibration it has just written)
says so in an :class:`Advice`, which the runner asks for once the run's files
are written and the terminal summary prints. It is terminal text only: no
report, log or exit code depends on it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol


@dataclass(frozen=True)
class Advice:
    cause: str = ""  # one sentence: why the unit failed, when the procedure can tell
    next_command: str = ""  # what to run next, a whole command ("bench run ... --calibration FILE")
    then_command: str = ""  # and after it, when the next run writes what this one needs (its calibration.json)
    calibration: str = ""  # a calibrating run's own verdict: what it wrote, where, and how good it is


@dataclass(frozen=True)
class RunPlace:
    """Where the run was made, as the command line said it (for the next command to say it again)."""

    where: str  # "--emulate" or "--station FILE"
    run_dir: Path

    def command(self, procedure: str, *options: str) -> str:
        return " ".join(("bench run", procedure, self.where, *options))

    def later_file(self, name: str) -> str:
        """A file the next run will write, in its own folder beside this run's (named when it exists)."""
        return f"{self.run_dir.parent}/<its run>/{name}"


class Advising(Protocol):
    """What a procedure defines to give advice (optional; a procedure without it gets none)."""

    def advice(self, result: dict[str, Any], place: RunPlace) -> Advice | None: ...
