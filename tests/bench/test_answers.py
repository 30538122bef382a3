"""At the prompts: the bench reads what the technician types, refuses what it cannot read, and asks again.

Issue 13: an answer the bench cannot read was taken as Enter (``asdf`` at a placement prompt confirmed it);
now it is refused in one sentence saying what can be typed, and the prompt asked again, shortly. Positions
are read however they are written: ``+Z``, ``-z``, ``z-``, ``−Y`` (U+2212, as a printed table has it),
``minus y``, ``Minus Y up``; spaces and case are free.
"""

import io

import pytest
from rich.console import Console

from bench.errors import OperatorAbort
from bench.run.answers import enter_only, one_of, signed_axis, take
from bench.run.operator import AutoOperator, ConsoleOperator, Prompt, ScriptedOperator
from bench.run.status_pace import StatusPace
from tests.terminal_screen import screen


@pytest.mark.parametrize("typed, axis", [
    ("+Z", "+Z"), ("-z", "-Z"), ("z-", "-Z"), ("\u2212Y", "-Y"), ("\u2212Y up", "-Y"), ("minus y", "-Y"),
    ("Minus Y up", "-Y"), ("  - x  UP ", "-X"), ("x", "+X"), ("plus x", "+X"), ("+ y up", "+Y"), ("Z+", "+Z"),
    ("\u2013z", "-Z"),  # an en dash, as a word processor turns a typed minus
    ("-Yup", "-Y"), ("-Y UP.", "-Y"), ("\uff0dY", "-Y"), ("\uff0d\uff39", "-Y"), ("negative y", "-Y"),
    ("positive z up", "+Z"),  # review 13a #15: spacing, a full stop, full-width forms, spelled-out signs
])
def test_a_position_is_read_however_it_is_written(typed, axis):
    assert signed_axis(typed) == axis


@pytest.mark.parametrize("typed", ["asdf", "xyz", "+-z", "-z+", "w", "up", "minus", "z up up", "", "pose foo",
                                   "--z", "x y", "\u2212y\u2212", "yupup"])
def test_what_names_no_position_is_not_read_as_one(typed):
    assert signed_axis(typed) is None


def test_enter_is_the_prompts_default_and_an_abort_word_stops_the_run():
    answers = one_of(["retry", "skip", "end"], "retry, skip or end")
    assert take(answers, "end", "\n") == ("end", "")
    assert take(answers, "end", "  SKIP \n") == ("skip", "")
    with pytest.raises(OperatorAbort, match="typed 'Abort'"):
        take(answers, "end", "Abort\n")


def test_an_unreadable_answer_is_refused_in_one_sentence_saying_what_can_be_typed():
    answer, refusal = take(enter_only("when the unit is in place"), "", "asdf\n")
    assert answer is None
    assert refusal == ("The bench cannot read 'asdf' here: type nothing and press Enter when the unit is in place, "
                       "or abort to stop the run.")


def test_a_prompt_without_a_grammar_takes_any_text():
    assert take(None, "", "  EMU-42 \n") == ("EMU-42", "")


def placement(answers=None) -> Prompt:
    return Prompt("placement", "Position 1 of 6: +Z up. Set the unit on the jig ... Press Enter when it is in "
                  "place.", answers=answers or enter_only("when the unit is in place"), reask="Position 1 of 6 (+Z up)")


def test_at_the_terminal_a_refused_answer_is_followed_by_a_short_re_ask_not_the_whole_prompt():
    out = io.StringIO()
    operator = ConsoleOperator(Console(file=out, width=100, highlight=False), stdin=io.StringIO("asdf\n\n"))
    assert operator.ask(placement()) == ""
    shown = out.getvalue()
    assert shown.count("Position 1 of 6: +Z up. Set the unit") == 1  # the instruction is printed once
    assert "The bench cannot read 'asdf' here: type nothing and press Enter" in shown
    assert shown.rstrip().endswith("Position 1 of 6 (+Z up) >")


