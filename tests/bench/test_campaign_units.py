"""bench log campaign counts units, not logs: replays and re-runs are recognised, one result per unit."""

import hashlib
import json
import re
import shutil

import pytest
from rich.cells import cell_len

import procedures
from bench.cli.app import main
from bench.log.campaign import campaign
from bench.log.logfile import read_metadata
from bench.reports.campaign_view import fold
from bench.run.operator import ScriptedOperator
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import PROFILES_DIR
from fixtures.profile import load_profile
from procedures.six_position.descriptor import SixPositionOptions
from tests.conftest import DATA

SIX = DATA / "logs" / "six_position_emulated.mcap"


def _six_position(out, serial, answers=None, seed=5):
    setup, _ = emulated_setup(procedures.get("six-position"), load_profile(PROFILES_DIR / "default.toml"), out,
                              seed=seed, serial=serial, operator=None if answers is None else ScriptedOperator(answers),
                              options=SixPositionOptions(capture_seconds=0.5))
    return execute(setup)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """EMU-0001 recorded, replayed and run again (it passes each time); EMU-0002 stopped at its first
    position; EMU-0003 failing its limits once, then passing."""
    root = tmp_path_factory.mktemp("campaign")
    (root / "recorded").mkdir()
    shutil.copy(SIX, root / "recorded" / "run.mcap")
    assert main(["run", "six-position", "--replay", str(root / "recorded" / "run.mcap"), "--out", str(root),
                 "--quiet"]) == 0
    _six_position(root, "EMU-0001")
    _six_position(root, "EMU-0002", answers=["abort"])
    tight = root / "tight.toml"
    tight.write_text('["accel.zero_g_offset.x"]\nunit = "mg"\nhigh = 1.0\n')
    setup, _ = emulated_setup(procedures.get("six-position"), load_profile(PROFILES_DIR / "default.toml"), root,
                              seed=6, serial="EMU-0003", options=SixPositionOptions(capture_seconds=0.5),
                              limit_overrides=[tight])
    assert execute(setup).outcome.value == "FAIL"
    _six_position(root, "EMU-0003", seed=7)
    return root


def _doc(folder, capsys):
    assert main(["log", "campaign", str(folder), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_a_replay_is_named_as_the_replay_of_its_run_and_counted_for_nothing(folder, capsys):
    doc = _doc(folder, capsys)
    assert doc["count"] == 6 and doc["replays"] == 1
    (replay,) = [r for r in doc["runs"] if r["replay_of"]]
    assert replay["replay_of"] == str(folder / "recorded" / "run.mcap") and replay["run"] == "replay of 1"
    runs = sorted(r["run"] for r in doc["runs"] if r["serial"] == "EMU-0001" and not r["replay_of"])
    assert runs == ["1 of 2", "2 of 2"]
    units = {u["serial"]: u for u in doc["units"]}
    assert sorted(units) == ["EMU-0001", "EMU-0002", "EMU-0003"]  # no EMU-0001-2: a replay is no new unit
    assert units["EMU-0001"]["runs"] == 2 and units["EMU-0001"]["replays"] == 1


def test_the_pass_rate_and_the_spread_take_one_result_per_unit(folder, capsys):
    doc = _doc(folder, capsys)
    units = {u["serial"]: u for u in doc["units"]}
    assert units["EMU-0003"]["first_outcome"] == "FAIL" and units["EMU-0003"]["latest_outcome"] == "PASS"
    assert units["EMU-0002"]["latest_outcome"] is None  # stopped before it was judged
    assert (doc["judged"], doc["passed"], doc["pass_rate"]) == (2, 2, 1.0)  # EMU-0001 and EMU-0003, latest
    assert (doc["first_pass_passed"], doc["first_pass_yield"]) == (1, pytest.approx(1 / 3))
    spread = doc["spread"]["six-position"]["accel.zero_g_offset.x"]
    assert spread["n"] == 2  # two judged units, not five judged logs
    latest = [r for r in doc["runs"] if r["file"] in (units["EMU-0001"]["latest_file"],
                                                       units["EMU-0003"]["latest_file"])]
    assert spread["mean"] == pytest.approx(sum(r["results"]["accel.zero_g_offset.x"] for r in latest) / 2)


def test_error_and_aborted_rows_give_their_reason(folder, capsys):
    doc = _doc(folder, capsys)
    (aborted,) = [r for r in doc["runs"] if r["outcome"] == "ABORTED"]
    assert aborted["note"] == "the technician typed 'abort'"


def test_the_campaign_is_readable_at_80_columns(folder, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "80")
    assert main(["log", "campaign", str(folder)]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert max(cell_len(line) for line in lines) <= 80
    assert "EMU-0001-2" not in out
    rows = {r.file: r for r in campaign(folder, procedures.key_results, workers=1)}
    for r in rows.values():  # every key result whole on one line: "offset.x 25.008 mg"
        for name in r.results:
            label = name.split(".", 1)[1].replace("zero_g_", "").replace("sensitivity_error", "sens")
            label = label.replace("max_position_", "max_")
            assert re.search(rf"(^|\s){re.escape(label)} -?\d[\d.]* (mg|%)(\s|$)", out, re.M), label
    assert re.search(r"^EMU-0001 +six-position .* PASS +replay of run 1$", out, re.M)
    assert "the technician typed 'abort'" in out
    assert "Latest result per unit: 2 of 2 judged units passed (100 %)" in out
    assert "First-pass yield: 1 of 3 units passed on their first run (33 %)" in out


def test_fold_keeps_items_whole():
    assert fold(["aaaa 1", "bb 2", "c 3"], 12) == ["aaaa 1", "bb 2   c 3"]
    assert fold(["x" * 30, "y"], 10) == ["x" * 30, "y"]


def test_a_replays_log_names_the_log_it_replays_by_path_and_content(folder, capsys):
    doc = _doc(folder, capsys)
    (replay,) = [r for r in doc["runs"] if r["replay_of"]]
    run = read_metadata(replay["file"])["run"]
    recorded = folder / "recorded" / "run.mcap"
    assert run["replay_of"] == str(recorded)
    assert run["replay_of_sha256"] == hashlib.sha256(recorded.read_bytes()).hexdigest()
    assert run["start_time"] == replay["start_time"] == read_metadata(recorded)["run"]["start_time"]
