"""Hostile serial numbers through the whole bench: run output, reports, calibration header, bench log.

A serial is typed or scanned by a technician (or read back from a log), so it
is untrusted: it must never reach a terminal raw, break junit.xml, inject HTML
or Markdown, or inject code into the calibration header flight software compiles.
"""

import contextlib
import io
import json
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

import procedures
from bench.cli.app import main
from bench.reports import write_reports

INJECTION = "X */ int injected_by_serial = 1; /*"
TERMINAL = "\x1b[2J\x1b]0;pwned\x07EVIL"
CONTROLS = "A\x01\x02\x7fB"
MARKUP = "[bold red]M[/bold red] <script>alert(1)</script> | `x` *y*"
SERIALS = {"injection": INJECTION, "terminal": TERMINAL, "controls": CONTROLS, "markup": MARKUP}
RAW_CONTROL = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f]")  # anything but tab and newline


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """One emulated run per hostile serial (about 1.5 s each), with what the run printed."""
    done = {}
    root = tmp_path_factory.mktemp("hostile")
    for key, serial in SERIALS.items():
        done[key] = _captured_run(root / key, serial)
    return done


def _captured_run(out: Path, serial: str) -> tuple[Path, str]:
    """``bench run`` in-process, its output captured by hand (capsys is per test, the runs per module)."""
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer), contextlib.redirect_stderr(buffer):
        code = main(["run", "six-position", "--emulate", "--auto", "--seed", "1", "--capture-seconds", "0.2",
                     "--serial", serial, "--out", str(out)])
    assert code == 0, buffer.getvalue()
    (run_dir,) = out.iterdir()
    return run_dir, buffer.getvalue()


@pytest.mark.parametrize("key", list(SERIALS))
def test_the_run_output_holds_no_raw_control_character_and_shows_the_serial_escaped(runs, key):
    _, printed = runs[key]
    assert not RAW_CONTROL.search(printed), repr(RAW_CONTROL.search(printed))
    if key == "terminal":
        assert "\\x1b[2J\\x1b]0;pwned\\x07EVIL" in printed
    if key == "markup":
        assert "[bold red]M[/bold red]" in printed  # shown as typed, never read as rich markup


@pytest.mark.parametrize("key", list(SERIALS))
def test_log_info_and_campaign_print_no_raw_control_character(runs, key, capsys):
    run_dir, _ = runs[key]
    assert main(["log", "info", str(run_dir / "run.mcap")]) == 0
    assert main(["log", "campaign", str(run_dir.parent)]) == 0
    printed = capsys.readouterr().out
    assert not RAW_CONTROL.search(printed), repr(RAW_CONTROL.search(printed))
    if key == "terminal":
        assert printed.count("\\x1b[2J\\x1b]0;pwned\\x07EVIL") >= 2
    if key == "markup":
        assert printed.count("[bold red]M[/bold red]") >= 2


def test_bench_log_verify_reanalyze_and_report_print_no_raw_control_character(runs, capsys):
    run_dir, _ = runs["terminal"]
    assert main(["log", "verify", str(run_dir / "run.mcap")]) == 0
    assert main(["log", "reanalyze", str(run_dir / "run.mcap")]) == 0
    assert main(["log", "report", str(run_dir / "run.mcap")]) == 0
    printed = capsys.readouterr()
    assert not RAW_CONTROL.search(printed.out + printed.err)


def test_an_export_to_a_terminal_shows_logged_text_escaped_and_to_a_pipe_as_it_is(runs, capsys, monkeypatch):
    run_dir, _ = runs["terminal"]
    assert main(["log", "export", str(run_dir / "run.mcap"), "--topic", "/result", "--format", "jsonl"]) == 0
    assert "\\u001b[2J" in capsys.readouterr().out  # JSON escapes it itself
    monkeypatch.setattr(sys.stdout, "isatty", lambda: True)
    assert main(["log", "export", str(run_dir / "run.mcap"), "--topic", "/result"]) == 0
    shown = capsys.readouterr().out
    assert "\\x1b[2J\\x1b]0;pwned\\x07EVIL" in shown and not RAW_CONTROL.search(shown)
    monkeypatch.setattr(sys.stdout, "isatty", lambda: False)
    assert main(["log", "export", str(run_dir / "run.mcap"), "--topic", "/result"]) == 0
    assert TERMINAL in capsys.readouterr().out  # the data itself, for a file or a pipe


