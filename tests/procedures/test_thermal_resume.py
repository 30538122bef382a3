"""bench run thermal --resume LOG: a run interrupted after three of its five set points (the chamber's sensor
broke) is continued by a new run from the fourth; the new log names the one it resumed and re-analyses and
replays alone. A log that is not a thermal run's, or has nothing left to do, is refused in one sentence."""

from pathlib import Path

import pytest

import procedures
from bench.errors import BenchError, ConfigError
from bench.log.logfile import iter_topic
from bench.log.reanalysis import reanalyze
from bench.log.replay import compare_with_recording, replay_setup
from bench.run.advice import RunPlace
from bench.run.records import Outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import DEFAULT_PROFILE
from fixtures.profile import load_profile
from procedures.thermal.descriptor import ThermalOptions
from tests.procedures.thermal_interruption import run_broken_at_the_fourth_set_point

PROFILE = Path(__file__).parents[1] / "data" / "thermal_unit.toml"
DESCRIPTOR = procedures.get("thermal")


def _setup(root, **options):
    return emulated_setup(DESCRIPTOR, load_profile(PROFILE), root, seed=4, options=ThermalOptions(**options))


@pytest.fixture(scope="module")
def interrupted_and_resumed(tmp_path_factory):
    root = tmp_path_factory.mktemp("resume")
    setup, bench = _setup(root / "first", setpoints="0,20,40")
    first = run_broken_at_the_fourth_set_point(setup, bench)
    setup, _ = _setup(root / "second", resume=str(first.run_dir / "run.mcap"))
    second = execute(setup)
    assert second.outcome is Outcome.PASS, second.result.get("error")
    return root, first, second


def test_the_resumed_run_continues_from_the_last_completed_set_point(interrupted_and_resumed):
    _, first, second = interrupted_and_resumed
    before, after = first.result["data"]["setpoints"], second.result["data"]["setpoints"]
    assert after[:3] == before and [p["index"] for p in after] == [0, 1, 2, 3, 4]
    assert [(p["set_point_c"], p["leg"]) for p in after[3:]] == [(20, "down"), (0, "down")]
    assert second.result["data"]["resumed_from"] == str(first.run_dir / "run.mcap")
    steps = [s["name"] for s in second.result["steps"]]
    assert "setpoint-1" not in steps and {"setpoint-4", "setpoint-5", "fit"} <= set(steps)
    events = [m["event"] for _, m in iter_topic(second.run_dir / "run.mcap", "/procedure/event")]
    assert "resumed" in events and events.count("setpoint_done") == 5
    assert len(second.record.measurements) > 30 and "temperature" in second.record.calibration


def test_the_resumed_log_reanalyses_and_replays_alone(interrupted_and_resumed):
    root, _, second = interrupted_and_resumed
    path = second.run_dir / "run.mcap"
    again = reanalyze(path, procedures.find)
    assert again.rows and all(row.identical for row in again.rows)
    setup, recording = replay_setup(path, DESCRIPTOR, root / "replays")
    replayed = execute(setup)
    assert replayed.outcome is Outcome.PASS and compare_with_recording(replayed.result, recording) == []


def test_a_completed_run_or_another_procedures_log_is_refused(interrupted_and_resumed, tmp_path):
    _, _, second = interrupted_and_resumed
    with pytest.raises(ConfigError, match="completed all 5 set points; nothing is left to resume"):
        _setup(tmp_path, resume=str(second.run_dir / "run.mcap"))
    other, _ = emulated_setup(procedures.get("six-position"), load_profile(DEFAULT_PROFILE), tmp_path / "six",
                              seed=1)
    log = execute(other).run_dir / "run.mcap"
    with pytest.raises(ConfigError, match="a log of 'six-position', not of a thermal run"):
        _setup(tmp_path, resume=str(log))
    with pytest.raises(BenchError):
        _setup(tmp_path, resume=str(tmp_path / "missing.mcap"))
    with pytest.raises(ConfigError, match="not both"):
        DESCRIPTOR.check(ThermalOptions(setpoints="0,20,40", resume=str(log)))


def test_the_advice_says_how_to_continue_or_where_the_coefficients_went(interrupted_and_resumed):
    _, first, second = interrupted_and_resumed
    procedure = _setup(first.run_dir.parent / "advice")[0].procedure
    told = procedure.advice(first.result, RunPlace("--emulate", first.run_dir))
    assert told.next_command == f"bench run thermal --emulate --resume {first.run_dir / 'run.mcap'}"
    told = procedure.advice(second.result, RunPlace("--emulate", second.run_dir))
    assert str(second.run_dir / "calibration.json") in told.calibration and not told.next_command
