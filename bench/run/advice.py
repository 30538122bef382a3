"""What the end of a run tells the technician beyond the verdict: the cause and the next command.

A verdict alone ("FAIL: outside limits: nine names") leaves the technician to
find the cause in what scrolled away. A procedure that knows better than its
limits (a magnetometer judged uncalibrated, a calibration it has just written)
says so in an :class:`Advice`, which the runner asks for once the run's files
are written and the terminal summary prints. It is terminal text only: no
report, log or exit code depends on it.
"""

from __future__ import annotations

import shlex
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from bench.text_safety import visible_controls


@dataclass(frozen=True)
class Advice:
    cause: str = ""  # one sentence: why the unit failed, when the procedure can tell
    next_command: str = ""  # what to run next, a whole command ("bench run ... --calibration FILE")
    then_command: str = ""  # and after it, when the next run writes what this one needs (its calibration.json)
    calibration: str = ""  # a calibrating run's own verdict: what it wrote, where, and how good it is


@dataclass(frozen=True)
class RunPlace:
    """Where the run was made, as the command line said it (for the next command to say it again)."""

    where: str  # the options that placed the run ("--emulate", "--station FILE --serial SN"): see run_options
    run_dir: Path

    def command(self, procedure: str, *options: str) -> str:
        """``bench run PROCEDURE`` with this run's options and ``options`` (each already a shell word)."""
        return " ".join(("bench run", procedure, self.where, *options))

    def later_file(self, name: str) -> str:
        """A file the next run will write, in its own folder beside this run's (named when it exists)."""
        return f"{shell_word(str(self.run_dir.parent))}/<its run>/{name}"


class Advising(Protocol):
    """What a procedure defines to give advice (optional; a procedure without it gets none)."""

    def advice(self, result: dict[str, Any], place: RunPlace) -> Advice | None: ...


def shell_word(value: str) -> str:
    """``value`` as one word of a command to paste into a shell: :func:`shlex.quote`'d; a value holding a
    control, format or separator character (a hostile serial, a name with an escape sequence) in bash's
    ``$'...'`` form with those characters escaped, so the terminal shows them and the shell gets them back."""
    value = str(value)
    if value.isprintable():
        return shlex.quote(value)
    return "$'" + "".join(_ansi_c(ch) for ch in value) + "'"


def _ansi_c(ch: str) -> str:
    if ch in "\\'":
        return "\\" + ch
    if visible_controls(ch) == ch:  # shown as it is: no control, format or separator character
        return ch
    code = ord(ch)
    return f"\\x{code:02x}" if code < 0x80 else f"\\u{code:04x}" if code <= 0xFFFF else f"\\U{code:08x}"


def run_options(*, emulate: bool = False, station: str | None = None, profile: str | None = None,
                serial: str | None = None, out: str | None = None, limits: tuple[str, ...] = ()) -> str:
    """The options that placed a run as its command line gave them (--emulate, --station, --profile,
    --serial, --out, --limits), for the next command to give them again: the same bench, unit and emulated
    world, judged against the same limits, its folder where the advice says it will be."""
    words = ["--emulate"] if emulate else []
    given = [("--station", station), ("--profile", profile), ("--serial", serial), ("--out", out)]
    for option, value in given + [("--limits", f) for f in limits]:
        if value is not None:
            words += [option, shell_word(str(value))]
    return " ".join(words)
