"""bench log campaign survives bad logs: each is a row with its reason, and the campaign goes on."""

import json
import os
import shutil

import pytest

import procedures
from bench.cli.app import main
from bench.log import campaign as campaign_module
from bench.log.campaign import campaign, campaign_document, find_logs
from tests.bench.hostile_logs import rewrite
from tests.conftest import DATA

LOGS = DATA / "logs"
SUN, SIX = LOGS / "sun_vector_emulated.mcap", LOGS / "six_position_emulated.mcap"


def _campaign_json(folder, capsys) -> tuple[int, dict, str]:
    code = main(["log", "campaign", str(folder), "--json"])
    out, err = capsys.readouterr()
    return code, json.loads(out) if out.strip() else {}, err


def _with_measurements(change):
    def edit(meta):
        measurements = json.loads(meta["measurements"])
        change(measurements)
        return {**meta, "measurements": json.dumps(measurements)}
    return edit


@pytest.mark.parametrize("change, words", [
    (lambda ms: ms[0].update(value="12.5"), 'value "12.5"'),
    (lambda ms: ms.__setitem__(0, "not a measurement"), '[0] "not a measurement" (expected a JSON object)'),
    (lambda ms: ms[0].update(name=None), "[0].name null"),
    (lambda ms: ms[1].update(value=10 ** 30), "[1].value an integer of 31 digits"),
])
def test_a_log_with_a_hostile_measurement_is_a_row_and_the_campaign_goes_on(tmp_path, capsys, change, words):
    for name in ("a", "b", "c"):
        (tmp_path / name).mkdir()
    shutil.copy(SIX, tmp_path / "a" / "run.mcap")
    shutil.copy(SUN, tmp_path / "c" / "run.mcap")
    bad = rewrite(SIX, tmp_path / "b" / "run.mcap", metadata="result", change_metadata=_with_measurements(change))
    code, doc, err = _campaign_json(tmp_path, capsys)
    assert code == 0, err
    rows = {r["file"]: r for r in doc["runs"]}
    assert rows[str(bad)]["outcome"] == "UNREADABLE"
    assert f"{bad}: the result metadata has" in rows[str(bad)]["note"] and words in rows[str(bad)]["note"]
    assert doc["count"] == 3 and doc["judged"] == 2 and doc["passed"] == 2 and doc["unreadable"] == 1
    assert "six-position" in doc["spread"]


def test_hostile_run_metadata_is_a_row_with_its_reason(tmp_path, capsys):
    shutil.copy(SUN, tmp_path / "good.mcap")
    bad = rewrite(SIX, tmp_path / "bad.mcap", metadata="run",
                  change_metadata=lambda meta: {**meta, "wiring": meta["wiring"].replace('"imu_address": 104',
                                                                                         '"imu_address": 999')})
    code, doc, _ = _campaign_json(tmp_path, capsys)
    assert code == 0
    (row,) = [r for r in doc["runs"] if r["file"] == str(bad)]
    assert row["outcome"] == "UNREADABLE" and "wiring has imu_address 999" in row["note"]


@pytest.mark.parametrize("exc", [RuntimeError("zstd said no"), MemoryError(), PermissionError(13, "denied")])
def test_anything_raised_while_reading_one_log_is_that_logs_row(tmp_path, monkeypatch, exc):
    shutil.copy(SIX, tmp_path / "good.mcap")
    shutil.copy(SIX, tmp_path / "bad.mcap")
    real = campaign_module.summarise

    def summarise(path, lookup=None):
        if str(path).endswith("bad.mcap"):
            raise exc
        return real(path, lookup)

    monkeypatch.setattr(campaign_module, "summarise", summarise)
    rows = {os.path.basename(r.file): r for r in campaign(tmp_path, procedures.key_results, workers=1)}
    assert rows["good.mcap"].outcome == "PASS"
    assert rows["bad.mcap"].outcome == "UNREADABLE"
    if isinstance(exc, PermissionError):
        assert rows["bad.mcap"].note.startswith(f"cannot read {tmp_path / 'bad.mcap'}: permission denied")
    else:
        assert type(exc).__name__ in rows["bad.mcap"].note and "bench log verify" in rows["bad.mcap"].note


