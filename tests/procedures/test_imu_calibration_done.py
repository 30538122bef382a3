"""The technician ends an imu-calibration early (issue 15, procedure 2: "at least 12 (default 20–30) different
orientations of their choice"; "Prompts say how many orientations are still needed and warn when new ones are
too close to old ones"): "done" to an orientation's prompt ends the collection once 12 distinct orientations
are held, is refused before that with a sentence saying how many more are needed, and is asked again; an
answer the bench cannot read is refused too, never taken as Enter. Through the scripted operator, which
refuses what a prompt's grammar refuses exactly as the terminal does."""

import pytest

import procedures
from bench.log.replay import compare_with_recording, replay_setup
from bench.run.operator import ScriptedOperator
from bench.run.records import Outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import PROFILES_DIR
from fixtures.profile import load_profile
from procedures.imu_calibration.descriptor import MIN_ORIENTATIONS, ImuCalibrationOptions

PROFILE = PROFILES_DIR / "imu_errors.toml"


class Technician:
    """Answers "done" (and, first, a word the bench cannot read) at each orientation's first asking, Enter when
    asked again; Enter at every other prompt."""

    def __init__(self, first_answers=("done",)):
        self.first_answers = first_answers
        self.asked: dict[int, int] = {}

    def __call__(self, prompt):
        if prompt.kind != "orientation":
            return ""
        number = prompt.context["orientation"]
        times = self.asked[number] = self.asked.get(number, 0) + 1
        return self.first_answers[times - 1] if times <= len(self.first_answers) else ""


def run(out, technician, orientations=24, how="careful"):
    operator = ScriptedOperator(technician)
    setup, _ = emulated_setup(procedures.get("imu-calibration"), load_profile(PROFILE), out, seed=3,
                              operator=operator,
                              options=ImuCalibrationOptions(orientations=orientations, emulate_hands=how))
    return execute(setup), operator


@pytest.fixture(scope="module")
def ended_early(tmp_path_factory):
    return run(tmp_path_factory.mktemp("done"), Technician(("asdf", "done")))


def test_done_before_the_minimum_is_refused_with_how_many_more_are_needed(ended_early):
    _, operator = ended_early
    refused = [text for level, text in operator.messages if level == "refused"]
    not_yet = [text for text in refused if text.startswith("The collection cannot end yet")]
    assert not_yet[0] == ("The collection cannot end yet: 11 more distinct orientations are needed for the 12 the "
                          "fit must have; press Enter and turn the unit to a new one, or abort to stop the run.")
    assert not_yet[-1].startswith("The collection cannot end yet: 1 more distinct orientation is needed")
    assert len(not_yet) == MIN_ORIENTATIONS - 1  # orientations 1 to 11: one fewer needed each time


def test_an_answer_the_bench_cannot_read_is_refused_and_asked_again(ended_early):
    _, operator = ended_early
    unreadable = [text for level, text in operator.messages if level == "refused" and "'asdf'" in text]
    assert unreadable[0] == ("The bench cannot read 'asdf' here: type nothing and press Enter when ready to turn "
                             "the unit, or abort to stop the run.")
    assert unreadable[-1].endswith("done (or finish, end, enough) to end the collection, or abort to stop the run.")
    assert len(unreadable) == MIN_ORIENTATIONS  # at every orientation asked, never taken as Enter


def test_done_once_twelve_are_held_ends_the_collection_and_the_fit_uses_them(ended_early):
    result, operator = ended_early
    assert result.outcome is Outcome.PASS, result.result.get("error")
    assert result.result["data"]["orientations_done"] == [str(n) for n in range(1, MIN_ORIENTATIONS)]
    measured = {m.name: m.value for m in result.record.measurements}
    assert measured["imu.orientations"] == MIN_ORIENTATIONS  # the first hold and eleven turned to
    prompt = [p for p in operator.prompts if p.kind == "orientation"][-1]
    assert prompt.context == {"orientation": MIN_ORIENTATIONS, "still_needed": 0}
    assert "enough distinct orientations held: type done (or finish, end, enough) to end the collection" \
        in prompt.text
    assert ("info", "The technician ended the collection after 11 of 24 orientations.") in operator.messages


def test_a_run_ended_with_done_replays_to_its_measurements(ended_early, tmp_path):
    result, _ = ended_early
    setup, recording = replay_setup(result.run_dir / "run.mcap", procedures.get("imu-calibration"), tmp_path)
    replayed = execute(setup)
    assert replayed.outcome is Outcome.PASS
    assert compare_with_recording(replayed.result, recording) == []


def test_the_warning_for_an_orientation_too_close_to_an_old_one_is_shown_to_the_technician(tmp_path):
    result, operator = run(tmp_path, Technician(()), orientations=12, how="alike")
    shown = [text for level, text in operator.messages if level == "warning" and "it counts as the same" in text]
    assert len(shown) == 11  # orientations 2..12: back and forth about one axis
    assert shown[0].startswith("Orientation 2 is ") and shown[0].endswith("turn the unit further next time.")
    assert result.outcome is Outcome.ERROR and "too alike" in result.result["error"]
