"""The technician's side of a run: messages shown, questions asked, answers read.

A procedure talks to an :class:`Operator` and never to a terminal, so the same
procedure runs interactively, with scripted answers in tests, and with
``--auto`` on the emulator. A prompt may carry its grammar
(:class:`bench.run.answers.Answers`): an answer it cannot read is refused in
one sentence and the prompt asked again, shortly, never taken as Enter.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol, TextIO

from rich.console import Console
from rich.text import Text

from bench.errors import OperatorAbort
from bench.run.answers import ABORT_WORDS, Answers, take
from bench.run.status_grid import StatusGrid, grid_lines
from bench.run.status_pace import StatusPace
from bench.run.terminal_keys import Keys, hung_up
from bench.text_safety import terminal_safe

__all__ = ["ABORT_WORDS", "AutoOperator", "ConsoleOperator", "Operator", "Prompt", "ScriptedOperator", "StatusGrid"]

MAX_SCRIPTED_REFUSALS = 20  # a test whose answers are all refused fails instead of asking for ever
STATUS_MARGIN = 3  # columns left free after a status line: an echoed ^C fits without wrapping it
CLEAR_LINE = "\r\x1b[K"  # back to column 0 and erase to the end of the line (ECMA-48 EL 0)
ERASE_BELOW = "\x1b[J"  # erase from the cursor to the end of the screen (ECMA-48 ED 0)
GRID_ROWS_FREE = 2  # rows of the terminal left above a status grid: a grid taller than the rest is a line


@dataclass(frozen=True)
class Prompt:
    kind: str  # "placement", "serial", "confirm", ...
    text: str
    default: str = ""
    context: dict[str, Any] = field(default_factory=dict)
    answers: Answers | None = None  # what can be typed besides Enter and abort; None: any text (a serial)
    reask: str = ""  # the short question asked again after a refused answer ("Position 3 of 6, +Y up")


class Operator(Protocol):
    def say(self, text: str, level: str = "info") -> None:
        """Show a message (level: info, warning, error, success)."""

    def ask(self, prompt: Prompt) -> str:
        """Ask until an answer the prompt's grammar reads comes, and return it in the bench's words (Enter:
        the prompt's default); raise OperatorAbort if the technician stops the run."""

    def status(self, text: str) -> None:
        """A transient status line (progress, waiting for stillness): on the terminal only, never logged."""

    def status_grid(self, grid: StatusGrid) -> None:
        """A transient status that is a small table (a coverage map): drawn whole where a status can be
        redrawn in place, else its one-line form ``grid.line`` as :meth:`status` shows a line."""

    def settle(self) -> None:
        """End an open status line or prompt, so that what is printed next starts a line of its own."""


_STYLES = {"info": "", "warning": "bold yellow", "error": "bold red", "success": "bold green",
           "instruction": "bold cyan"}


def _shown(text: str) -> str:
    """What the bench says can quote a serial, a station's names or a replayed log: never raw terminal codes."""
    return terminal_safe(text, multiline=True)


def emit(console: Console, *objects: Any, **options: Any) -> None:
    """Print through a capture, then write it whole: a stop signal (Ctrl-C) taken half-way through a print must
    not leave rich a buffer that it prints again, before the verdict, the next time it prints."""
    with console.capture() as captured:
        console.print(*objects, **options)
    console.file.write(captured.get())
    console.file.flush()


class ConsoleOperator:
    """A technician at a terminal: rich output, answers typed (or scanned) on standard input.

    On a terminal the status line is rewritten in place, erased to the end of the line and cut to the
    terminal's width (a line that wrapped could not be rewritten); the operator remembers a line left open (a
    status, or a question whose answer never came: Ctrl-C, standard input closed) and ends it before
    anything else is printed, so an abort is never printed onto it.
    """

    def __init__(self, console: Console | None = None, stdin: TextIO | None = None):
        self.console = console or Console(highlight=False)
        self.stdin = stdin or sys.stdin  # None when the command was started with standard input closed
        self._open = ""  # "status", "prompt" or "" (the cursor is at the start of a line)
        self.keys = Keys(self.stdin)  # typeahead discarded before each prompt, no echo while a step runs
        self._pace = StatusPace()  # off a terminal: a few status lines, not one per update
        self._status_rows = 0  # lines of the open status on a terminal (a grid has several)

    def _read_answer(self) -> str:
        """One line typed by the technician; "" when nobody can answer (no standard input, or it is gone)."""
        if self.stdin is None:
            return ""
        try:
            self.console.file.flush()  # the question must be out before the wait (stdout may be a pipe)
            return self.stdin.readline()
        except (OSError, ValueError):  # EIO once the terminal is gone, ValueError on a closed stream
            return ""

    def _lines_up(self) -> str:
        """From the open status's last line to its first (a grid's lines are above the cursor): ECMA-48 CUU."""
        return f"\x1b[{self._status_rows - 1}A" if self._status_rows > 1 else ""

    def settle(self) -> None:
        """End the open status line or prompt, so that what comes next starts a line of its own; on a terminal
        that hung up (a closed window: SIGHUP ends the run) there is no line left to end."""
        try:
            if self._open == "status" and self.console.is_terminal:
                # below the cursor: a taller status's lines, or those a Ctrl-C left undrawn over an older one
                self.console.file.write("\r" + self._lines_up() + CLEAR_LINE[1:] + ERASE_BELOW)
                self._status_rows = 0
            elif self._open == "prompt":
                self.console.file.write("\n")
            self._open = ""
            self.console.file.flush()
        except OSError as exc:
            if not hung_up(exc, self.console.file):
                raise
            self._open = ""

    def close(self) -> None:
        """The run is over: end an open line and give the terminal its echo back."""
        self.settle()
        self.keys.restore()

    def _emit(self, *objects: Any, **options: Any) -> None:
        emit(self.console, *objects, **options)

    def say(self, text: str, level: str = "info") -> None:
        self.settle()
        self._emit(_shown(text), style=_STYLES.get(level, ""), markup=False)

    def _question(self, text: str) -> None:
        self._open = "prompt"  # before it is shown: a Ctrl-C while it is printed still ends its line
        self._emit(text, end=" ", markup=False)

    def enter_pressed(self) -> bool:
        """True once the technician pressed Enter during a step (a capture they may end; other operators have no
        keyboard, and a procedure that asks looks this method up). An abort word stops the run, as at a prompt;
        other text is not Enter: it is refused, in a line that says what to type, and the step goes on."""
        line = self.keys.typed_line()
        if line is None:
            return False
        text = line.strip()
        if text.lower() in ABORT_WORDS:
            raise OperatorAbort(f"the technician typed '{text}'")
        if text:
            shown = text if len(text) <= 40 else text[:39] + "…"
            self.say(f"The bench cannot read '{shown}' here: press Enter alone to end the capture, or type abort "
                     "to stop the run.", "warning")
            return False
        return True

    def _ready_for_answer(self) -> None:
        """Before a question is shown (never after: what is typed once it is on screen is its answer): a key
        pressed during the last step answers nothing, and the technician sees what they type."""
        self.keys.forget_typeahead()
        self.keys.restore()

    def ask(self, prompt: Prompt) -> str:
        self.settle()
        self._ready_for_answer()
        self._emit(_shown(prompt.text), style=_STYLES["instruction"], markup=False)
        self._question("> [abort to stop]" if prompt.kind != "serial" else ">")
        while True:
            line = self._read_answer()
            if line == "":
                raise OperatorAbort("standard input closed while the bench was waiting for the technician's "
                                    "answer")
            self._open = ""  # the technician's Enter ended the line
            answer, refusal = take(prompt.answers, prompt.default, line)
            if answer is not None:
                return answer
            self._emit(_shown(refusal), style=_STYLES["warning"], markup=False)
            self._ready_for_answer()
            self._question(_shown(f"{prompt.reask or 'Again'} >"))

    def status(self, text: str) -> None:
        """On a terminal the status line is rewritten in place; elsewhere (a pipe, a file) each one is a line."""
        if not self.console.is_terminal:
            if self._pace.due():
                self._emit(f"  {_shown(text)}", style="dim", markup=False, soft_wrap=True)
            return
        line = Text(f"  {terminal_safe(text)}", style="dim")
        line.truncate(max(1, self.console.width - STATUS_MARGIN), overflow="ellipsis")
        self._draw_status([line])

    def status_grid(self, grid: StatusGrid) -> None:
        """On a terminal tall and wide enough the grid is redrawn in place; elsewhere its one-line form."""
        lines = None
        if self.console.is_terminal:
            lines = grid_lines(grid, self.console.width - STATUS_MARGIN)
        if lines is None or len(lines) > self.console.height - GRID_ROWS_FREE:
            self.status(grid.line)
            return
        self._draw_status(lines)

    def _draw_status(self, lines: list[Text]) -> None:
        """Draw the status's lines over the open one (each erased to its end, and what a taller one left below
        erased too); none is wider than the terminal, so none wraps and the cursor can go back to the first."""
        if self._open == "prompt":
            self.settle()
        self.keys.quiet()  # a key typed now must not break this status (nor answer the next prompt)
        up = self._lines_up() if self._open == "status" else ""
        left_below = self._open == "status" and self._status_rows > len(lines)  # a taller status before
        # Open from the first character on, and counted line by line: a Ctrl-C while the status is drawn still
        # finds what to erase (settle goes up the lines drawn so far and erases below them).
        self._open, self._status_rows = "status", 1
        self.console.file.write("\r" + up)
        for i, line in enumerate(lines):
            self._emit(line, end="", soft_wrap=True)
            last = i == len(lines) - 1
            self.console.file.write("\x1b[K" + ("\n" if not last else ERASE_BELOW if left_below else ""))
            self._status_rows += 0 if last else 1
        self.console.file.flush()


class AutoOperator:
    """Confirms every prompt with its default answer (emulation only); optionally echoes to a console."""

    def __init__(self, console: Console | None = None):
        self.console = console
        self._pace = StatusPace()  # a few status lines, not one per update

    def say(self, text: str, level: str = "info") -> None:
        if self.console is not None:
            emit(self.console, _shown(text), style=_STYLES.get(level, ""), markup=False)

    def ask(self, prompt: Prompt) -> str:
        if self.console is not None:
            emit(self.console, _shown(f"{prompt.text}\n> (auto) {prompt.default}"), style="dim", markup=False)
        return prompt.default

    def status(self, text: str) -> None:
        if self.console is not None and self._pace.due():
            emit(self.console, f"  {_shown(text)}", style="dim", markup=False)

    def status_grid(self, grid: StatusGrid) -> None:
        self.status(grid.line)  # echoed to a log or a pipe: the one-line form, paced

    def settle(self) -> None:
        pass


class ScriptedOperator:
    """Answers from a list, in order, for tests; records everything it was shown.

    A scripted answer the prompt's grammar cannot read is refused as at the terminal (the refusal recorded as
    a "refused" message) and the next answer taken for the same prompt."""

    def __init__(self, answers: list[str] | Callable[[Prompt], str]):
        self._answers = answers
        self.prompts: list[Prompt] = []
        self.messages: list[tuple[str, str]] = []
        self.grids: list[StatusGrid] = []

    def say(self, text: str, level: str = "info") -> None:
        self.messages.append((level, text))

    def _next(self, prompt: Prompt) -> str:
        if callable(self._answers):
            return self._answers(prompt)
        return self._answers.pop(0) if self._answers else prompt.default

    def ask(self, prompt: Prompt) -> str:
        self.prompts.append(prompt)
        for _ in range(MAX_SCRIPTED_REFUSALS):
            answer, refusal = take(prompt.answers, prompt.default, self._next(prompt))
            if answer is not None:
                return answer
            self.messages.append(("refused", refusal))
        raise RuntimeError(f"the script's answers to '{prompt.text}' were refused {MAX_SCRIPTED_REFUSALS} times")

    def status(self, text: str) -> None:
        self.messages.append(("status", text))

    def status_grid(self, grid: StatusGrid) -> None:
        """Recorded as its line (what a log would show), the grid itself kept for a test to look at."""
        self.grids.append(grid)
        self.status(grid.line)

    def settle(self) -> None:
        pass
