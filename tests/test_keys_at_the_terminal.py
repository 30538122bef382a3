"""Keys at the technician's terminal (issue 13, review 13a #1, #3, #4): what is typed ahead answers nothing.

Keys pressed while a step runs were read as the answers to the next prompts (two stray Enters confirmed
positions 2 and 3 unseen) and their echo broke the status line. Now pending input is discarded before each
prompt, keys are not echoed while a step runs (echo is back at every prompt), and an abort at the serial
prompt, before the run starts, is on a line of its own and labelled as inside a run.
"""

import re
import termios
import time
from types import SimpleNamespace

import procedures
from bench.run.operator import STATUS_MARGIN, ScriptedOperator
from bench.run.session import emulated_setup
from fixtures import DEFAULT_PROFILE
from fixtures.profile import load_profile
from procedures.record.descriptor import RecordOptions
from tests.terminal_screen import ROOT, Terminal


def _echo_on(term: Terminal) -> bool:
    return bool(termios.tcgetattr(term.fd)[3] & termios.ECHO)  # the master reports the pty's settings


def test_keys_typed_during_a_capture_neither_answer_the_next_prompt_nor_break_the_status_line(tmp_path):
    term = Terminal(["run", "six-position", "--emulate", "--out", "runs", "--capture-seconds", "2"], tmp_path)
    term.wait_for("[abort to stop]")
    term.type("\r")
    term.wait_for("Capturing at +Z up:")
    assert not _echo_on(term)  # a step runs: keys are not echoed
    term.type("\r\r")  # typed ahead, during the capture
    term.wait_for("[abort to stop]", count=2)  # position 2 is asked
    time.sleep(1.5)
    assert _echo_on(term)  # at a prompt the technician sees what they type
    assert "-Z up confirmed" not in term.text()  # the typed-ahead Enters were not taken as its answer
    term.type("\x03")
    assert term.finish() == 4
    lines = term.screen()
    assert not any("Capturing at" in line for line in lines), "\n".join(lines)  # no broken status lines left


def test_ctrl_c_at_the_serial_prompt_is_an_abort_on_a_line_of_its_own(tmp_path):
    profile = (ROOT / "fixtures/profiles/default.toml").read_text()
    (tmp_path / "noserial.toml").write_text(profile.replace('serial = "EMU-0001"', ""))
    term = Terminal(["run", "six-position", "--emulate", "--profile", "noserial.toml", "--out", "runs"], tmp_path)
    term.wait_for("serial number")
    term.wait_for(">")
    term.type("\x03")
    assert term.finish() == 4
    lines = term.screen()
    assert "ABORTED: Ctrl-C pressed before the run started; nothing was recorded." in lines, "\n".join(lines)
    assert not any(">" in line and "ABORTED" in line for line in lines)


def test_standard_input_closed_at_the_serial_prompt_is_an_abort_labelled_as_inside_a_run(tmp_path):
    profile = (ROOT / "fixtures/profiles/default.toml").read_text()
    (tmp_path / "noserial.toml").write_text(profile.replace('serial = "EMU-0001"', ""))
    term = Terminal(["run", "six-position", "--emulate", "--profile", "noserial.toml", "--out", "runs"], tmp_path,
                    closed_stdin=True)
    assert term.finish() == 4
    lines = term.screen()
    start = next(i for i, line in enumerate(lines) if "ABORTED" in line)
    assert lines[start].startswith("ABORTED: standard input closed"), "\n".join(lines)  # not "error:"
    assert "nothing was recorded." in " ".join(lines[start:])
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def test_records_status_line_keeps_every_field_within_80_columns(tmp_path):
    """Review 13a #4: at 80 columns the status line lost its 'light N' field (cut at width - 1)."""
    operator = ScriptedOperator([])
    setup, _ = emulated_setup(procedures.get("record"), load_profile(DEFAULT_PROFILE), tmp_path, seed=2,
                              operator=operator, options=RecordOptions(duration_s=60.0))
    setup.procedure.counts.update(imu=13000, mag=1300, light=130)  # 13 s into a 60 s recording, as reviewed
    setup.procedure.drain_interval_s = 0.05  # as connect would have chosen it
    setup.procedure._status(SimpleNamespace(operator=operator), 13.0, 1000.0)
    shown = [text for level, text in operator.messages if level == "status"]
    assert len(shown) == 1 and re.search(r"light 130$", shown[0]), shown
    assert len("  " + shown[0]) <= 80 - STATUS_MARGIN  # the operator's indent, and room for an echoed ^C
