"""The technician's side of a run: messages shown, questions asked, answers read.

A procedure talks to an :class:`Operator` and never to a terminal, so the same
procedure runs interactively, with scripted answers in tests, and with
``--auto`` on the emulator.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, TextIO

from rich.console import Console

from bench.errors import OperatorAbort
from bench.text_safety import terminal_safe

ABORT_WORDS = {"abort", "quit", "q", "stop"}


@dataclass(frozen=True)
class Prompt:
    kind: str  # "placement", "serial", "confirm", ...
    text: str
    default: str = ""
    context: dict[str, Any] = field(default_factory=dict)


class Operator(Protocol):
    def say(self, text: str, level: str = "info") -> None:
        """Show a message (level: info, warning, error, success)."""

    def ask(self, prompt: Prompt) -> str:
        """Ask and return the answer, stripped; raise OperatorAbort if the technician stops the run."""

    def status(self, text: str) -> None:
        """A transient status line (capture progress, waiting for stillness)."""


_STYLES = {"info": "", "warning": "bold yellow", "error": "bold red", "success": "bold green",
           "instruction": "bold cyan"}


def _shown(text: str) -> str:
    """What the bench says can quote a serial, a station's names or a replayed log: never raw terminal codes."""
    return terminal_safe(text, multiline=True)


class ConsoleOperator:
    """A technician at a terminal: rich output, answers typed (or scanned) on standard input."""

    def __init__(self, console: Console | None = None, stdin: TextIO | None = None):
        self.console = console or Console(highlight=False)
        self.stdin = stdin or sys.stdin  # None when the command was started with standard input closed

    def _read_answer(self) -> str:
        """One line typed by the technician; "" when nobody can answer (no standard input, or it is gone)."""
        if self.stdin is None:
            return ""
        try:
            self.console.file.flush()  # the question must be out before the wait (stdout may be a pipe)
            return self.stdin.readline()
        except (OSError, ValueError):  # EIO once the terminal is gone, ValueError on a closed stream
            return ""

    def say(self, text: str, level: str = "info") -> None:
        self.console.print(_shown(text), style=_STYLES.get(level, ""), markup=False)

    def ask(self, prompt: Prompt) -> str:
        self.console.print(_shown(prompt.text), style=_STYLES["instruction"], markup=False)
        hint = " [abort to stop]" if prompt.kind != "serial" else ""
        self.console.print(f"> {hint}", end=" ", markup=False)
        line = self._read_answer()
        if line == "":
            raise OperatorAbort("standard input closed while the bench was waiting for the technician's answer")
        answer = line.strip()
        if answer.lower() in ABORT_WORDS:
            raise OperatorAbort(f"the technician typed '{answer}'")
        return answer or prompt.default

    def status(self, text: str) -> None:
        """On a terminal the status line is rewritten in place; in a log file each one is a line."""
        if self.console.is_terminal:
            self.console.print(f"  {_shown(text)}", style="dim", markup=False, end="\r", soft_wrap=True)
        else:
            self.console.print(f"  {_shown(text)}", style="dim", markup=False, soft_wrap=True)


class AutoOperator:
    """Confirms every prompt with its default answer (emulation only); optionally echoes to a console."""

    def __init__(self, console: Console | None = None):
        self.console = console

    def say(self, text: str, level: str = "info") -> None:
        if self.console is not None:
            self.console.print(_shown(text), style=_STYLES.get(level, ""), markup=False)

    def ask(self, prompt: Prompt) -> str:
        if self.console is not None:
            self.console.print(_shown(f"{prompt.text}\n> (auto) {prompt.default}"), style="dim", markup=False)
        return prompt.default

    def status(self, text: str) -> None:
        if self.console is not None:
            self.console.print(f"  {_shown(text)}", style="dim", markup=False)


class ScriptedOperator:
    """Answers from a list, in order, for tests; records everything it was shown."""

    def __init__(self, answers: list[str] | Callable[[Prompt], str]):
        self._answers = answers
        self.prompts: list[Prompt] = []
        self.messages: list[tuple[str, str]] = []

    def say(self, text: str, level: str = "info") -> None:
        self.messages.append((level, text))

    def ask(self, prompt: Prompt) -> str:
        self.prompts.append(prompt)
        if callable(self._answers):
            answer = self._answers(prompt)
        elif self._answers:
            answer = self._answers.pop(0)
        else:
            answer = prompt.default
        if answer.strip().lower() in ABORT_WORDS:
            raise OperatorAbort(f"the technician typed '{answer.strip()}'")
        return answer.strip() or prompt.default

    def status(self, text: str) -> None:
        self.messages.append(("status", text))
