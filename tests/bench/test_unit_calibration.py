"""One calibration file per unit (issue 15): each section carries its provenance, a run carries the sections of
its --calibration files into its own calibration.json, a file of another unit is refused before the run."""

import json

import numpy as np
import pytest

import procedures
from bench.cli.app import main
from bench.config.unit_calibration import (
    PROVENANCE_KEYS,
    RunStamp,
    carried_sections,
    file_sections,
    stamped,
    with_log_sha256,
)
from bench.errors import ConfigError
from bench.log.logfile import last_message
from bench.run.runner import execute, sha256_of
from bench.run.session import emulated_setup
from fixtures import DEFAULT_PROFILE
from fixtures.profile import load_profile
from procedures.six_position.descriptor import SixPositionOptions

FACES_PROVENANCE = {"procedure": "sun-vector", "run": "20260101T000000Z_sun-vector_EMU-0001", "log_sha256": "ab" * 32,
                    "time": "2026-01-01T00:00:00.000Z", "software_version": "0.2.0", "temperature_c": None}
FACES = {"+X": {"responsivity": 1.25}, "provenance": FACES_PROVENANCE}


def write(path, doc):
    path.write_text(json.dumps(doc), encoding="utf-8")
    return path


def test_a_runs_own_sections_are_stamped_and_a_carried_one_keeps_its_provenance():
    stamp = RunStamp("six-position", "RUN", "2026-02-02T00:00:00.000Z", "9.9")
    out = stamped({"accel": {"matrix": 1, "temperature_c": 24.123456}, "fit_summary": {"x": 1}}, stamp,
                  {"faces": FACES, "accel": {"stale": True, "provenance": {}}})
    assert out["faces"] == FACES  # carried unchanged
    assert out["accel"] == {"matrix": 1, "provenance": {
        "procedure": "six-position", "run": "RUN", "log_sha256": None, "time": "2026-02-02T00:00:00.000Z",
        "software_version": "9.9", "temperature_c": 24.123}}  # the run's own wins; its temperature moves in
    assert out["fit_summary"] == {"x": 1} and "provenance" not in out["fit_summary"]  # no section: left alone
    result = {"procedure": "six-position", "ended": "2026-02-02T00:00:00.000Z", "log": {"sha256": "cd" * 32}}
    filled = with_log_sha256(out, result)
    assert filled["accel"]["provenance"]["log_sha256"] == "cd" * 32  # known once the log is closed
    assert filled["faces"]["provenance"]["log_sha256"] == "ab" * 32  # another run's log
    assert out["accel"]["provenance"]["log_sha256"] is None  # the logged record itself is not changed


def test_a_file_written_before_provenance_gets_one_from_its_run_keys(tmp_path):
    folder = tmp_path / "20250101T000000Z_attitude-check_EMU-0001"
    folder.mkdir()
    old = write(folder / "calibration.json", {
        "magnetometer": {"hard_iron_uT": [1, 2, 3], "soft_iron": np.eye(3).tolist()}, "magnetometer_fit": {},
        "dut": {"serial": "EMU-0001"}, "procedure": "attitude-check", "created": "2025-01-01T00:00:00.000Z",
        "software": {"version": "0.1.0"}, "log": {"file": "run.mcap", "sha256": "ef" * 32}})
    sections = file_sections(old)
    assert list(sections) == ["magnetometer"]  # the fit summary is that run's record, not a section
    assert sections["magnetometer"]["provenance"] == {
        "procedure": "attitude-check", "run": folder.name, "log_sha256": "ef" * 32,
        "time": "2025-01-01T00:00:00.000Z", "software_version": "0.1.0", "temperature_c": None}
    assert sections["magnetometer"]["soft_iron"] == np.eye(3).tolist()  # the old format as it was


def test_a_calibration_of_another_unit_and_a_kind_given_twice_are_refused(tmp_path):
    other = write(tmp_path / "other.json", {"faces": FACES, "dut": {"serial": "EMU-0002"}})
    with pytest.raises(ConfigError) as caught:
        carried_sections([other], "EMU-0001")
    assert str(caught.value) == (f"the calibration file {other} is of the unit EMU-0002, not the unit under test, "
                                 "EMU-0001: give the calibration of this unit")
    a = write(tmp_path / "a.json", {"faces": FACES, "dut": {"serial": "EMU-0001"}})
    b = write(tmp_path / "b.json", {"faces": {**FACES, "+X": {"responsivity": 1.5}}, "dut": {"serial": "EMU-0001"}})
    with pytest.raises(ConfigError, match=f"two --calibration files hold a \"faces\" section \\({a} and {b}\\)"):
        carried_sections([a, b], "EMU-0001")
    same = write(tmp_path / "same.json", {"faces": FACES, "dut": {"serial": "EMU-0001"}})  # word for word: one
    assert carried_sections([a, same], "EMU-0001") == {"faces": FACES}


@pytest.fixture(scope="module")
def carrying_run(tmp_path_factory):
    """A six-position run given a face calibration of the same unit: its calibration.json holds both."""
    root = tmp_path_factory.mktemp("unitfile")
    given = write(root / "faces.json", {"faces": FACES, "dut": {"serial": "EMU-0001"}, "procedure": "sun-vector"})
    setup, _ = emulated_setup(procedures.get("six-position"), load_profile(DEFAULT_PROFILE), root / "runs", seed=4,
                              options=SixPositionOptions(capture_seconds=0.5, calibration=(given,)))
    return root, execute(setup)


