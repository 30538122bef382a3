"""Issue 13, "Tables and help", the options: one spelling of the output folder everywhere, help pages that
say what to type, the procedure name of a replay taken from its log, a wrong name refused at once."""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import procedures
from bench.cli.app import _build_parser, main
from bench.cli.parsers import OUTPUT_FLAGS, known_topics
from bench.cli.procedure_options import flags
from bench.log.schema import ALL_TOPICS

LOGS = Path(__file__).resolve().parents[1] / "data" / "logs"
ROOT = Path(__file__).resolve().parents[2]
LOG_COMMANDS = ("info", "verify", "recover", "report", "export", "plot", "reanalyze", "campaign")


def _parsers(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()):
    """Every (command words, parser) of the command line, the top one included."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, child in action.choices.items():
                yield from _parsers(child, (*path, name))


def _help(capsys, monkeypatch, argv: list[str], width: int = 100) -> str:
    monkeypatch.setenv("COLUMNS", str(width))
    with pytest.raises(SystemExit) as stopped:
        main([*argv, "--help"])
    assert stopped.value.code == 0
    return capsys.readouterr().out


def test_every_output_option_takes_all_three_spellings():
    found = []
    for path, parser in _parsers(_build_parser()):
        for action in parser._actions:
            if action.dest in ("out", "output"):
                found.append(path)
                assert tuple(action.option_strings) == OUTPUT_FLAGS, (path, action.option_strings)
    commands = {p[0] if p[0] != "log" else " ".join(p) for p in found}
    assert {"run", "record", "simulate", "log recover", "log report", "log export", "log plot"} <= commands


@pytest.mark.parametrize("flag", OUTPUT_FLAGS)
def test_a_record_run_files_its_folder_under_any_spelling(tmp_path, capsys, flag):
    assert main(["record", "--emulate", "--auto", "--quiet", "--duration", "0.2", "--seed", "1",
                 flag, str(tmp_path / "runs")]) == 0
    assert len(list((tmp_path / "runs").glob("*/run.mcap"))) == 1


@pytest.mark.parametrize("flag", ["--out", "--output", "-o"])
def test_a_log_command_writes_where_any_spelling_says(tmp_path, capsys, flag):
    out = tmp_path / "events.csv"
    assert main(["log", "export", str(LOGS / "sun_vector_emulated.mcap"), "--topic", "/procedure/event",
                 flag, str(out)]) == 0
    assert out.read_text().startswith("log_time_ns,")


@pytest.mark.parametrize("command", LOG_COMMANDS)
def test_every_log_help_page_has_a_description(capsys, monkeypatch, command):
    parser = dict(_parsers(_build_parser()))[("log", command)]
    assert parser.description and len(parser.description) > 20
    assert parser.description in " ".join(_help(capsys, monkeypatch, ["log", command]).split())


@pytest.mark.parametrize("command", ["export", "plot"])
def test_log_help_lists_the_topics_of_the_log_schema(capsys, monkeypatch, command):
    text = " ".join(_help(capsys, monkeypatch, ["log", command]).split())
    assert len(known_topics()) >= len(ALL_TOPICS)
    assert all(topic in text for topic in known_topics(procedures.all())), text
    # review 13a #16: the Foxglove topics every log has, and those the procedures' log specs add
    assert all(topic in text for topic in ("/foxglove/log", "/foxglove/unit_pose", "/foxglove/sun_vectors")), text


def test_export_help_lists_its_formats(capsys, monkeypatch):
    assert "--format {csv,jsonl}" in _help(capsys, monkeypatch, ["log", "export"])


def test_run_help_lists_every_procedure_with_its_line(capsys, monkeypatch):
    text = " ".join(_help(capsys, monkeypatch, ["run"], width=200).split())
    for d in procedures.all():
        assert f"{d.name} {d.summary}" in text


def test_no_metavar_is_an_upper_cased_field_name():
    """argparse's own metavar is the field's name in capitals (CAPTURE_SECONDS): every option names its own."""
    for path, parser in _parsers(_build_parser()):
        usage = parser.format_usage()
        assert not re.search(r"\b[A-Z]+_[A-Z_]+\b", usage), (path, usage)
        for action in parser._actions:
            if action.option_strings and action.nargs != 0:
                assert action.metavar, (path, action.option_strings)


def test_the_six_position_capture_time_reads_seconds(capsys, monkeypatch):
    assert "--capture-seconds SECONDS" in _help(capsys, monkeypatch, ["run", "six-position"])


@pytest.mark.parametrize("argv", [["record"], ["run", "record"], ["run", "sun-vector"], ["run", "six-position"],
                                  ["run", "attitude-check"]])
def test_a_procedures_help_offers_only_its_own_options(capsys, monkeypatch, argv):
    text = _help(capsys, monkeypatch, argv)
    own = procedures.get(argv[-1])
    for other in procedures.all():
        for flag in set(flags(other)) - set(flags(own)):
            assert flag not in text, (argv, flag)
    assert all(flag in text for flag in flags(own))


def test_record_help_offers_no_mistake_at_a_position(capsys, monkeypatch):
    text = _help(capsys, monkeypatch, ["record"])
    assert "--emulate-mistake" not in text and "position" not in text


@pytest.mark.parametrize("argv", [[], ["log"]], ids=["bench", "bench log"])
def test_a_command_with_nothing_after_it_prints_its_usage_and_exits_2(capsys, argv):
    assert main(argv) == 2
    out = capsys.readouterr().out
    assert out.startswith(f"usage: {' '.join(['bench', *argv])} ")


def test_a_replay_takes_its_procedure_from_the_log(tmp_path, capsys):
    assert main(["run", "--replay", str(LOGS / "six_position_emulated.mcap"), "-o", str(tmp_path), "--quiet"]) == 0
    assert "reproduced all 13 recorded measurements" in capsys.readouterr().out
    assert [p.name.split("_")[1] for p in tmp_path.iterdir()] == ["six-position"]


@pytest.mark.parametrize("order", ["name-first", "name-after"])
def test_a_replay_named_as_another_procedure_is_refused_in_one_sentence(tmp_path, capsys, order):
    log = str(LOGS / "six_position_emulated.mcap")
    argv = ["run", "sun-vector", "--replay", log] if order == "name-first" else ["run", "--replay", log, "sun-vector"]
    assert main([*argv, "-o", str(tmp_path / "runs")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "records a 'six-position' run, not 'sun-vector'" in err
    assert not (tmp_path / "runs").exists()


def test_a_replay_of_a_file_that_is_no_run_log_is_one_sentence(tmp_path, capsys):
    assert main(["run", "--replay", str(tmp_path / "missing.mcap")]) == 2
    assert "no such log file" in capsys.readouterr().err


def test_bench_run_alone_still_asks_for_a_procedure(capsys):
    with pytest.raises(SystemExit) as stopped:
        main(["run"])
    assert stopped.value.code == 2 and "PROCEDURE" in capsys.readouterr().err


def test_an_unknown_procedure_is_refused_before_anything_heavy_is_imported():
    """The refusal took 0.9 s once (every procedure's numerics imported first); it needs only the descriptors."""
    code = ("import sys\nfrom bench.cli.app import main\nassert main(['run', 'no-such']) == 2\n"
            "heavy = [m for m in ('numpy', 'mcap', 'matplotlib', 'bench.run.runner', 'bench.log.logfile') "
            "if m in sys.modules]\nprint(heavy)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=ROOT,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]" and "unknown procedure 'no-such'" in proc.stderr


@pytest.mark.parametrize("argv, dest, value", [
    (["run", "thermal", "--setpoints", "-20,0,20,40,60"], "setpoints", "-20,0,20,40,60"),  # as the README spells it
    (["run", "thermal", "--setpoints", "-5"], "setpoints", "-5"),
    (["simulate", "attitude", "--rate-deg-s", "-1.5,2,-3"], "rate_deg_s", "-1.5,2,-3"),
])
def test_a_value_that_starts_with_a_minus_and_a_digit_is_taken_as_the_options_value(argv, dest, value):
    assert getattr(_build_parser().parse_args(argv), dest) == value


def test_no_option_is_spelt_as_a_negative_number():
    """What lets the parser read ``-20,0`` as a value: no flag of any command looks like one."""
    for path, parser in _parsers(_build_parser()):
        for action in parser._actions:
            assert not [s for s in action.option_strings if re.match(r"^-\.?\d", s)], (path, action.option_strings)
