"""Reports of a run that ended early say which positions or poses were done and which skipped (issue 13).

The procedure keeps ``data.<items>_done`` and ``data.<items>_skipped`` in its result from the first item on
(six-position its positions, attitude-check its poses); report.md and report.html say them in a sentence
under the steps. A run that went to its end names only the items skipped.
"""

import json

import pytest

from bench.reports.content import items_sentences
from bench.run.operator import ScriptedOperator
from bench.run.records import Outcome
from bench.text_safety import markdown_inline
from tests.conftest import emulated_run
from tests.procedures.test_attitude_check_go_on import POSES, WRONG, run


def reports(run_dir):
    return (run_dir / "report.md").read_text(), (run_dir / "report.html").read_text()


@pytest.fixture(scope="module")
def six_position_skipped_then_error(tmp_path_factory):
    """+Z up captured; -Z up five times found +Y up, then skipped; the rest captured; the solve cannot be made."""
    operator = ScriptedOperator(["", *["+Y up"] * 5, "skip"])
    result, _ = emulated_run(tmp_path_factory.mktemp("six"), operator=operator, capture_seconds=0.5)
    return result


def test_a_six_position_error_report_names_the_positions_captured_and_skipped(six_position_skipped_then_error):
    result = six_position_skipped_then_error
    assert result.outcome is Outcome.ERROR
    data = json.loads((result.run_dir / "result.json").read_text())["data"]
    assert data["positions_skipped"] == ["-Z up"] and data["positions_done"] == [
        "+Z up", "+Y up", "-Y up", "+X up", "-X up"]
    sentence = ("Positions done before the run ended: +Z up, +Y up, -Y up, +X up, -X up (their data are in the "
                "log); positions skipped: -Z up.")
    md, html = reports(result.run_dir)
    assert sentence in html and f"\n{markdown_inline(sentence)}\n" in md


def test_an_ended_attitude_check_report_names_the_poses_measured(tmp_path):
    result, _ = run(tmp_path, [WRONG] * 5 + ["end"])
    assert result.outcome is Outcome.ERROR
    md, html = reports(result.run_dir)
    sentence = f"Poses done before the run ended: {POSES[0]} (their data are in the log)."
    assert sentence in html and f"\n{markdown_inline(sentence)}\n" in md


def test_a_complete_run_names_only_what_was_skipped():
    result = {"outcome": "FAIL", "data": {"poses_done": ["a", "c"], "poses_skipped": ["b"]}}
    assert items_sentences(result) == ["Poses skipped: b."]
    assert items_sentences({"outcome": "PASS", "data": {"poses_done": ["a"], "poses_skipped": []}}) == []


def test_an_early_end_before_any_item_says_none_and_damaged_lists_are_left_out():
    assert items_sentences({"outcome": "ABORTED", "data": {"positions_done": []}}) == [
        "Positions done before the run ended: none."]
    assert items_sentences({"outcome": "ERROR", "data": {"positions_done": "+Z up", "poses_skipped": 3}}) == []
    assert items_sentences({"outcome": "ERROR", "data": None}) == []
