"""Long steps show progress, and the end of a run names the cause and the next command (issue 13).

Progress is for the terminal only: it goes through the operator's status line (rewritten in place on a
terminal, plain lines elsewhere) and never into the log or the reports. The per-lamp and per-pose results
are shown as they come. A FAIL the procedure can explain (an uncalibrated magnetometer) ends with the
cause and the next command; a calibrating run reports its two verdicts apart: the calibration written
(where, how good) and the unit as measured (whose outcome stays the exit code's).
"""

import json
from pathlib import Path

import pytest
from mcap.reader import make_reader

import fixtures
import procedures
from bench.config.station import load_station
from bench.reports.terminal import summary_lines
from bench.run.operator import ScriptedOperator
from bench.run.records import Outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup, station_setup
from fixtures import DEFAULT_PROFILE, PROFILES_DIR
from fixtures.profile import load_profile
from procedures.attitude_check.descriptor import AttitudeCheckOptions
from tests.conftest import emulated_run, emulated_sun_run

PROFILE = load_profile(DEFAULT_PROFILE)


def logged_text(run_dir) -> str:
    with open(run_dir / "run.mcap", "rb") as fh:
        return "\n".join(m.data.decode() for _, ch, m in make_reader(fh).iter_messages()
                         if ch.topic in ("/procedure/event", "/operator/prompt"))


def attitude_run(out, operator=None, calibrate=False, calibration=()):
    options = AttitudeCheckOptions(calibrate_magnetometer=calibrate, calibration=tuple(calibration))
    setup, _ = emulated_setup(procedures.get("attitude-check"), PROFILE, out, seed=3, operator=operator,
                              options=options)
    return execute(setup)


@pytest.fixture(scope="module")
def uncalibrated(tmp_path_factory):
    operator = ScriptedOperator([])
    return attitude_run(tmp_path_factory.mktemp("att"), operator), operator


@pytest.fixture(scope="module")
def calibrating(tmp_path_factory):
    return attitude_run(tmp_path_factory.mktemp("cal"), calibrate=True)


def statuses(operator):
    return [text for level, text in operator.messages if level == "status"]


def test_sun_vector_shows_the_dark_frame_and_each_lamp_n_of_n_with_its_result_as_it_comes(tmp_path):
    operator = ScriptedOperator([])
    result, _ = emulated_sun_run(tmp_path, operator=operator)
    shown = statuses(operator)
    lamps = len(result.record.data["lamps"])
    assert [s for s in shown if s.startswith("Dark frame")][0] == \
        "Dark frame: every lamp off, setting 1 of 5 (24 ms ×1)…"
    assert [s for s in shown if s.startswith("Lamp ")] == \
        [f"Lamp {n - 1} ({n} of {lamps}): reading the faces…" for n in range(1, lamps + 1)]  # named as its result
    infos = [text for level, text in operator.messages if level == "info" and text.startswith("Lamp ")]
    assert len(infos) == lamps and infos[0].startswith("Lamp 0: error ")  # the per-lamp result, shown
    log = logged_text(result.run_dir)
    assert "reading the faces" not in log and "Dark frame: every lamp off, setting" not in log  # terminal only


def test_attitude_check_shows_each_pose_n_of_n_and_its_result(uncalibrated):
    result, operator = uncalibrated
    poses = [p["name"] for p in result.record.data["poses"]]
    shown = [s for s in statuses(operator) if s.startswith("Pose ")]
    assert shown == [f"Pose {n} of {len(poses)} ({name}): reading the faces and the magnetometer…"
                     for n, name in enumerate(poses, start=1)]
    solved = [text for level, text in operator.messages if level == "info" and "attitude error" in text]
    assert [t.split(":")[0] for t in solved] == [f"Pose {name}" for name in poses]
    assert "reading the faces and the magnetometer" not in logged_text(result.run_dir)


def test_six_position_shows_each_capture_as_it_fills(tmp_path):
    operator = ScriptedOperator([])
    result, _ = emulated_run(tmp_path, operator=operator, capture_seconds=1.0)
    at_z = [s for s in statuses(operator) if s.startswith("Capturing at +Z up")]
    assert at_z[0] == "Capturing at +Z up: 0 of 1000 samples"  # shown as the capture begins, not a quarter in
    assert at_z[-1] == "Capturing at +Z up: 1000 of 1000 samples" and 3 <= len(at_z) <= 5
    assert "Capturing at +Z up:" not in logged_text(result.run_dir)