def test_a_calibrating_run_writes_its_section_beside_the_carried_ones(carrying_run):
    _, result = carrying_run
    doc = json.loads((result.run_dir / "calibration.json").read_text())
    assert doc["faces"] == FACES
    provenance = doc["accel"]["provenance"]
    assert tuple(provenance) == PROVENANCE_KEYS
    assert provenance["procedure"] == "six-position" and provenance["run"] == result.run_dir.name
    assert provenance["log_sha256"] == sha256_of(result.run_dir / "run.mcap") == doc["log"]["sha256"]
    assert provenance["time"] == doc["created"] and provenance["software_version"] == doc["software"]["version"]
    # the mean die temperature of the six captures (each capture's mean is logged with it)
    captures = [p["temperature_c"] for p in result.result["data"]["positions"]]
    assert provenance["temperature_c"] == pytest.approx(np.mean(captures), abs=1e-3)
    assert "temperature_c" not in doc["accel"]
    header = (result.run_dir / "calibration.h").read_text()
    assert "FACE_CAL_RESPONSIVITY[] = {1.250000000e+00f}" in header and "ACCEL_CAL_MATRIX[3][3]" in header


def test_the_report_remade_from_the_log_writes_the_same_calibration(carrying_run, tmp_path, capsys):
    _, result = carrying_run
    assert last_message(result.run_dir / "run.mcap", "/result")["calibration"]["faces"] == FACES  # logged
    assert main(["log", "report", str(result.run_dir / "run.mcap"), "-o", str(tmp_path)]) == 0
    for name in ("calibration.json", "calibration.h"):
        assert (tmp_path / name).read_text() == (result.run_dir / name).read_text()


def test_a_run_given_another_units_calibration_is_refused_before_it_starts(tmp_path, capsys):
    other = write(tmp_path / "other.json", {"faces": FACES, "dut": {"serial": "EMU-0002"}})
    code = main(["run", "six-position", "--emulate", "--auto", "--calibration", str(other), "--out",
                 str(tmp_path / "runs")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert f"the calibration file {other} is of the unit EMU-0002, not the unit under test, EMU-0001" in err
    assert not (tmp_path / "runs").exists()  # nothing recorded


def test_a_given_section_that_cannot_be_applied_is_refused_before_the_run(tmp_path, capsys):
    broken = write(tmp_path / "broken.json", {"gyro": {"matrix": "I/131", "offset": [0, 0, 0]},
                                              "dut": {"serial": "EMU-0001"}})
    code = main(["run", "six-position", "--emulate", "--auto", "--calibration", str(broken), "--out",
                 str(tmp_path / "runs")])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert f"the --calibration files {broken} hold a section that cannot be applied" in err
    assert not (tmp_path / "runs").exists()


def _section(procedure: str, run: str, **values) -> dict:
    return {**values, "provenance": {**FACES_PROVENANCE, "procedure": procedure, "run": run}}


def test_a_run_that_replaces_the_accel_warns_of_the_sections_fitted_on_the_old_frame(tmp_path, capsys):
    """The unit's file is built by running the procedures in turn: when a later run writes a new accelerometer
    calibration, the carried gyro and magnetometer sections were found against the old one's frame, and the
    technician is told which, from which run, and what to run again (the file itself is still written)."""
    given = write(tmp_path / "given.json", {
        "dut": {"serial": "EMU-0001"},
        "accel": _section("imu-calibration", "RUN-A", matrix=(np.eye(3) / 16384).tolist(), offset=[0.0, 0.0, 0.0]),
        "gyro": _section("imu-calibration", "RUN-A", matrix=(np.eye(3) / 131).tolist(), offset=[0.0, 0.0, 0.0]),
        "magnetometer": _section("mag-calibration", "RUN-M", matrix=np.eye(3).tolist(), hard_iron_uT=[0, 0, 0])})
    assert main(["run", "six-position", "--emulate", "--auto", "--capture-seconds", "0.5", "--calibration",
                 str(given), "--out", str(tmp_path / "runs")]) == 0
    out = "".join(capsys.readouterr().out.split())  # no spaces or line ends: the terminal wraps it anywhere
    (run_dir,) = (tmp_path / "runs").iterdir()
    assert f"Calibration:accelwrittento{run_dir / 'calibration.json'},withgyro,magnetometercarried" in out
    warnings = json.loads((run_dir / "result.json").read_text())["warnings"]
    assert warnings[:3] == [
        "This run's accel section replaces the one carried from the --calibration files (imu-calibration run RUN-A).",
        "The carried gyro section (imu-calibration run RUN-A) was fitted on the accelerometer calibration this run "
        "replaced, so it is on the old frame: run imu-calibration again with this run's calibration.json.",
        "The carried magnetometer section (mag-calibration run RUN-M) was fitted on the accelerometer calibration "
        "this run replaced, so it is on the old frame: run mag-calibration again with this run's calibration.json."]
    doc = json.loads((run_dir / "calibration.json").read_text())
    assert doc["gyro"]["provenance"]["run"] == "RUN-A" and doc["accel"]["provenance"]["run"] == run_dir.name


def test_a_run_that_only_adds_a_section_warns_of_nothing(carrying_run):
    _, result = carrying_run
    assert not [w for w in result.result["warnings"] if "replaces" in w or "old frame" in w]
