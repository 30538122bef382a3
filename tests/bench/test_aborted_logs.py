"""A run the technician stops at its first or third prompt leaves a log every `bench log` command reads.

The README promises that an aborted run leaves "a finished log and its reports". Each procedure's result
schema (its log_specs) must therefore accept the partial data of a run stopped before its capture: an
imu-calibration log stopped at its first prompt was once refused by `bench log verify` and `report` as
damaged, because its schema required the capture's summary.
"""

import json

import pytest

from bench.cli import main
from bench.errors import EXIT_ABORTED

# every built-in procedure that asks the technician something before it captures
ASKING_FIRST = ("six-position", "sun-vector", "attitude-check", "mag-calibration", "imu-calibration")


@pytest.mark.parametrize("answers", [0, 2], ids=["at-the-first-prompt", "at-the-third"])
@pytest.mark.parametrize("procedure", ASKING_FIRST)
def test_a_run_aborted_at_a_prompt_verifies_and_reports(procedure, answers, tmp_path, capsys, monkeypatch):
    (tmp_path / "stdin").write_text("\n" * answers)  # the technician answers some prompts, then input ends
    monkeypatch.setattr("sys.stdin", (tmp_path / "stdin").open())
    code = main(["run", procedure, "--emulate", "--out", str(tmp_path)])
    (run_dir,) = [p for p in tmp_path.iterdir() if p.is_dir()]
    outcome = json.loads((run_dir / "result.json").read_text())["outcome"]
    if answers == 0:  # every one of them asks before it captures
        assert (code, outcome) == (EXIT_ABORTED, "ABORTED")
    else:  # a procedure with fewer prompts than answers runs to its end
        assert (code == EXIT_ABORTED) == (outcome == "ABORTED")
    capsys.readouterr()
    assert main(["log", "verify", str(run_dir / "run.mcap")]) == 0, capsys.readouterr().out
    out = tmp_path / "remade"
    assert main(["log", "report", str(run_dir / "run.mcap"), "-o", str(out)]) == 0, capsys.readouterr().out
    assert json.loads((out / "result.json").read_text())["outcome"] == outcome