def test_a_log_the_user_may_not_read_is_named_as_such(tmp_path, monkeypatch):
    shutil.copy(SIX, tmp_path / "locked.mcap")
    monkeypatch.setattr("bench.log.values.os.access", lambda path, mode: False)  # the tests run as root
    (row,) = campaign(tmp_path, procedures.key_results, workers=1)
    assert row.outcome == "UNREADABLE"
    assert row.note.startswith(f"cannot read {tmp_path / 'locked.mcap'}: permission denied;")


def test_campaign_of_a_file_is_a_usage_error(tmp_path, capsys):
    log = tmp_path / "run.mcap"
    shutil.copy(SIX, log)
    assert main(["log", "campaign", str(log)]) == 2
    err = capsys.readouterr().err
    assert "is not a folder" in err and len(err.strip().splitlines()) == 1
    assert main(["log", "campaign", str(tmp_path / "nowhere")]) == 2
    assert "does not exist" in capsys.readouterr().err


@pytest.fixture
def deep_folder(tmp_path):
    """A folder 1,200 levels deep with a log at the bottom, made and removed one level at a time (pathlib's
    mkdir(parents=True) and shutil.rmtree, which pytest cleans up with, both recurse)."""
    levels = [str(tmp_path / "deep")]
    for _ in range(1200):
        levels.append(levels[-1] + "/d")
    for level in levels:
        os.mkdir(level)
    shutil.copy(SIX, levels[-1] + "/run.mcap")
    yield levels[0]
    os.remove(levels[-1] + "/run.mcap")
    for level in reversed(levels):
        os.rmdir(level)


def test_a_folder_1200_levels_deep_is_walked(deep_folder, capsys):
    code, doc, err = _campaign_json(deep_folder, capsys)
    assert code == 0, err
    assert doc["count"] == 1 and doc["runs"][0]["outcome"] == "PASS"


def test_a_symbolic_link_loop_does_not_hang_the_walk(tmp_path):
    (tmp_path / "a").mkdir()
    shutil.copy(SIX, tmp_path / "a" / "run.mcap")
    os.symlink(tmp_path, tmp_path / "a" / "loop")
    os.symlink(tmp_path / "a", tmp_path / "again")
    files, problems = find_logs(tmp_path)
    assert files == [str(tmp_path / "a" / "run.mcap")] and problems == []


def test_a_folder_that_cannot_be_listed_is_a_row(tmp_path, monkeypatch):
    (tmp_path / "locked").mkdir()
    shutil.copy(SIX, tmp_path / "run.mcap")
    real = os.scandir

    def scandir(path):
        if str(path).endswith("locked"):
            raise PermissionError(13, "Permission denied")
        return real(path)

    monkeypatch.setattr(campaign_module.os, "scandir", scandir)
    rows = campaign(tmp_path, procedures.key_results, workers=1)
    assert [r.outcome for r in rows] == ["PASS", "UNREADABLE"]
    assert rows[1].note == f"cannot list the folder {tmp_path / 'locked'}: Permission denied"
    assert campaign_document(rows, procedures.key_results)["unreadable"] == 1


def test_an_unfinished_log_is_counted_in_the_totals(tmp_path, capsys):
    """Review 13a #14: '2 logs: 1 unit, 0 re-runs, 0 replays (not counted), 0 unreadable' for a cut log and a
    whole one: the unfinished log was counted nowhere."""
    shutil.copy(SIX, tmp_path / "whole.mcap")
    data = SUN.read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[:len(data) // 2])  # the run's process died: no summary, no end
    code, doc, _ = _campaign_json(tmp_path, capsys)
    assert code == 0 and doc["count"] == 2 and doc["unfinished"] == 1 and len(doc["units"]) == 1
    assert main(["log", "campaign", str(tmp_path)]) == 0
    assert "2 logs: 1 unit, 0 re-runs, 0 replays (not counted), 0 unreadable, 1 unfinished" in " ".join(
        capsys.readouterr().out.split())
