"""The technician's terminal, 80 columns wide, through a pseudo-terminal (issue 13).

What a person at the prompts sees: an unreadable answer refused and asked again shortly, the status line
rewritten without leftovers, Ctrl-C's abort on a line of its own (never ``^CABORTED``), and the sentence for a
closed standard input whole; `bench simulate attitude` shows progress on stderr and nothing of it on stdout.
"""

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.terminal_screen import ROOT, Terminal

ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def test_an_interactive_six_position_run_at_80_columns(tmp_path):
    term = Terminal(["run", "six-position", "--emulate", "--out", "runs", "--capture-seconds", "0.5"], tmp_path)
    term.wait_for("[abort to stop]")
    term.type("asdf\r")
    term.wait_for("Position 1 of 6 (+Z up) >")
    term.type("\r")
    term.wait_for("[abort to stop]", count=2)  # position 2 asked: position 1 was captured
    term.type("\x03")  # Ctrl-C, as the tty driver sends it
    assert term.finish() == 4
    lines = term.screen()
    assert sum("The bench cannot read 'asdf' here" in line for line in lines) == 1
    assert sum("Set the unit on the jig with its +Z axis" in line for line in lines) == 1  # not reprinted whole
    assert "ABORTED: Ctrl-C pressed." in lines and not any("^CABORTED" in line for line in lines), "\n".join(lines)
    confirmed = [line for line in lines if "+Z up confirmed" in line]
    assert len(confirmed) == 1 and re.fullmatch(r"\+Z up confirmed \(tilt \d+\.\d°\)\.", confirmed[0])
    assert not any("waiting for stillness" in line or "Capturing at" in line for line in lines)  # erased
    assert all(len(line) <= 80 for line in lines)


def test_standard_input_closed_at_a_terminal_gives_one_whole_sentence(tmp_path):
    term = Terminal(["run", "six-position", "--emulate", "--out", "runs"], tmp_path, closed_stdin=True)
    assert term.finish() == 4
    lines = term.screen()
    start = next(i for i, line in enumerate(lines) if "ABORTED" in line)
    assert lines[start].startswith("ABORTED: standard input closed")  # on a line of its own
    sentence = " ".join(lines[start:start + 3])
    assert ("ABORTED: standard input closed while the bench was waiting for the technician's answer." in sentence)


def test_simulate_attitude_shows_progress_on_stderr_and_keeps_stdout_as_it_was(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "bench", "simulate", "attitude", "--duration", "20", "--out",
                           str(tmp_path)], capture_output=True, text=True, env=ENV, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr.splitlines()[0] == "simulating 1 run of 20 s: 0 of 20 s simulated"
    assert "writing the log and the reports" in proc.stderr
    assert "simulat" not in proc.stdout.split("Attitude study")[0]  # stdout: the table and the files, as before
    (folder,) = Path(tmp_path).glob("*simulate-attitude*")
    assert "simulating 1 run" not in (folder / "report.md").read_text()


def test_simulate_attitude_at_a_terminal_draws_a_progress_bar_that_goes_away(tmp_path):
    term = Terminal(["simulate", "attitude", "--duration", "20", "--out", "out"], tmp_path)
    assert term.finish() == 0
    assert "simulating 1 run of 20 s" in term.text()  # it was shown
    assert not any("simulating 1 run" in line for line in term.screen())  # and erased when done


def test_ctrl_c_during_a_capture_erases_the_status_line_and_prints_the_abort_on_a_line_of_its_own(tmp_path):
    term = Terminal(["run", "six-position", "--emulate", "--out", "runs", "--capture-seconds", "60"], tmp_path)
    term.wait_for("[abort to stop]")
    term.type("\r")
    term.wait_for("Capturing at +Z up:")  # the status line is up
    term.type("\x03")
    assert term.finish() == 4
    lines = term.screen()
    assert "ABORTED: Ctrl-C pressed." in lines, "\n".join(lines)
    assert not any("^C" in line or "Capturing at" in line for line in lines)  # the status line, ^C and all, gone


@pytest.mark.parametrize("when", ["at the first prompt", "during a capture"])
def test_a_terminal_closed_mid_run_ends_it_aborted_by_sighup_with_the_exit_code_of_its_verdict(tmp_path, when):
    # before: the run was ABORTED in result.json, but ending the prompt's line on the hung-up terminal raised EIO
    # and the bench exited 3 (an internal error), against the verdict it had written
    term = Terminal(["run", "six-position", "--emulate", "--serial", "SN1", "--out", "runs"], tmp_path)
    term.wait_for("[abort to stop]")
    if when == "during a capture":
        term.type("\r")
        term.wait_for("Capturing at +Z up:")
    assert term.hang_up() == 4
    (folder,) = (tmp_path / "runs").glob("*/")
    result = json.loads((folder / "result.json").read_text())
    assert result["outcome"] == "ABORTED" and "SIGHUP" in result["aborted"], result.get("aborted")
    verify = subprocess.run([sys.executable, "-m", "bench", "log", "verify", str(folder / "run.mcap")], env=ENV,
                            capture_output=True, text=True, timeout=120)
    assert verify.returncode == 0, verify.stdout + verify.stderr
    assert not (folder / "traceback.txt").exists()
