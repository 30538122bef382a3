"""Six-position at the prompts (issue 13): answers refused or read, attempt n of 5, and after five wrong
placements the technician's choice (retry / skip / end) with nothing captured lost.

What a test engineer expects, as the README's six-position section documents it: a wrong placement is
named and the short prompt says "attempt n of 5"; after the fifth the bench asks whether to try that position
again (retry, five more placements), to go on without it (skip: the other positions are still captured, and
the run then ends ERROR because the calibration needs all six), or to end the run there (end, or Enter: ERROR,
as before). Whatever the choice, the captures already made stay in the log and the result says which
positions are done.
"""

import json

import pytest

from bench.analysis.six_position import POSITIONS_BY_KEY
from bench.run.operator import ScriptedOperator
from bench.run.records import Outcome
from procedures.six_position.procedure import placement_answers
from tests.conftest import emulated_run
from tests.logged import messages


def captured_positions(run_dir):
    return {s["position"] for s in messages(run_dir / "run.mcap", "/imu/sample") if s["phase"] == "capture"}


class WrongAt:
    """The technician puts ``key`` with the opposite face up ``times`` times, then answers ``choices`` at the
    go-on question, in turn; every other prompt gets Enter."""

    def __init__(self, key: str, wrong: str, times: int, choices=()):
        self.key, self.wrong, self.left, self.choices = key, wrong, times, list(choices)

    def __call__(self, prompt):
        if prompt.kind == "go_on":
            return self.choices.pop(0) if self.choices else ""
        if prompt.kind == "placement" and prompt.context["position"] == self.key and self.left > 0:
            self.left -= 1
            return self.wrong
        return ""


def test_asdf_at_a_placement_prompt_is_refused_and_the_position_asked_again(tmp_path):
    operator = ScriptedOperator(["asdf", ""])
    result, _ = emulated_run(tmp_path, operator=operator)
    assert result.outcome is Outcome.PASS
    refused = [text for level, text in operator.messages if level == "refused"]
    assert refused == ["The bench cannot read 'asdf' here: type nothing and press Enter when the unit is in place, "
                       "another position to place it there (such as -Y up), or abort to stop the run."]
    first = operator.prompts[0]
    assert first.context["position"] == "+Z up" and first.reask == "Position 1 of 6 (+Z up)"


@pytest.mark.parametrize("typed", ["\u2212Y up", "minus y", "y-", "-y", "Minus Y up"])
def test_a_position_typed_as_the_prompt_prints_it_places_the_unit_there(tmp_path, typed):
    operator = ScriptedOperator([typed])  # at +Z up: the emulated jig puts it -Y up, which the bench sees
    result, _ = emulated_run(tmp_path, operator=operator)
    assert result.outcome is Outcome.PASS
    wrong = [e for e in messages(result.run_dir / "run.mcap", "/procedure/event") if e["event"] == "wrong_orientation"]
    assert [w["fields"] for w in wrong] == [{"asked": "+Z up", "seen": "-Y up"}]
    answers = [p["answer"] for p in messages(result.run_dir / "run.mcap", "/operator/prompt")]
    assert answers[0] == "-Y up"  # logged in the bench's spelling, however it was typed


def test_a_wrong_placement_is_asked_again_shortly_with_attempt_n_of_5(tmp_path):
    operator = ScriptedOperator(WrongAt("+Y up", "-Y up", 2))
    result, _ = emulated_run(tmp_path, operator=operator)
    assert result.outcome is Outcome.PASS
    asked = [p for p in operator.prompts if p.kind == "placement" and p.context["position"] == "+Y up"]
    assert [p.reask for p in asked] == ["Position 3 of 6 (+Y up)", "Position 3 of 6 (+Y up), attempt 2 of 5",
                                        "Position 3 of 6 (+Y up), attempt 3 of 5"]
    assert asked[1].text.startswith("Position 3 of 6 (+Y up), attempt 2 of 5: set it +Y up and press Enter")
    assert "seed Table 1" in asked[0].text and "seed Table 1" not in asked[1].text  # not the whole prompt again


def test_after_five_wrong_placements_ending_there_is_an_error_that_keeps_what_was_captured(tmp_path):
    operator = ScriptedOperator(WrongAt("+Y up", "-Y up", 5, ["end"]))
    result, _ = emulated_run(tmp_path, operator=operator)
    assert result.outcome is Outcome.ERROR
    assert result.record.error == ("the unit was not found +Y up after 5 placements (positions captured: +Z up, "
                                   "-Z up): check the jig and the axis markings on the unit")
    assert captured_positions(result.run_dir) == {"+Z up", "-Z up"}  # the log has them
    saved = json.loads((result.run_dir / "result.json").read_text())
    assert saved["data"]["positions_done"] == ["+Z up", "-Z up"]  # the run's report says which are done
    go_on = [p for p in operator.prompts if p.kind == "go_on"]
    assert len(go_on) == 1 and "Type retry" in go_on[0].text and go_on[0].default == "end"


