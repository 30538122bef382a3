"""Replay: the procedure, drivers included, run again on a log's recorded transactions."""

import json
import shutil
from pathlib import Path

import pytest

import procedures
from bench.log.replay import compare_with_recording, read_recording, replay_setup
from bench.run.operator import ScriptedOperator
from bench.run.records import Outcome
from bench.run.runner import execute
from fixtures.jig import OperatorScript
from tests.conftest import DATA, emulated_run, emulated_sun_run

LOGS = DATA / "logs"
RECORDED = [("six-position", "six_position_emulated.mcap"), ("sun-vector", "sun_vector_emulated.mcap"),
            ("sun-vector", "sun_vector_buspirate_pty.mcap"), ("sun-vector", "sun_vector_slcan_pty.mcap"),
            ("sun-vector", "sun_vector_can_virtual.mcap"), ("attitude-check", "attitude_check_emulated.mcap"),
            # the same emulated runs in the log format of adcs-bench 0.2.0 (data-section CRC, sealed metadata)
            ("six-position", "six_position_emulated_crc.mcap"), ("sun-vector", "sun_vector_emulated_crc.mcap"),
            ("attitude-check", "attitude_check_emulated_crc.mcap")]


def replay(path, procedure, out):
    setup, recording = replay_setup(path, procedures.get(procedure), out)
    result = execute(setup)
    return result, recording


@pytest.mark.parametrize("procedure, name", RECORDED, ids=[n for _, n in RECORDED])
def test_recorded_logs_replay_to_the_same_result(tmp_path, procedure, name):
    result, recording = replay(LOGS / name, procedure, tmp_path)
    assert result.outcome is Outcome.PASS
    assert compare_with_recording(result.result, recording) == []


def test_a_fresh_six_position_run_replays_with_the_same_calibration(tmp_path):
    original, _ = emulated_run(tmp_path / "a", seed=4, script=OperatorScript(bump_during_capture={"+Y up"}))
    result, recording = replay(original.run_dir / "run.mcap", "six-position", tmp_path / "b")
    assert compare_with_recording(result.result, recording) == []
    assert result.result["calibration"] == original.result["calibration"]
    assert (result.run_dir / "calibration.h").read_text().split("*/", 1)[1] == \
        (original.run_dir / "calibration.h").read_text().split("*/", 1)[1]


def test_a_fresh_sun_vector_run_replays_with_the_same_estimates(tmp_path):
    original, _ = emulated_sun_run(tmp_path / "a", seed=4)
    result, _ = replay(original.run_dir / "run.mcap", "sun-vector", tmp_path / "b")
    assert [lamp["estimate_body"] for lamp in result.result["data"]["lamps"]] == \
        [lamp["estimate_body"] for lamp in original.result["data"]["lamps"]]


def test_a_changed_register_sequence_stops_the_replay_naming_the_transaction(tmp_path, monkeypatch):
    from drivers import mpu9250

    real = mpu9250.MPU9250.configure

    def configure_with_an_extra_write(self, config):
        self._write(mpu9250.regs.MAP.INT_ENABLE, 0x01)  # a driver change: one more register written
        real(self, config)

    monkeypatch.setattr(mpu9250.MPU9250, "configure", configure_with_an_extra_write)
    result, _ = replay(LOGS / "six_position_emulated.mcap", "six-position", tmp_path)
    assert result.outcome is Outcome.ERROR
    assert "replay transaction 4: the drivers asked for address 0x68, write [38 01], read 0 bytes" in \
        result.record.error
    assert "the recording holds address 0x68, write [1a 03]" in result.record.error


