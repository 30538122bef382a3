"""The recorded magnetometer-calibration log (tests/data/logs/mag_calibration_emulated_crc.mcap: the strong soft
iron profile, seed 11) replays through today's drivers to the same measurements, re-analyses to its logged
values, verifies, and remakes its report: a change of the capture loop, of the still-moment detector or of
the fit shows up here."""

import json

import procedures
from bench.cli import main
from bench.log.logfile import summarise, verify
from bench.log.reanalysis import reanalyze
from bench.log.replay import compare_with_recording, replay_setup
from bench.run.records import Outcome
from bench.run.runner import execute
from tests.conftest import DATA

LOG = DATA / "logs" / "mag_calibration_emulated_crc.mcap"
MEASUREMENTS = 9  # eight figures and the field strength against the survey


def test_the_recorded_log_replays_to_the_same_measurements(tmp_path):
    setup, recording = replay_setup(LOG, procedures.get("mag-calibration"), tmp_path)
    result = execute(setup)
    assert result.outcome is Outcome.PASS
    assert len(recording.messages["/measurement"]) == MEASUREMENTS
    assert compare_with_recording(result.result, recording) == []


def test_the_recorded_log_reanalyses_and_verifies():
    again = reanalyze(LOG, procedures.find)
    assert len(again.rows) == MEASUREMENTS and all(row.identical for row in again.rows)
    assert again.recomputed_outcome == again.logged_outcome == "PASS"
    assert verify(LOG, procedures.find) == []


def test_the_report_is_remade_from_the_log(tmp_path, capsys):
    assert main(["log", "report", str(LOG), "-o", str(tmp_path)]) == 0
    report = (tmp_path / "report.md").read_text()
    assert r"### Correction: calibrated\_uT = matrix · (m − hard\_iron\_uT)" in report  # markdown-escaped
    assert "Field samples per cell (42 cells)" in report
    data = json.loads((tmp_path / "result.json").read_text())["data"]
    assert data["fit"]["cells"] == 42 and sum(data["fit"]["cell_counts"]) == data["capture"]["field_samples"]
    # laid out as the live map is: a row per band of elevation, north to south, each cell's count once
    table = report.split("Field samples per cell (42 cells)")[1].split("\n\n")[1].splitlines()[2:]
    assert [row.split("|")[1].strip() for row in table] == ["+90°", "+58°", "+54°", "+31°", "+18°", "+0°", "-18°",
                                                            "-31°", "-54°", "-58°", "-90°"]
    shown = [int(cell) for row in table for cell in row.split("|")[2:-1] if cell.strip()]
    assert sorted(shown) == sorted(data["fit"]["cell_counts"])


def test_the_log_holds_the_imu_and_magnetometer_samples():
    counts = {t.topic: t.messages for t in summarise(LOG).topics}
    assert {"/imu/sample", "/mag/sample", "/operator/prompt"} <= set(counts)
    assert counts["/mag/sample"] > 5000 and counts["/measurement"] == MEASUREMENTS