def test_enter_at_the_go_on_question_ends_the_run_as_before(tmp_path):
    result, _ = emulated_run(tmp_path, operator=ScriptedOperator(WrongAt("+Y up", "-Y up", 5)))
    assert result.outcome is Outcome.ERROR and "after 5 placements" in result.record.error


def test_abort_at_the_go_on_question_ends_the_run_aborted_with_the_captures_kept(tmp_path):
    result, _ = emulated_run(tmp_path, operator=ScriptedOperator(WrongAt("+Y up", "-Y up", 5, ["abort"])))
    assert result.outcome is Outcome.ABORTED
    assert captured_positions(result.run_dir) == {"+Z up", "-Z up"}
    assert result.record.data["positions_done"] == ["+Z up", "-Z up"]


def test_retry_gives_five_more_placements_and_the_run_can_still_pass(tmp_path):
    operator = ScriptedOperator(WrongAt("+Y up", "-Y up", 6, ["retry"]))
    result, _ = emulated_run(tmp_path, operator=operator)
    assert result.outcome is Outcome.PASS
    position = next(p for p in result.record.data["positions"] if p["key"] == "+Y up")
    assert position["attempts"] == 7
    asked = [p for p in operator.prompts if p.kind == "placement" and p.context["position"] == "+Y up"]
    assert asked[6].reask == "Position 3 of 6 (+Y up), attempt 2 of 5"  # counted afresh after the retry


def test_skip_captures_the_other_positions_then_ends_error_because_the_calibration_needs_all_six(tmp_path):
    result, _ = emulated_run(tmp_path, operator=ScriptedOperator(WrongAt("+Y up", "-Y up", 5, ["skip"])))
    assert result.outcome is Outcome.ERROR
    assert "the calibration needs all six positions and +Y up was skipped" in result.record.error
    assert captured_positions(result.run_dir) == {"+Z up", "-Z up", "-Y up", "+X up", "-X up"}
    assert result.record.data["positions_done"] == ["+Z up", "-Z up", "-Y up", "+X up", "-X up"]
    assert result.record.data["positions_skipped"] == ["+Y up"]
    assert not (result.run_dir / "calibration.json").exists()
    steps = {s["title"]: s for s in json.loads((result.run_dir / "result.json").read_text())["steps"]}
    assert steps["Position 3 of 6: +Y up"]["outcome"] == "SKIPPED"  # review 13a #5: not a PASS
    assert "technician's choice" in steps["Position 3 of 6: +Y up"]["message"]
    assert steps["Position 4 of 6: -Y up"]["outcome"] == "PASS"  # the positions after it ran
    assert "| Position 3 of 6: +Y up | SKIPPED |" in (result.run_dir / "report.md").read_text()


def test_the_re_ask_after_a_wrong_placement_is_one_short_line_and_the_emulator_hint_is_said_once(tmp_path):
    operator = ScriptedOperator(WrongAt("+Y up", "-Y up", 2))
    emulated_run(tmp_path, operator=operator)
    again = [p for p in operator.prompts if p.kind == "placement" and p.context["attempt"] > 1]
    assert again[0].text == "Position 3 of 6 (+Y up), attempt 2 of 5: set it +Y up and press Enter."
    assert all(len(p.text) <= 79 for p in again)  # one line at 80 columns
    assert sum("(Emulator:" in p.text for p in operator.prompts) == 1


def test_an_unreadable_choice_at_the_go_on_question_is_refused(tmp_path):
    operator = ScriptedOperator(WrongAt("+Y up", "-Y up", 5, ["maybe", "end"]))
    result, _ = emulated_run(tmp_path, operator=operator)
    assert result.outcome is Outcome.ERROR
    assert any(level == "refused" and "'maybe'" in text and "retry, skip or end" in text
               for level, text in operator.messages)


def test_positions_are_printed_in_one_spelling_and_expected_readings_without_a_signed_zero(tmp_path):
    operator = ScriptedOperator([])
    emulated_run(tmp_path, operator=operator)
    texts = [p.text for p in operator.prompts] + [text for _, text in operator.messages]
    assert not any("\u2212" in t for t in texts)  # ASCII -Z everywhere, as the positions are logged
    readings = [p.text.split("should read ")[1].split(" g ")[0] for p in operator.prompts]
    assert readings == ["[0, 0, +1]", "[0, 0, -1]", "[0, +1, 0]", "[0, -1, 0]", "[+1, 0, 0]", "[-1, 0, 0]"]


def test_on_a_real_jig_only_the_position_asked_for_is_read_as_a_confirmation():
    real = placement_answers(POSITIONS_BY_KEY["+Z up"], emulated=False)
    assert real.read("z") == "+Z up" and real.read("+Z UP") == "+Z up"
    assert real.read("-y") is None  # nothing on a real jig moves the unit: another position is not an answer
    assert "(or +Z up)" in real.can_type
    emulated = placement_answers(POSITIONS_BY_KEY["+Z up"], emulated=True)
    assert emulated.read("\u2212y") == "-Y up"