@pytest.mark.parametrize("key", list(SERIALS))
def test_junit_xml_is_well_formed_and_keeps_the_serial_visible(runs, key):
    run_dir, _ = runs[key]
    suite = ET.parse(run_dir / "junit.xml").getroot()
    serial = {p.get("name"): p.get("value") for p in suite.iter("property")}["serial"]
    expected = {"controls": "A\\x01\\x02\\x7fB", "terminal": "\\x1b[2J\\x1b]0;pwned\\x07EVIL"}
    assert serial == expected.get(key, SERIALS[key])
    assert not RAW_CONTROL.search((run_dir / "junit.xml").read_text())


def test_the_html_report_cannot_be_given_markup_or_controls(runs):
    run_dir, _ = runs["markup"]
    page = (run_dir / "report.html").read_text()
    assert "<script>" not in page and "&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert not RAW_CONTROL.search((runs["terminal"][0] / "report.html").read_text())


def test_the_markdown_report_escapes_the_serial(runs):
    md = (runs["markup"][0] / "report.md").read_text()
    line = next(li for li in md.splitlines() if li.startswith("- **Unit serial**"))
    assert line == (r"- **Unit serial**: \[bold red\]M\[/bold red\] \<script\>alert(1)\</script\> \| \`x\` "
                    r"\*y\*")
    assert not RAW_CONTROL.search((runs["terminal"][0] / "report.md").read_text())


def c_code_outside_comments_and_strings(source: str) -> str:
    """What a C compiler reads as code: the source without its comments and string literals."""
    code, i = [], 0
    while i < len(source):
        if source.startswith("/*", i):
            end = source.find("*/", i + 2)
            i = len(source) if end < 0 else end + 2
        elif source.startswith("//", i):
            end = source.find("\n", i)
            i = len(source) if end < 0 else end
        elif source[i] == '"':
            i += 1
            while i < len(source) and source[i] != '"':
                i += 2 if source[i] == "\\" else 1
            i += 1
            code.append('""')
        else:
            code.append(source[i])
            i += 1
    return "".join(code)


def test_the_calibration_header_keeps_the_injection_inside_its_string_literal(runs):
    header = (runs["injection"][0] / "calibration.h").read_text()
    assert "injected" not in c_code_outside_comments_and_strings(header)
    assert '#define ACCEL_CAL_SERIAL "X */ int injected_by_serial = 1; /*"' in header
    assert " * unit X __ int injected_by_serial = 1; __, procedure six-position," in header


CHECK_PROGRAM = r"""
#include <stdio.h>
#include "calibration.h"
int main(void) {
    fputs(ACCEL_CAL_SERIAL, stdout);
    return (int)(ACCEL_CAL_MATRIX[0][0] * 0.0f + ACCEL_CAL_OFFSET[0] * 0.0f + ACCEL_CAL_MATRIX_STD_ERROR[0][0] * 0.0f
                 + ACCEL_CAL_OFFSET_STD_ERROR[0] * 0.0f);
}
"""


def compile_and_run(header_folder: Path, tmp_path: Path, *flags: str) -> tuple[bytes, str]:
    """Compile a program that includes the header and prints its serial; return the output and its symbols."""
    cc = shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if cc is None:
        pytest.skip("no C compiler (cc, gcc or clang) on PATH to compile calibration.h with")
    source, program = tmp_path / "check.c", tmp_path / "check"
    source.write_text(CHECK_PROGRAM)
    built = subprocess.run([cc, *flags, "-Wall", "-Werror", "-I", str(header_folder), str(source), "-o",
                            str(program)], capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    symbols = subprocess.run(["nm", str(program)], capture_output=True, text=True).stdout if shutil.which("nm") \
        else ""
    return subprocess.run([str(program)], capture_output=True, check=True).stdout, symbols


@pytest.mark.parametrize("key", list(SERIALS))
def test_the_calibration_header_compiles_clean_and_holds_the_serial_exactly(runs, key, tmp_path):
    out, symbols = compile_and_run(runs[key][0], tmp_path, "-std=c99", "-trigraphs")
    assert out == SERIALS[key].encode()
    assert "injected" not in symbols


def test_a_logged_name_that_looks_like_mathtext_is_drawn_not_parsed(runs, tmp_path):
    """A position key of ``$\\frac{$`` from a (hostile) log used to fail the plot, and with it every report."""
    result = json.loads((runs["markup"][0] / "result.json").read_text())
    for p in result["data"]["positions"]:
        p["key"] = "$\\frac{$ " + p["key"]
    written = write_reports(tmp_path, result, log=runs["markup"][0] / "run.mcap",
                            section=procedures.get("six-position").section)
    assert {p.name for p in written} >= {"report.html", "report.md", "junit.xml"}
    assert "data:image/png;base64," in (tmp_path / "report.html").read_text()
