"""bench log: review, verify, recover, report and export, from the MCAP file alone, and never a traceback."""

import json
import os
import random
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import procedures
from bench.cli.app import main
from bench.log.logfile import recover, summarise, verify
from tests.conftest import emulated_run, emulated_sun_run


@pytest.fixture(scope="module")
def six(tmp_path_factory):
    result, _ = emulated_run(tmp_path_factory.mktemp("six"), seed=3)
    return result


@pytest.fixture(scope="module")
def sun(tmp_path_factory):
    result, _ = emulated_sun_run(tmp_path_factory.mktemp("sun"), seed=3)
    return result


def test_info_reads_procedure_outcome_topics_and_measurements(six, capsys):
    summary = summarise(six.run_dir / "run.mcap")
    assert summary.finished and summary.run["procedure"] == "six-position" and summary.result["outcome"] == "PASS"
    topics = {t.topic: t for t in summary.topics}
    assert "/imu/sample" not in topics  # one /imu/samples message per FIFO drain
    assert topics["/imu/samples"].messages > 10_000 / 42 and 20 < topics["/imu/samples"].rate_hz < 100
    assert [m["name"] for m in summary.measurements] == [m.name for m in six.record.measurements]
    assert main(["log", "info", str(six.run_dir / "run.mcap"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["outcome"] == "PASS" and doc["serial"] == "EMU-0001" and doc["software_version"]


def test_verify_passes_a_good_log_of_either_procedure(six, sun):
    assert verify(six.run_dir / "run.mcap") == []
    assert verify(sun.run_dir / "run.mcap") == []


def test_verify_names_a_result_that_does_not_follow_from_the_measurements(six, tmp_path):
    from mcap.reader import make_reader
    from mcap.writer import Writer

    src, dst = six.run_dir / "run.mcap", tmp_path / "forged.mcap"
    with open(src, "rb") as fh, open(dst, "wb") as out:
        reader = make_reader(fh)
        writer = Writer(out)
        writer.start()
        ids = {}
        for schema, channel, message in reader.iter_messages():
            if channel.id not in ids:
                sid = writer.register_schema(schema.name, schema.encoding, schema.data)
                ids[channel.id] = writer.register_channel(channel.topic, channel.message_encoding, sid)
            data = message.data
            if channel.topic == "/measurement":
                m = json.loads(data)
                if m["name"] == "accel.zero_g_offset.z":
                    m["value"] = 999.0  # out of its limits, but still marked PASS
                data = json.dumps(m).encode()
            writer.add_message(ids[channel.id], message.log_time, data, message.publish_time)
        writer.finish()
    problems = verify(dst)
    assert any("accel.zero_g_offset.z = 999.0" in p and "is FAIL, but the log says PASS" in p for p in problems)
    assert any("the logged measurements give FAIL, but the logged result is PASS" in p for p in problems)


def test_report_regenerates_what_the_run_wrote(six, tmp_path):
    assert main(["log", "report", str(six.run_dir / "run.mcap"), "-o", str(tmp_path)]) == 0
    for name in ("result.json", "calibration.json", "calibration.h", "junit.xml", "report.md"):
        assert (tmp_path / name).read_text() == (six.run_dir / name).read_text(), name


def test_export_csv_and_jsonl(sun, tmp_path):
    out = tmp_path / "est.csv"
    assert main(["log", "export", str(sun.run_dir / "run.mcap"), "--topic", "/light/estimate", "-o", str(out)]) == 0
    lines = out.read_text().splitlines()
    assert len(lines) == 14 and "estimate_body.0" in lines[0]
    out = tmp_path / "m.jsonl"
    assert main(["log", "export", str(sun.run_dir / "run.mcap"), "--topic", "/measurement", "--format", "jsonl",
                 "-o", str(out)]) == 0
    rows = [json.loads(x) for x in out.read_text().splitlines()]
    assert {r["name"] for r in rows} >= {"light.rms_error_deg"}


def test_export_of_an_unknown_topic_names_the_ones_there_are(six, capsys):
    assert main(["log", "export", str(six.run_dir / "run.mcap"), "--topic", "/imu"]) == 2  # usage (13a #10)
    # only the topics a six-position run writes are channels of its log (no /attitude/estimate, no /light/*)
    assert "has no topic '/imu': it has /bus/transaction, /fixture/state, /foxglove/log" in capsys.readouterr().err


@pytest.mark.parametrize("fraction", [0.1, 0.3, 0.5, 0.7, 0.9, 0.99])
def test_a_log_cut_anywhere_is_named_and_recovered(six, tmp_path, fraction, capsys):
    data = (six.run_dir / "run.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[:int(len(data) * fraction)])
    assert main(["log", "info", str(cut)]) == 0
    assert "did not finish" in capsys.readouterr().out
    assert main(["log", "verify", str(cut)]) == 3
    out = tmp_path / "saved.mcap"
    r = recover(cut, out)
    assert r.damage_offset is not None and r.damage_offset <= len(data) * fraction
    saved = summarise(out)
    assert saved.finished and saved.message_count == r.messages and saved.run["procedure"] == "six-position"
    if fraction >= 0.5:
        assert r.messages > 1000


@pytest.mark.parametrize("content, words", [
    (None, "does not exist"), (b"", "is empty (0 bytes)"), (b"PK\x03\x04 a zip file", "is not an MCAP file"),
])
def test_files_that_are_no_log_get_one_sentence(tmp_path, capsys, content, words):
    path = tmp_path / "x.mcap"
    if content is not None:
        path.write_bytes(content)
    for command in (["info"], ["verify"], ["report"], ["export", "--topic", "/result"],
                    ["recover", "-o", str(tmp_path / "o.mcap")]):
        args = ["log", command[0], str(path), *command[1:]]
        assert main(args) == 3, args
        err = capsys.readouterr().err
        assert words in err and len(err.strip().splitlines()) == 1


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(flips=st.lists(st.tuples(st.floats(0.0, 1.0), st.integers(1, 255)), min_size=1, max_size=8),
       cut=st.floats(0.05, 1.0))
def test_damaged_logs_never_raise(six, tmp_path_factory, flips, cut):
    data = bytearray((six.run_dir / "run.mcap").read_bytes())
    data = data[:max(9, int(len(data) * cut))]
    for where, mask in flips:
        data[min(len(data) - 1, int(where * len(data)))] ^= mask
    path = tmp_path_factory.mktemp("fuzz") / "damaged.mcap"
    path.write_bytes(bytes(data))
    from bench.errors import BenchError
    for call in (lambda: summarise(path), lambda: verify(path), lambda: recover(path, path.with_suffix(".out"))):
        try:
            call()
        except BenchError:
            pass  # one sentence, by design


def test_the_cli_on_a_damaged_file_prints_no_traceback(six, tmp_path):
    data = bytearray((six.run_dir / "run.mcap").read_bytes())
    rng = random.Random(1)
    for _ in range(50):
        data[rng.randrange(len(data))] ^= 0xFF
    path = tmp_path / "bad.mcap"
    path.write_bytes(bytes(data))
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    for command in (["info", str(path)], ["verify", str(path)], ["report", str(path), "-o", str(tmp_path / "r")],
                    ["export", str(path), "--topic", "/imu/sample", "-o", str(tmp_path / "e.csv")]):
        proc = subprocess.run([sys.executable, "-m", "bench", "log", *command], capture_output=True, text=True,
                              env=env, timeout=60)
        assert "Traceback" not in proc.stderr + proc.stdout, command


KILL_SCRIPT = """
import sys, time
from bench.run.clock import RealClock
from bench.log.schema import MAG_SAMPLE
from bench.log.runlog import RunLog
log = RunLog(sys.argv[1], RealClock(), {"procedure": "kill-test"})
i = 0
while True:
    log.write(MAG_SAMPLE, {"sample_time": time.time(), "i": i})
    i += 1
    time.sleep(0.001)
"""


@pytest.mark.parametrize("kill_after_s", [0.5, 1.7, 3.2])
def test_a_run_killed_at_any_moment_leaves_all_but_its_last_second(tmp_path, kill_after_s):
    import signal
    import time

    from mcap.reader import make_reader

    path = tmp_path / "run.mcap"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen([sys.executable, "-c", KILL_SCRIPT, str(path)], env=env)
    while not path.exists() or path.stat().st_size == 0:
        time.sleep(0.01)
    time.sleep(kill_after_s)
    killed_at = time.time()
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    out = tmp_path / "saved.mcap"
    recover(path, out)
    with open(out, "rb") as fh:
        times = [json.loads(m.data)["sample_time"] for _, _, m in make_reader(fh).iter_messages()]
    if kill_after_s > 1.0:
        assert times and max(times) >= killed_at - 1.0


@pytest.mark.parametrize("procedure", ["six-position", "sun-vector", "attitude-check"])
def test_a_run_aborted_at_its_first_prompt_verifies_and_its_reports_can_be_remade(tmp_path, procedure, capsys):
    from bench.run.operator import ScriptedOperator
    from bench.run.records import Outcome
    from bench.run.runner import execute
    from bench.run.session import emulated_setup
    from fixtures import DEFAULT_PROFILE
    from fixtures.profile import load_profile

    setup, _ = emulated_setup(procedures.get(procedure), load_profile(DEFAULT_PROFILE), tmp_path / "runs", seed=1,
                              operator=ScriptedOperator(["abort"] * 10))
    result = execute(setup)
    assert result.outcome is Outcome.ABORTED
    log = result.run_dir / "run.mcap"
    assert verify(log) == []
    assert main(["log", "report", str(log), "-o", str(tmp_path / "again")]) == 0
    assert json.loads((tmp_path / "again" / "result.json").read_text())["outcome"] == "ABORTED"


def test_info_shows_each_measurement_to_its_resolution_as_the_run_did(six, capsys):
    from bench.reports.text import format_measurement

    assert main(["log", "info", str(six.run_dir / "run.mcap")]) == 0
    out = capsys.readouterr().out
    m = next(m for m in json.loads((six.run_dir / "result.json").read_text())["measurements"]
             if abs(m["value"]) > 1e-3 and m.get("resolution"))
    assert f" {format_measurement(m)} " in out  # as the run's terminal and reports give it
