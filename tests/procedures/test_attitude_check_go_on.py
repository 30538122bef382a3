"""After five wrong poses the attitude check offers six-position's choice (issue 13, "offer to go on").

retry gives five more placements; skip goes on with the other poses (the skipped one counts as
undetermined, so the run cannot PASS unless the limits allow an undetermined pose); end is the ERROR it
was, naming the poses measured; abort is ABORTED. The poses measured stay in the log and in result.json's
``data.poses_done`` / ``data.poses_skipped``.
"""

import json
import xml.etree.ElementTree as ET

import pytest

import procedures
from bench.errors import LogError
from bench.log.reanalysis import reanalyze
from bench.log.replay import compare_with_recording, replay_setup
from bench.log.values import validate_result_document
from bench.run.operator import ScriptedOperator
from bench.run.records import Outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import DEFAULT_PROFILE
from fixtures.attitude_fixture import default_poses
from fixtures.profile import load_profile
from procedures.attitude_check.descriptor import AttitudeCheckOptions
from tests.procedures.test_attitude_check_run import magnetometer_calibration
from tests.procedures.test_attitude_check_run import topic as logged

PROFILE = load_profile(DEFAULT_PROFILE)
POSES = [p.name for p in default_poses(PROFILE.body_from_fixture)]
WRONG = "pose tip-x-90"  # the emulated fixture sets the unit on its side instead of in the (upright) pose asked


def run(out, answers_for_second_pose, calibration=(), limits=()):
    """Setup and the first pose answered with Enter; the second pose with ``answers_for_second_pose``."""
    operator = ScriptedOperator(["", "", *answers_for_second_pose])
    setup, _ = emulated_setup(procedures.get("attitude-check"), PROFILE, out, seed=3, operator=operator,
                              options=AttitudeCheckOptions(calibration=tuple(calibration)), limit_overrides=limits)
    return execute(setup), operator


@pytest.fixture(scope="module")
def skipped(tmp_path_factory):
    folder = tmp_path_factory.mktemp("skip")
    return run(folder / "runs", [WRONG] * 5 + ["skip"], [magnetometer_calibration(folder / "mag.json")])


def test_five_wrong_poses_ask_to_retry_skip_or_end_with_the_poses_measured(skipped):
    result, operator = skipped
    asked = [p for p in operator.prompts if p.kind == "go_on"]
    assert len(asked) == 1 and asked[0].context == {"pose": POSES[1], "placements": 5}
    assert f"not found in pose {POSES[1]} after 5 placements (poses measured: {POSES[0]})" in asked[0].text
    assert "the skipped one counts as undetermined, so the run fails unless the limits allow one" in asked[0].text
    placements = [p for p in operator.prompts if p.kind == "placement" and p.context["pose"] == POSES[1]]
    assert [p.reask for p in placements][1:] == [f"Pose 2 of {len(POSES)} ({POSES[1]}), attempt {n} of 5"
                                                 for n in range(2, 6)]


def test_a_skipped_pose_is_judged_undetermined_and_the_others_are_measured(skipped):
    result, _ = skipped
    data = result.record.data
    assert data["poses_skipped"] == [POSES[1]]
    assert data["poses_done"] == [POSES[0], *POSES[2:]] == [p["name"] for p in data["poses"]]
    values = {m.name: m for m in result.record.measurements}
    assert f"attitude.error_deg.{POSES[1]}" not in values
    assert all(values[f"attitude.error_deg.{name}"].outcome is Outcome.PASS for name in data["poses_done"])
    assert values["attitude.poses_undetermined"].value == 1 and result.outcome is Outcome.FAIL
    step = next(s for s in result.record.steps if s.name == "pose_2")
    assert step.outcome is Outcome.SKIPPED and "skipped at the technician's choice after 5 placements" in step.message
    assert [e["fields"]["pose"] for e in logged(result.run_dir / "run.mcap", "/procedure/event")
            if e["event"] == "pose_skipped"] == [POSES[1]]


def test_a_skipped_pose_reanalyses_to_the_same_measurements(skipped):
    again = reanalyze(skipped[0].run_dir / "run.mcap", procedures.find)
    assert again.recomputed_outcome == again.logged_outcome == "FAIL"
    assert len(again.rows) == len(skipped[0].record.measurements)
    assert all(row.identical for row in again.rows), [row for row in again.rows if not row.identical]


def test_the_limits_may_allow_a_skipped_pose(tmp_path):
    allow = tmp_path / "allow.toml"
    allow.write_text('["attitude.poses_undetermined"]\nunit = "count"\nhigh = 1\n')
    result, _ = run(tmp_path / "runs", [WRONG] * 5 + ["skip"], [magnetometer_calibration(tmp_path / "mag.json")],
                    [allow])
    assert result.outcome is Outcome.PASS and result.record.data["poses_skipped"] == [POSES[1]]
    assert len(result.record.data["poses"]) == len(POSES) - 1


