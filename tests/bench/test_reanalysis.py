"""bench log reanalyze and campaign: today's code on yesterday's samples, and many runs at once."""

import json

import numpy as np
import pytest

import procedures
from bench.cli.app import main
from bench.log.campaign import campaign, campaign_document
from bench.log.reanalysis import reanalyze
from fixtures import PROFILES_DIR
from fixtures.jig import OperatorScript
from tests.conftest import DATA, emulated_run, emulated_sun_run


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("campaign")
    script = OperatorScript(wrong_face_first={"+Y up"}, bump_during_capture={"-Z up"})
    six, _ = emulated_run(root, seed=2, script=script)
    bad, _ = emulated_run(root, profile=PROFILES_DIR / "out_of_spec.toml", seed=3)
    sun, _ = emulated_sun_run(root, seed=2)
    return root, six, bad, sun


def test_reanalysis_of_both_procedures_is_identical(runs):
    _, six, bad, sun = runs
    for run in (six, bad, sun):
        r = reanalyze(run.run_dir / "run.mcap", procedures.find)
        assert not r.outcome_changed and all(row.identical for row in r.rows), r.procedure
        assert len(r.rows) == len(run.record.measurements)


def test_a_changed_analysis_shows_up_as_differences_and_exit_1(runs, monkeypatch, capsys):
    _, six, _, _ = runs
    from bench.analysis import six_position

    real = six_position.sensor_figures

    def drifted(cal, lsb):  # "today's code" reads offsets 100 mg higher
        f = real(cal, lsb)
        return six_position.SensorFigures(f.zero_g_offset_mg + 100.0, f.sensitivity_error_pct, f.cross_axis_pct)

    monkeypatch.setattr(six_position, "sensor_figures", drifted)
    assert main(["log", "reanalyze", str(six.run_dir / "run.mcap")]) == 1
    out = capsys.readouterr().out
    assert "10 of 13 measurements identical" in out and "THE OUTCOME CHANGED" in out


def test_campaign_rows_pass_rate_and_spread(runs):
    root, six, bad, sun = runs
    doc = campaign_document(campaign(root, procedures.key_results, workers=1), procedures.key_results)
    assert doc["count"] == 3 and doc["judged"] == 3 and doc["passed"] == 2
    assert doc["pass_rate"] == pytest.approx(2 / 3)
    z = doc["spread"]["six-position"]["accel.zero_g_offset.z"]
    assert z["n"] == 2 and z["min"] == pytest.approx(55.0, abs=1) and z["max"] == pytest.approx(120.0, abs=1)
    assert doc["spread"]["sun-vector"]["light.rms_error_deg"]["n"] == 1


def test_campaign_names_damaged_and_unfinished_logs(runs, tmp_path, capsys):
    root, six, _, _ = runs
    data = (six.run_dir / "run.mcap").read_bytes()
    (tmp_path / "a").mkdir()
    (tmp_path / "a" / "run.mcap").write_bytes(data[: len(data) // 2])
    (tmp_path / "b").mkdir()
    (tmp_path / "b" / "run.mcap").write_bytes(b"not a log at all")
    (tmp_path / "c").mkdir()
    (tmp_path / "c" / "run.mcap").write_bytes(data)
    assert main(["log", "campaign", str(tmp_path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    outcomes = sorted(r["outcome"] for r in doc["runs"])
    assert outcomes == ["PASS", "UNFINISHED", "UNREADABLE"] and doc["pass_rate"] == 1.0


def test_campaign_uses_every_core_on_many_logs(runs, tmp_path):
    root, six, _, _ = runs
    data = (six.run_dir / "run.mcap").read_bytes()
    for i in range(12):
        (tmp_path / f"run{i}.mcap").write_bytes(data)
    rows = campaign(tmp_path, procedures.key_results, workers=2)
    assert len(rows) == 12 and all(r.outcome == "PASS" for r in rows)


def test_plot_draws_a_field_and_its_limits(runs, tmp_path, capsys):
    _, _, _, sun = runs
    out = tmp_path / "err.png"
    assert main(["log", "plot", str(sun.run_dir / "run.mcap"), "--topic", "/light/estimate", "--field",
                 "error_deg", "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and "(13 points)" in capsys.readouterr().out
    assert main(["log", "plot", str(sun.run_dir / "run.mcap"), "--topic", "/light/estimate", "--field",
                 "nonsense", "-o", str(out)]) == 2  # a usage mistake (review 13a #10)


def test_plot_of_a_vector_field(runs, tmp_path):
    _, six, _, _ = runs
    out = tmp_path / "a.png"
    assert main(["log", "plot", str(six.run_dir / "run.mcap"), "--topic", "/imu/sample", "--field", "accel_g",
                 "-o", str(out)]) == 0
    assert out.stat().st_size > 10_000
    assert np.isfinite(out.stat().st_size)


def test_the_fast_capture_reader_agrees_with_json(runs):
    from bench.log.capture_samples import capture_sample as _capture_sample
    from bench.log.logfile import fast_messages

    checked = 0  # on a log of adcs-bench 0.2, one /imu/sample message per sample
    for _, _, data in fast_messages(DATA / "logs" / "six_position_emulated_crc.mcap", {"/imu/sample"}):
        if b'"phase":"capture"' in data:
            full = json.loads(data)
            fast = _capture_sample(data)
            assert {k: full[k] for k in fast} == fast
            checked += 1
    assert checked > 1000
    assert _capture_sample(b'{"phase":"capture","position":"+Z up","accel_counts":[1,2,3],"sample_time":1.8e9}') \
        == {"phase": "capture", "position": "+Z up", "accel_counts": [1, 2, 3], "sample_time": 1.8e9}


RECORDED_LOGS = sorted(p for p in (DATA / "logs").glob("*.mcap") if not p.name.startswith("record_"))  # record: none


@pytest.mark.parametrize("log", RECORDED_LOGS, ids=[p.name for p in RECORDED_LOGS])
def test_every_recorded_log_of_either_format_reanalyses_to_its_logged_measurements(log):
    r = reanalyze(log, procedures.find)
    assert r.rows and all(row.identical for row in r.rows), [row.name for row in r.rows if not row.identical]
    assert not r.outcome_changed


def test_a_log_of_a_procedure_without_analysis_or_not_installed_says_which_and_what_to_do():
    from bench.errors import ConfigError, LogError

    log = DATA / "logs" / "six_position_emulated_crc.mcap"
    with pytest.raises(LogError, match="a procedure this bench does not have: install the package"):
        reanalyze(log, lambda name: None)
    recorder = procedures.get("record")  # a procedure that records and has no analysis of its own
    # a usage mistake (exit 2): the log is sound, the command is not the one for it
    with pytest.raises(ConfigError, match="which has no analysis to re-run .*'bench log export'"):
        reanalyze(log, lambda name: recorder)
