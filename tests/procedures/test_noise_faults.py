"""The noise procedure's bad input: a capture too short for its τ range, a unit moved during the capture."""

import json

import pytest

import procedures
from bench.cli.app import main
from bench.errors import LogError
from bench.log.logfile import fast_messages, verify
from bench.log.reanalysis import reanalyze
from bench.log.replay import compare_with_recording, replay_setup
from bench.run.records import Outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import DEFAULT_PROFILE
from fixtures.profile import load_profile
from procedures.noise.descriptor import NoiseOptions
from procedures.noise.procedure import Settings
from tests.logged import messages


def run_cli(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize(("argv", "minimum"), [(["--duration", "20"], "27"),
                                                (["--duration", "600", "--max-tau", "100"], "900")])
def test_a_capture_too_short_for_its_tau_range_is_refused_before_it_starts(tmp_path, capsys, argv, minimum):
    code, out, err = run_cli(["run", "noise", "--emulate", "--auto", "--out", tmp_path, *argv], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err + out
    assert f"capture at least {minimum} s" in err
    assert not list(tmp_path.iterdir())  # refused before anything was opened: no run folder


def test_a_tau_range_the_fit_cannot_read_is_refused(tmp_path, capsys):
    code, _, err = run_cli(["run", "noise", "--emulate", "--auto", "--out", tmp_path, "--max-tau", "1"], capsys)
    assert code == 2 and "--max-tau must be at least 3 s" in err


def test_a_missing_calibration_file_is_one_sentence(tmp_path, capsys):
    code, out, err = run_cli(["run", "noise", "--emulate", "--auto", "--out", tmp_path, "--duration", "30",
                              "--calibration", tmp_path / "nowhere.json"], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and "nowhere.json" in err and "Traceback" not in out


def _run(tmp_path, bumps: int, duration_s: float = 30.0):
    setup, _ = emulated_setup(procedures.get("noise"), load_profile(DEFAULT_PROFILE), tmp_path, seed=5,
                              options=NoiseOptions(duration_s=duration_s, emulate_bumps=bumps))
    return execute(setup)


def test_a_knock_during_the_capture_restarts_it_and_the_next_capture_is_used(tmp_path):
    """The knocked capture's samples stay in the log; re-analysis and replay take the accepted one alone."""
    result = _run(tmp_path / "runs", bumps=1)
    assert result.outcome is Outcome.PASS
    capture = result.result["data"]["capture"]
    assert capture["restarts"] == 1 and capture["samples"] == 30_000
    path = result.run_dir / "run.mcap"
    assert all(row.identical for row in reanalyze(path, procedures.find).rows)
    setup, recording = replay_setup(path, procedures.get("noise"), tmp_path / "replays")
    replayed = execute(setup)
    assert replayed.outcome is Outcome.PASS and compare_with_recording(replayed.result, recording) == []
    assert replayed.result["data"]["capture"]["restarts"] == 1


def test_a_unit_moved_in_every_capture_ends_the_run_with_one_sentence(tmp_path):
    result = _run(tmp_path, bumps=Settings().max_restarts + 1)
    assert result.outcome is Outcome.ERROR
    error = result.result["error"]
    assert "moved during every one of 4 captures" in error and "\n" not in error
    assert "noise" not in (result.result.get("calibration") or {})


def _events(path, name):
    return [m for m in _messages(path, "/procedure/event") if m["event"] == name]


def _messages(path, topic):
    return [json.loads(data) for t, _, data in fast_messages(path, {topic})]


def test_a_unit_moved_in_every_capture_leaves_a_finished_log_with_every_capture_in_it(tmp_path):
    """The issue's "Bad input": the run ended with a sentence, the log finished and nothing lost: every spoilt
    capture's samples and its discard are in it, and re-analysis says there is nothing to re-analyse."""
    result = _run(tmp_path, bumps=Settings().max_restarts + 1)
    path = result.run_dir / "run.mcap"
    assert result.outcome is Outcome.ERROR and verify(path, procedures.find) == []
    discarded = _events(path, "capture_discarded")
    assert len(discarded) == 4 and all(e["fields"]["reason"] == "motion" for e in discarded)
    assert len(_events(path, "capture_started")) == 4 and not _events(path, "capture_done")
    noise = sum(s["phase"] == "noise" for s in messages(path, "/imu/sample"))
    assert noise >= 4 * 300  # each knock lands 0.3 s into its capture, and the drains before it are logged
    assert json.loads((result.run_dir / "result.json").read_text())["outcome"] == "ERROR"
    with pytest.raises(LogError, match="ended ERROR before its analysis"):
        reanalyze(path, procedures.find)


class StallOnce:
    """A host that stalls once, for longer than the FIFO holds (36 ms at 1 kHz), before the ``at``-th FIFO
    count read: the FIFO overflows (MPU-9250 register map rev. 1.6, INT_STATUS FIFO_OFLOW_INT)."""

    def __init__(self, bus, clock, at: int):
        self.inner, self.clock, self.at = bus, clock, at
        self.max_read_bytes = bus.max_read_bytes
        self.count_reads = 0

    def transfer(self, address, write, read_length=0):
        if write == b"\x72":  # FIFO_COUNTH
            self.count_reads += 1
            if self.count_reads == self.at:
                self.clock.sleep(0.06)
        return self.inner.transfer(address, write, read_length)

    def close(self):
        pass


def test_a_fifo_overflow_during_the_capture_restarts_it_and_the_run_passes(tmp_path):
    """Samples lost to an overflow would break the unbroken stretch the Allan deviation needs: the capture
    restarts (reason "overflow"), the next one is analysed, and re-analysis and replay agree with it."""
    setup, bench = emulated_setup(procedures.get("noise"), load_profile(DEFAULT_PROFILE), tmp_path / "runs", seed=5,
                                  options=NoiseOptions(duration_s=30.0))
    setup.bus = StallOnce(setup.bus, bench.clock, at=1000)  # 15 ms drains: about 15 s into the run, mid-capture
    result = execute(setup)
    assert result.outcome is Outcome.PASS, result.result.get("error")
    path = result.run_dir / "run.mcap"
    restarted = _events(path, "capture_restarted")
    assert [e["fields"]["reason"] for e in restarted] == ["overflow"]
    assert result.result["data"]["capture"]["restarts"] == 1 and result.result["data"]["capture"]["samples"] == 30_000
    assert all(row.identical for row in reanalyze(path, procedures.find).rows)