def test_an_uncalibrated_attitude_check_names_the_cause_and_the_next_command(uncalibrated):
    result, _ = uncalibrated
    assert result.outcome is Outcome.FAIL
    assert result.advice.cause.startswith("no magnetometer calibration for this unit")
    assert result.advice.next_command.startswith("bench run attitude-check --emulate --calibrate-magnetometer")
    lines = [text for text, _ in summary_lines(result.result, result.advice)]
    assert lines[0].startswith("FAIL: ") and "measurements outside their limits" in lines[0]
    assert lines[1] == f"Cause: {result.advice.cause}." and lines[2].startswith("Next: bench run attitude-check")
    assert lines[3] == (f"Then: bench run attitude-check --emulate --calibration {result.run_dir.parent}/<its run>/"
                        "calibration.json")


def test_a_calibrating_run_reports_the_calibration_written_and_the_unit_as_measured_apart(calibrating):
    result = calibrating
    path = result.run_dir / "calibration.json"
    assert path.exists() and result.outcome is Outcome.FAIL  # judged as measured: the exit code stays FAIL's
    fit = json.loads(path.read_text())["magnetometer_fit"]
    assert result.advice.calibration.startswith(f"magnetometer calibration written to {path}: hard iron")
    assert f"residual {fit['rms_residual_uT']:.2f} µT rms" in result.advice.calibration
    assert result.advice.next_command == f"bench run attitude-check --emulate --calibration {path}"
    (calibration, calibration_style), (verdict, verdict_style) = summary_lines(result.result, result.advice)[:2]
    assert calibration.startswith("Calibration: magnetometer calibration written") and "green" in calibration_style
    assert verdict.startswith("Unit as measured: FAIL") and "red" in verdict_style


def test_the_next_command_judges_the_unit_with_the_calibration_just_written(calibrating, tmp_path):
    again = attitude_run(tmp_path, calibration=[calibrating.run_dir / "calibration.json"])
    assert again.outcome is Outcome.PASS and again.advice is None


def test_a_face_calibrating_sun_vector_run_reports_its_calibration_and_the_next_command(tmp_path):
    result, _ = emulated_sun_run(tmp_path, calibrate_faces=True)
    path = result.run_dir / "calibration.json"
    assert result.advice.calibration.startswith(f"face calibration written to {path}: 6 of 6 faces fitted")
    assert result.advice.next_command == f"bench run sun-vector --emulate --calibration {path}"


def test_a_station_run_names_its_station_file_in_the_next_command(tmp_path):
    station = load_station(Path(fixtures.__file__).parent / "stations" / "emulated.toml", procedures.names(),
                           procedures.station_sections())
    setup, bench = station_setup(procedures.get("attitude-check"), station, tmp_path, operator=ScriptedOperator([]))
    bench.close()
    assert setup.where == f"--station {station.path}"


def test_attitude_check_refuses_pose_foo_and_xyz_and_reads_pose_name_in_any_case(tmp_path):
    operator = ScriptedOperator(["", "pose foo", "xyz", "Pose  TIP-Y-90"])  # setup; then the reference pose
    result = attitude_run(tmp_path, operator)
    refused = [text for level, text in operator.messages if level == "refused"]
    assert [r.split("'")[1] for r in refused] == ["pose foo", "xyz"]
    assert "'pose NAME' to set it in another pose (reference, turn-z-45" in refused[0]
    reference = next(p for p in result.record.data["poses"] if p["name"] == "reference")
    assert reference["attempts"] == 2  # set as tip-y-90 first, found wrong, set again
    placement = next(p for p in operator.prompts if p.kind == "placement")
    assert "\u2212" not in placement.text and "+Z face points up" in placement.text


def test_enter_at_the_sun_vector_setup_prompt_means_ready_and_nothing_else_does(tmp_path):
    operator = ScriptedOperator(["ok", ""])
    result, _ = emulated_sun_run(tmp_path, operator=operator)
    assert result.outcome is Outcome.PASS
    assert [text for level, text in operator.messages if level == "refused"] == [
        "The bench cannot read 'ok' here: type nothing and press Enter when the unit is mounted and the cover "
        "closed, or abort to stop the run."]


def test_uneven_faces_failing_on_nominal_responsivities_point_to_the_face_calibration(tmp_path):
    result, _ = emulated_sun_run(tmp_path, PROFILES_DIR / "uneven_faces.toml", seed=3)
    assert result.outcome is Outcome.FAIL
    assert result.advice.cause.startswith("the faces were judged with their nominal responsivities")
    assert result.advice.next_command == "bench run sun-vector --emulate --profile " + str(
        PROFILES_DIR / "uneven_faces.toml") + " --calibrate-faces"
