"""Progress of a long step for whoever watches the terminal, and nothing else.

On a terminal it is a rich progress bar that disappears when the step is done;
elsewhere (a pipe, a CI log) it degrades to a few plain lines, a quarter of the
way at a time, so a log file is not flooded. It never reaches a run's files or
its log, and it has no say in an exit code.
"""

from __future__ import annotations

from rich.console import Console
from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn, TimeElapsedColumn

from bench.text_safety import terminal_safe


class StudyProgress:
    """`bench simulate attitude`: the simulated time of its runs (all advance together), then its later phases."""

    def __init__(self, console: Console, runs: int, duration_s: float):
        self.console = console
        self.duration_s = duration_s
        self.what = f"simulating {runs} run{'s' if runs != 1 else ''} of {duration_s:g} s"
        self._bar: Progress | None = None
        self._task = None
        self._quarter = -1

    def __enter__(self) -> StudyProgress:
        if self.console.is_terminal:
            self._bar = Progress(TextColumn("{task.description}"), BarColumn(), TaskProgressColumn(),
                                 TimeElapsedColumn(), console=self.console, transient=True)
            self._bar.start()
            self._task = self._bar.add_task(self.what, total=self.duration_s)
        return self

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.stop()

    def simulated(self, t_s: float) -> None:
        """``t_s`` of the study's duration simulated so far."""
        if self._bar is not None:
            self._bar.update(self._task, completed=t_s)
            return
        quarter = int(4 * t_s / self.duration_s)
        if quarter > self._quarter:
            self._quarter = quarter
            self._line(f"{self.what}: {t_s:.0f} of {self.duration_s:g} s simulated")

    def phase(self, text: str) -> None:
        """A later phase with no measure of its own (statistics, files): named, without a bar."""
        if self._bar is not None:
            self._bar.update(self._task, completed=self.duration_s, description=text, total=None)
            return
        self._line(text)

    def _line(self, text: str) -> None:
        try:
            self.console.print(terminal_safe(text), markup=False, soft_wrap=True)
        except (OSError, ValueError):  # nobody watches any more (the terminal hung up): the study goes on
            pass