def test_retry_gives_five_more_placements(tmp_path):
    result, operator = run(tmp_path, [WRONG] * 5 + ["retry", WRONG, ""])
    assert [p.kind for p in operator.prompts].count("go_on") == 1
    second = next(p for p in result.record.data["poses"] if p["name"] == POSES[1])
    assert second["attempts"] == 7 and result.record.data["poses_skipped"] == []
    reasks = [p.reask for p in operator.prompts if p.kind == "placement" and p.context["pose"] == POSES[1]]
    named = f"Pose 2 of {len(POSES)} ({POSES[1]})"
    assert reasks[5:] == [named, f"{named}, attempt 2 of 5"]  # counted afresh after the retry


def test_end_or_enter_is_the_error_it_was_naming_the_poses_measured(tmp_path):
    result, _ = run(tmp_path, [WRONG] * 5 + [""])
    assert result.outcome is Outcome.ERROR
    assert result.record.error == (f"the unit was not found in pose {POSES[1]} after 5 placements (poses "
                                   f"measured: {POSES[0]}): check the fixture and the axis markings on the unit")
    saved = json.loads((result.run_dir / "result.json").read_text())
    assert saved["data"]["poses_done"] == [POSES[0]] and "poses_skipped" not in saved["data"]
    estimates = logged(result.run_dir / "run.mcap", "/attitude/estimate")
    assert [e["pose"] for e in estimates] == [POSES[0]]  # the pose measured stays in the log
    with pytest.raises(LogError) as refused:  # measured, but stopped before its analysis: one sentence
        reanalyze(result.run_dir / "run.mcap", procedures.get)
    assert "ended ERROR before its analysis, so there is nothing to re-analyse" in str(refused.value)
    assert "KeyError" not in str(refused.value)


def test_abort_at_the_choice_ends_the_run_aborted(tmp_path):
    result, _ = run(tmp_path, [WRONG] * 5 + ["abort"])
    assert result.outcome is Outcome.ABORTED
    assert json.loads((result.run_dir / "result.json").read_text())["data"]["poses_done"] == [POSES[0]]


def test_an_unreadable_choice_is_refused_and_asked_again(tmp_path):
    result, operator = run(tmp_path, [WRONG] * 5 + ["maybe", "end"])
    assert result.outcome is Outcome.ERROR
    assert [t for level, t in operator.messages if level == "refused"] == [
        "The bench cannot read 'maybe' here: type retry, skip or end (Enter ends the run), or abort."]


def test_a_fail_on_a_skipped_pose_names_the_cause_and_runs_the_check_again(skipped):
    result, _ = skipped
    assert result.advice.cause == (f"pose {POSES[1]} was skipped at the technician's choice, and a skipped pose "
                                   "counts as undetermined: the unit is passed on all its poses only")
    calibration = result.run_dir.parent.parent / "mag.json"
    assert result.advice.next_command == f"bench run attitude-check --emulate --calibration {calibration}"


def test_the_skipped_pose_is_a_skipped_junit_case_with_its_reason(skipped):
    suite = ET.fromstring((skipped[0].run_dir / "junit.xml").read_text())
    cases = [c for c in suite.iter("testcase") if c.find("skipped") is not None]
    assert [c.get("classname") for c in cases] == ["attitude-check.pose_2"] and suite.get("skipped") == "1"
    assert "skipped at the technician's choice" in cases[0].find("skipped").get("message")


def test_a_run_with_a_skipped_pose_replays_to_the_same_measurements(skipped, tmp_path):
    setup, recording = replay_setup(skipped[0].run_dir / "run.mcap", procedures.get("attitude-check"), tmp_path, None)
    again = execute(setup)
    assert compare_with_recording(again.result, recording) == [] and again.outcome is Outcome.FAIL
    assert again.record.data["poses_skipped"] == [POSES[1]]


def test_a_run_that_ends_in_the_first_pose_says_no_pose_was_measured(tmp_path):
    operator = ScriptedOperator(["", *[WRONG.replace("tip-x-90", "tip-y-90")] * 5, "end"])  # the reference pose
    setup, _ = emulated_setup(procedures.get("attitude-check"), PROFILE, tmp_path, seed=3, operator=operator)
    result = execute(setup)
    assert result.outcome is Outcome.ERROR and "(poses measured: none)" in result.record.error
    assert result.record.data["poses_done"] == []
    assert "Poses done before the run ended: none." in (result.run_dir / "report.html").read_text()


def test_a_hostile_poses_skipped_in_a_log_is_one_sentence_naming_the_field(skipped):
    doc = json.loads((skipped[0].run_dir / "result.json").read_text())
    validate_result_document(doc, "result.json", procedures.get("attitude-check"))
    doc["data"]["poses_skipped"] = 3
    with pytest.raises(LogError, match="poses_skipped"):
        validate_result_document(doc, "result.json", procedures.get("attitude-check"))