def test_replay_from_the_command_line(tmp_path, capsys):
    from bench.cli.app import main

    log = tmp_path / "run.mcap"
    shutil.copy(LOGS / "sun_vector_emulated.mcap", log)
    assert main(["run", "sun-vector", "--replay", str(log), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    assert "The replay reproduced all 14 recorded measurements" in capsys.readouterr().out
    assert main(["run", "six-position", "--replay", str(log), "--out", str(tmp_path / "out")]) == 2
    assert "records a 'sun-vector' run" in capsys.readouterr().err
    # a log named on the command line that is not there is a usage error, like a missing --limits file
    assert main(["run", "six-position", "--replay", str(tmp_path / "nope.mcap")]) == 2
    assert "no such log file" in capsys.readouterr().err


def test_the_replayed_log_is_itself_a_complete_log(tmp_path):
    result, _ = replay(LOGS / "sun_vector_emulated.mcap", "sun-vector", tmp_path)
    from bench.log.logfile import verify

    assert verify(result.run_dir / "run.mcap") == []
    run = json.loads((result.run_dir / "result.json").read_text())
    assert run["station"]["name"].startswith("replay of")
    assert Path(result.run_dir).parent == tmp_path


@pytest.mark.parametrize("extra, named", [(["--capture-seconds", "3"], "--capture-seconds"),
                                          (["--seed", "3"], "--seed"), (["--auto"], "--auto"),
                                          (["--serial", "X", "--seed", "2"], "--seed, --serial")])
def test_options_given_with_a_replay_are_refused_not_ignored(tmp_path, capsys, extra, named):
    from bench.cli.app import main

    log = LOGS / "six_position_emulated_crc.mcap"
    assert main(["run", "six-position", "--replay", str(log), "--out", str(tmp_path / "out"), *extra]) == 2
    err = capsys.readouterr().err
    assert "runs the procedure with the options its log recorded" in err and f"leave out {named}" in err
    assert not (tmp_path / "out").exists()  # refused before anything was written


class _CtrlCDuringTheSecondCapture(ScriptedOperator):
    """Enter at every prompt; Ctrl-C once the second position's capture is under way."""

    def __init__(self):
        super().__init__(lambda prompt: "")
        self.capturing = 0

    def status(self, text: str) -> None:
        super().status(text)
        if text.startswith("Capturing"):
            self.capturing += 1
            if self.capturing == 6:
                raise KeyboardInterrupt


def test_a_run_stopped_during_a_capture_replays_to_the_same_stop_not_to_a_divergence(tmp_path, capsys):
    original, _ = emulated_run(tmp_path / "a", seed=3, operator=_CtrlCDuringTheSecondCapture(), capture_seconds=2.0)
    assert original.outcome is Outcome.ABORTED
    result, recording = replay(original.run_dir / "run.mcap", "six-position", tmp_path / "b")
    assert result.outcome is Outcome.ABORTED, result.record.error
    assert "the recorded run was stopped here (Ctrl-C pressed)" in result.record.aborted
    assert compare_with_recording(result.result, recording) == []
    from bench.cli.app import main  # as the other command-line tests of this file

    assert main(["run", "--replay", str(original.run_dir / "run.mcap"), "--out", str(tmp_path / "c")]) == 4
    out = capsys.readouterr().out
    assert "the recording holds no measurement to compare" in out and "reproduced all 0" not in out


def test_a_changed_register_sequence_in_a_stopped_run_is_still_a_divergence(tmp_path, monkeypatch):
    """Only the recording's last few transactions after the stop are taken as the stop: a driver change earlier
    in the stopped run is still named."""
    from drivers import mpu9250

    original, _ = emulated_run(tmp_path / "a", seed=3, operator=_CtrlCDuringTheSecondCapture(), capture_seconds=2.0)
    real = mpu9250.MPU9250.configure

    def configure_with_an_extra_write(self, config):
        self._write(mpu9250.regs.MAP.INT_ENABLE, 0x01)
        real(self, config)

    monkeypatch.setattr(mpu9250.MPU9250, "configure", configure_with_an_extra_write)
    result, _ = replay(original.run_dir / "run.mcap", "six-position", tmp_path / "b")
    assert result.outcome is Outcome.ERROR
    assert "the drivers' register sequence has changed" in result.record.error


def test_a_six_position_replay_logs_the_poses_the_recording_gave(tmp_path):
    """The replayed log keeps the unit's pose per placement (its Foxglove 3D view), taken from the recording."""
    original, _ = emulated_run(tmp_path / "a", seed=4)
    result, recording = replay(original.run_dir / "run.mcap", "six-position", tmp_path / "b")
    again = read_recording(result.run_dir / "run.mcap")
    poses = [s["body_from_lab_quaternion"] for s in recording.messages["/fixture/state"]]
    assert len(poses) == 6 and all(q is not None for q in poses)
    assert [s["body_from_lab_quaternion"] for s in again.messages["/fixture/state"]] == poses
