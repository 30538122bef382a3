"""Sentences at an 80-column terminal are wrapped at words (issue 13, review 13a #7).

The terminal cut `error:` lines and `bench log info`'s headline anywhere (``…records a 'six-position' r`` /
``un, not …``), and campaign reasons went back to column 0. Now a sentence is wrapped between words with a
hanging indent, a command in backticks or a path is never broken, and into a pipe it stays one line.
"""

import io
import re

from rich.console import Console

from bench.cli import app
from bench.log.campaign import CampaignRow
from bench.reports.campaign_view import _print_row
from bench.text_safety import print_safe, wrap_words
from tests.terminal_screen import screen

SENTENCE = ("error: runs/20261217T115114Z_sun-vector_EMU-0003/run.mcap records a 'six-position' run, not "
            "'sun-vector': run `bench run --replay runs/20261217T115114Z_sun-vector_EMU-0003/run.mcap` instead")
WORDS = set(re.findall(r"`[^`]*`\S*|\S+", SENTENCE))


def _every_word_whole(lines: list[str]) -> bool:
    return set(" ".join(lines).split()) >= {w for w in WORDS if "`" not in w} and all(
        len(line) <= 80 for line in lines)


def test_a_sentence_is_wrapped_between_words_with_a_hanging_indent():
    lines = wrap_words(SENTENCE, 80).split("\n")
    assert len(lines) > 1 and all(len(line) <= 80 for line in lines)
    assert all(line.startswith("  ") and not line.startswith("   ") for line in lines[1:])
    assert " ".join(line.strip() for line in lines) == " ".join(SENTENCE.split())  # nothing lost or cut
    command = "`bench run --replay runs/20261217T115114Z_sun-vector_EMU-0003/run.mcap`"
    assert any(command in line for line in lines)  # the command whole, on one line


def test_an_error_on_a_terminal_is_wrapped_at_words_and_into_a_pipe_stays_one_line():
    out = io.StringIO()
    app._tell(Console(file=out, width=80, force_terminal=True, highlight=False), SENTENCE)
    lines = [line for line in screen(out.getvalue(), 80) if line]
    assert len(lines) == 4 and _every_word_whole(lines), lines
    assert lines[1].startswith("  ")
    piped = io.StringIO()
    app._tell(Console(file=piped, width=80, highlight=False), SENTENCE)
    assert piped.getvalue() == SENTENCE + "\n"  # a script reads one line


def test_print_safe_wraps_at_words_on_a_terminal():
    out = io.StringIO()
    headline = ("tests/data/logs/six_position_emulated.mcap: six-position run of unit EMU-0001 at station "
                "emulated, software 0.2.0; outcome PASS, 2323369 bytes")
    print_safe(Console(file=out, width=80, force_terminal=True), headline)
    lines = [line for line in screen(out.getvalue(), 80) if line]
    assert lines == ["tests/data/logs/six_position_emulated.mcap: six-position run of unit EMU-0001 at",
                     "  station emulated, software 0.2.0; outcome PASS, 2323369 bytes"]


def test_a_campaign_reason_continues_under_itself_not_at_column_0():
    row = CampaignRow(file="runs/a/run.mcap", procedure="six-position", serial="T9", date="2026-12-17T11:00",
                      outcome="ERROR", results={}, note="the calibration needs all six positions and -Y up was skipped "
                                            "(positions captured: +Z up, -Z up, +Y up, +X up, -X up)")
    out = io.StringIO()
    _print_row(Console(file=out, width=80, force_terminal=True), row)
    lines = [line for line in screen(out.getvalue(), 80) if line]
    reason = [line for line in lines[1:] if line.strip()]
    assert len(reason) == 2 and reason[1].startswith(" " * 6), lines  # indented beyond the reason's start
    assert "(positions captured: +Z up" in " ".join(line.strip() for line in reason)