def test_the_scripted_technician_is_refused_as_the_terminal_one_is_and_answers_again():
    operator = ScriptedOperator(["xyz", "pose foo", ""])
    assert operator.ask(placement()) == ""
    refused = [text for level, text in operator.messages if level == "refused"]
    assert len(refused) == 2 and "'xyz'" in refused[0] and "'pose foo'" in refused[1]
    assert len(operator.prompts) == 1


def test_standard_input_closed_at_a_prompt_is_an_abort_and_the_line_is_ended():
    out = io.StringIO()
    operator = ConsoleOperator(Console(file=out, width=80, highlight=False), stdin=io.StringIO(""))
    with pytest.raises(OperatorAbort, match="standard input closed"):
        operator.ask(placement())
    operator.settle()  # what the runner does before the verdict is printed
    Console(file=out, width=80).print("ABORTED: standard input closed while the bench was waiting.")
    assert "ABORTED: standard input closed while the bench was waiting." in screen(out.getvalue(), 80)


def test_the_status_line_is_rewritten_in_place_and_leaves_no_leftover_characters():
    out = io.StringIO()
    console = Console(file=out, width=40, force_terminal=True, highlight=False)
    operator = ConsoleOperator(console, stdin=io.StringIO(""))
    operator.status("waiting for stillness: accel drift 306.6 mg, gyro drift 0.51 °/s")  # wider than the screen
    operator.status("waiting: 1.2 mg")
    operator.say("+Z up confirmed (tilt 1.9°).")
    operator.status("Capturing at +Z up: 500 of 2000 samples")
    operator.settle()
    lines = [line for line in screen(out.getvalue(), 40) if line]
    assert lines == ["+Z up confirmed (tilt 1.9°)."]


def test_a_status_line_is_cut_to_the_terminal_width_so_it_never_wraps():
    out = io.StringIO()
    operator = ConsoleOperator(Console(file=out, width=30, force_terminal=True), stdin=io.StringIO(""))
    operator.status("Lamp 3 of 13 (lamp 2): reading the faces…")
    assert len(screen(out.getvalue(), 30)) == 1 and screen(out.getvalue(), 30)[0].endswith("…")


def test_status_lines_into_a_pipe_or_a_file_are_a_few_plain_lines():
    """Review 13a #13: off a terminal each status is a line, so not every update is printed: one per 5 s."""
    out = io.StringIO()
    operator = ConsoleOperator(Console(file=out, width=80), stdin=io.StringIO(""))
    now_s = [0.0]
    operator._pace = StatusPace(5.0, clock=lambda: now_s[0])
    for i in range(1, 13):
        operator.status(f"Capturing at +Z up: {i * 100} of 1200 samples")
        now_s[0] += 1.0
    assert out.getvalue() == ("  Capturing at +Z up: 100 of 1200 samples\n"
                              "  Capturing at +Z up: 600 of 1200 samples\n"
                              "  Capturing at +Z up: 1100 of 1200 samples\n")


def test_auto_status_lines_are_paced_too():
    out = io.StringIO()
    operator = AutoOperator(Console(file=out, width=80, force_terminal=True))
    for i in range(20):
        operator.status(f"Lamp {i + 1} of 20: reading the faces…")
    assert screen(out.getvalue(), 80).count("  Lamp 1 of 20: reading the faces…") == 1
    assert sum("reading the faces" in line for line in screen(out.getvalue(), 80)) == 1  # all within 5 s


def test_a_status_line_leaves_room_for_an_echoed_ctrl_c():
    """Review 13a #4: a status line as wide as the terminal wrapped the echoed ^C, and erasing left it."""
    out = io.StringIO()
    operator = ConsoleOperator(Console(file=out, width=40, force_terminal=True), stdin=io.StringIO(""))
    operator.status("x" * 100)
    out.write("^C")  # what the tty driver echoes on Ctrl-C
    operator.settle()
    assert screen(out.getvalue(), 40) == [""]
