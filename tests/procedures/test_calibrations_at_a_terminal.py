"""`bench run mag-calibration --emulate` and `bench run imu-calibration --emulate` without --auto, at a
technician's terminal (a pty, 100 columns): each prompt answered as a person would (Enter; "done" to end
the imu-calibration's collection, refused until twelve orientations are held), each run finishes with its
calibration file (issue 15, "How it will be checked": "calibrated through the CLI (auto and
interactive)"). The magnetometer's live coverage is a multi-line map redrawn in place ("a 26- or 42-cell map
drawn with rich, and how many samples each holds"), erased when the capture ends."""

import json

from tests.terminal_screen import Terminal

COLUMNS = 100


def shown(term):
    """What the screen shows, its lines (wrapped by rich at the width) joined into one line of words."""
    return " ".join(" ".join(term.screen()).split())


def calibration(tmp_path):
    (run_dir,) = (tmp_path / "runs").iterdir()
    return json.loads((run_dir / "calibration.json").read_text())


def test_an_interactive_mag_calibration_draws_its_coverage_map_in_place_and_writes_the_section(tmp_path):
    term = Terminal(["run", "mag-calibration", "--emulate", "--out", "runs"], tmp_path, columns=COLUMNS)
    term.wait_for("Press Enter, hold the unit still")
    term.wait_for("[abort to stop]")
    term.type("\r")
    term.wait_for("el\\az", count=4)  # the map, drawn a few times
    during = term.screen()
    assert sum(line.startswith("el\\az") for line in during) == 1, "\n".join(during)  # redrawn over itself
    assert any(" cells (" in line and "Enter ends" in line for line in during)
    assert sum(line.startswith(("+90°", "-90°")) for line in during) == 2  # the poles' rows, once each
    assert term.finish(timeout_s=180) == 0, "\n".join(term.screen()[-30:])
    after = term.screen()
    assert not any(line.startswith("el\\az") or "Enter ends" in line for line in after)  # erased at the end
    assert all(len(line) <= COLUMNS for line in after)
    assert "Unit as measured: PASS: every measurement is within its limits." in after
    assert "Calibration: magnetometer written to" in shown(term)
    section = calibration(tmp_path)["magnetometer"]
    assert len(section["matrix"]) == 3 and section["provenance"]["procedure"] == "mag-calibration"


def test_an_interactive_imu_calibration_ended_with_done_writes_both_sections(tmp_path):
    term = Terminal(["run", "imu-calibration", "--emulate", "--out", "runs"], tmp_path, columns=COLUMNS)
    term.wait_for("[abort to stop]")
    term.type("\r")  # the first hold
    term.wait_for("Orientation 1 of 24 (11 more distinct orientations needed)")
    term.wait_for("[abort to stop]", count=2)
    term.type("done\r")  # too soon: refused, and asked again shortly
    term.wait_for("Orientation 1 >")
    term.type("\r")
    for asked in range(3, 40):
        term.wait_for("[abort to stop]", count=asked)
        if "to end the collection here" in shown(term):  # twelve distinct orientations are held
            term.type("done\r")
            break
        term.type("\r")
    assert term.finish(timeout_s=180) == 0, "\n".join(term.screen()[-30:])
    text = shown(term)
    assert ("The collection cannot end yet: 11 more distinct orientations are needed for the 12 the fit must "
            "have;") in text
    assert "Orientation 12 of 24 (enough distinct orientations held: type done (or finish, end, enough)" in text
    assert "The technician ended the collection after 11 of 24 orientations." in text
    document = calibration(tmp_path)
    assert {"accel", "gyro"} <= set(document)
    assert document["gyro"]["provenance"]["procedure"] == "imu-calibration"


def test_at_the_mag_calibration_an_unreadable_answer_is_asked_again_and_abort_stops_the_capture(tmp_path):
    """An answer the bench cannot read is refused and asked again, never taken for Enter: at the first prompt and
    during the capture (where Enter alone ends it); an abort word typed during the capture stops the run, as at a
    prompt, with its log finished."""
    term = Terminal(["run", "mag-calibration", "--emulate", "--out", "runs"], tmp_path, columns=COLUMNS)
    term.wait_for("[abort to stop]")
    term.type("asdf\r")
    term.wait_for("The bench cannot read 'asdf' here")
    term.wait_for("Again >")  # what is typed before the question is shown answers nothing
    term.type("\r")
    term.wait_for("el\\az", count=2)  # the capture runs
    term.type("asdf\r")
    term.wait_for("press Enter alone to end the capture")
    term.wait_for("el\\az", count=4)  # and goes on
    term.type("abort\r")
    assert term.finish(timeout_s=120) == 4, "\n".join(term.screen()[-30:])
    assert "the technician typed 'abort'" in shown(term)
    (run_dir,) = (tmp_path / "runs").iterdir()
    assert json.loads((run_dir / "result.json").read_text())["outcome"] == "ABORTED"
