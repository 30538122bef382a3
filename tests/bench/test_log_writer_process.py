"""The run log written by a process of its own (bench.log.writer_process): the same messages as the inline
writer, a finished file whatever becomes of the run process, and every failure the same one sentence."""

import io
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from contextlib import suppress
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

import bench.run.runner as runner
import procedures
from bench.log.imu_samples import PackedDrains, packed_drain
from bench.log.runlog import RunLog
from bench.log.schema import BUS_TRANSACTION, IMU_SAMPLES, MAG_SAMPLE, PROCEDURE_EVENT
from bench.log.verify import verify
from bench.log.writer_child import Serving
from bench.log.writer_process import RemoteWriter, WriterBug, frame
from bench.run.clock import VirtualClock
from bench.run.recording_bus import TransactionPayloads
from bench.run.runner import execute
from bench.run.session import emulated_setup
from bench.safe_files import OutputError
from fixtures import DEFAULT_PROFILE, emulated_bench
from fixtures.profile import load_profile
from procedures.record.descriptor import RecordOptions
from procedures.record.procedure import SEPARATE_WRITER_MIN_S, RecordCapture

ROOT = Path(__file__).resolve().parents[2]


def _messages(path: Path) -> list[tuple]:
    """Every message of a log as (topic, sequence, log time, publish time, bytes), in the file's order."""
    with path.open("rb") as fh:
        reader = make_reader(fh)
        return [(channel.topic, m.sequence, m.log_time, m.publish_time, m.data)
                for _, channel, m in reader.iter_messages(log_time_order=False)]


def _write_some(log: RunLog, clock: VirtualClock, n: int) -> None:
    """Messages through every path a run takes: an event (write), transactions, drains and a sample
    (write_later), a pre-encoded message (write_encoded), with flushes between."""
    transactions = log.handle_for(TransactionPayloads("emulated"))
    drains = log.handle_for(PackedDrains())
    rng = np.random.default_rng(3)
    for i in range(n):
        t0 = clock.now()
        clock.advance(1e-4)
        log.write_later(BUS_TRANSACTION, t0, transactions,
                        (i, t0, clock.now(), 0x68, b"\x72", 2, bytes([i % 256, 7]), "ok", ""))
        if i % 7 == 0:
            log.write_later(BUS_TRANSACTION, clock.now(), transactions,
                            (i, clock.now(), clock.now(), 0x0C, b"\x02", 8, b"", "nack", 'no "ack" é'))
        if i % 20 == 0:
            counts = rng.integers(-32768, 32768, (20, 7)).astype(">i2")
            times = clock.now() - np.arange(20)[::-1] * 1e-3
            log.write_later(IMU_SAMPLES, float(times[0]), drains, (
                "fifo", "+Z up", "record", packed_drain(times, counts[:, :3], counts[:, 4:], counts[:, 3],
                                                       counts[:, :3] / 16384.0, counts[:, 4:] / 131.0,
                                                       counts[:, 3] / 333.87 + 21.0)))
        if i % 100 == 0:
            log.write(PROCEDURE_EVENT, {"time": clock.now(), "step": "s", "event": "e", "message": f"m{i}"})
            log.write_encoded(MAG_SAMPLE, [clock.now()], [b'{"sample_time":1.0}'])
        if i % 1000 == 999:
            log.flush()
        clock.advance(1e-3)


def _logged_both_ways(tmp_path: Path, write) -> tuple[list[tuple], list[tuple]]:
    """The messages of ``write(log, clock)`` logged by an inline writer, then by a separate writer process."""
    paths = []
    for separate in (False, True):
        clock = VirtualClock(1.8e9)
        path = tmp_path / f"{'separate' if separate else 'inline'}.mcap"
        log = RunLog(path, clock, {"procedure": "p"}, separate_process=separate)
        write(log, clock)
        log.close({"outcome": "PASS"})
        assert (log.writer_cpu_time_s() is not None) is separate  # the separate one did run in its own process
        paths.append(path)
    inline, separate = (_messages(p) for p in paths)
    return inline, separate


def test_a_separate_writer_logs_the_messages_the_inline_writer_logs(tmp_path):
    inline, separate = _logged_both_ways(tmp_path, lambda log, clock: _write_some(log, clock, 3000))
    assert len(inline) > 3500 and separate == inline  # every byte of every message, in the same order


def _steps_back(log: RunLog, clock: VirtualClock) -> None:
    """Every kind of message, the clock stepping back before and between them."""
    transactions = log.handle_for(TransactionPayloads("emulated"))
    for i, step_s in enumerate((1e-3, -0.5, 2e-3, -1e-3, 0.7, -0.2, 1e-4, -3.0, 5.0, -1e-9)):
        clock._now += step_s
        log.write_later(BUS_TRANSACTION, clock.now(), transactions,
                        (i, clock.now(), clock.now(), 0x68, b"\x72", 2, b"\x00\x0e", "ok", ""))
        if i % 2:
            log.write(PROCEDURE_EVENT, {"time": clock.now(), "step": "s", "event": "e", "message": f"m{i}"})
        if i % 3 == 0:
            log.write_encoded(MAG_SAMPLE, [clock.now(), clock.now() - 1.0], [b'{"a":1}', b'{"b":2}'])
        clock._now -= step_s / 3  # and back a little between the kinds
        log.write_encoded(MAG_SAMPLE, [clock.now()], [b'{"c":3}'])


def test_a_clock_that_steps_back_gives_the_same_held_log_times_whichever_process_writes(tmp_path):
    # the separate writer makes the ns of what write_later queued and holds every entry's log time from going
    # below the one before, as the run process does for an inline log (a real clock steps back: NTP)
    inline, separate = _logged_both_ways(tmp_path, _steps_back)
    log_times = [m[2] for m in inline]
    assert log_times == sorted(log_times) and len(set(log_times)) < len(log_times)  # held, not only increasing
    assert separate == inline


def test_a_record_run_with_its_writer_in_a_process_of_its_own_logs_what_an_inline_one_logs(tmp_path, monkeypatch):
    """A record of SEPARATE_WRITER_MIN_S (15 s) or more asks for a separate writer; the same seeded run with an
    inline writer logs the same messages, byte for byte."""
    started = []
    original = RemoteWriter.__init__

    def spied(self, *args, **kwargs):
        original(self, *args, **kwargs)
        started.append(self._process.pid)

    monkeypatch.setattr(RemoteWriter, "__init__", spied)
    monkeypatch.setattr(runner, "usable_cores", lambda: 2)  # as on the two-core CI host, whatever this one has
    monkeypatch.setattr(emulated_bench, "VirtualClock", lambda start=None: VirtualClock(1.8e9))  # the same times
    profile = load_profile(DEFAULT_PROFILE)
    logs, writer_cpu = [], []
    for separate in (True, False):
        setup, _ = emulated_setup(procedures.get("record"), profile, tmp_path / str(separate), seed=5,
                                  options=RecordOptions(duration_s=SEPARATE_WRITER_MIN_S))
        assert setup.procedure.separate_log_writer
        if not separate:
            monkeypatch.setattr(RecordCapture, "separate_log_writer", False)
        result = execute(setup)
        assert result.outcome.value == "PASS"
        [log] = (tmp_path / str(separate)).rglob("run.mcap")
        logs.append(_messages(log))
        data = json.loads((log.parent / "result.json").read_text())["data"]
        writer_cpu.append(data["capture_log_writer_cpu_s"])
    assert len(started) == 1  # the first run's, not the inline one's
    assert writer_cpu[0] > 0 and writer_cpu[1] == 0
    separate, inline = logs
    topics = {m[0] for m in inline}
    assert {"/bus/transaction", "/imu/samples", "/mag/sample", "/light/reading", "/result"} <= topics
    # all but the result, which holds the capture's CPU time
    assert [m for m in separate if m[0] != "/result"] == [m for m in inline if m[0] != "/result"]


def _script(path: Path, body: str, first: str = "", transactions: int = 5000) -> str:
    """A run process of its own: ``first`` (Python), then a log with ``transactions`` transactions, then ``body``."""
    return textwrap.dedent(f"""
        import os, sys, time
        sys.path.insert(0, {str(ROOT)!r})
        from bench.run.clock import VirtualClock
        from bench.log.runlog import RunLog
        from bench.log.schema import BUS_TRANSACTION
        from bench.run.recording_bus import TransactionPayloads
        {first}
        clock = VirtualClock(1.8e9)
        log = RunLog({str(path)!r}, clock, {{}}, separate_process=True)
        payloads = log.handle_for(TransactionPayloads("emulated"))
        for i in range({transactions}):
            log.write_later(BUS_TRANSACTION, clock.now(), payloads,
                            (i, clock.now(), clock.now(), 0x68, b"\\x75", 1, b"\\x71", "ok", ""))
            clock.advance(1e-3)
    """) + textwrap.dedent(body)


def _finished(path: Path, timeout_s: float = 30.0) -> bytes:
    """The file once it ends with the MCAP magic (the writer finishing it on its own), within ``timeout_s``."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        data = path.read_bytes() if path.exists() else b""
        if data.endswith(b"\x89MCAP0\r\n") and len(data) > 16:
            return data
        time.sleep(0.05)
    raise AssertionError(f"{path} was not finished within {timeout_s} s")


def test_the_writer_finishes_the_file_when_the_run_process_is_killed(tmp_path):
    """SIGKILL leaves the run process no chance to close its log: the writer reads the end of its pipe and
    finishes the file (summary, index, footer) with every message shipped to it."""
    path = tmp_path / "run.mcap"
    proc = subprocess.run([sys.executable, "-c", _script(path, """
        log.flush()  # everything so far shipped to the writer
        os.kill(os.getpid(), 9)
    """)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == -9, proc.stderr
    _finished(path)
    with path.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()  # a finished file: its summary is there
        seqs = [m.sequence for _, _, m in reader.iter_messages()]
    assert summary.statistics.message_count == 5000 and seqs == list(range(5000))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the parent-death signal is Linux's (prctl)")
def test_a_stopped_writer_whose_run_process_is_killed_goes_on_and_finishes_the_file(tmp_path):
    """Someone stopped the writer (SIGSTOP), then the run process was killed: the writer is continued when its
    run process dies (SIGCONT as its parent-death signal), reads the end of its pipe and finishes the file
    with every message shipped to it, instead of staying stopped with the file unfinished."""
    path = tmp_path / "run.mcap"
    proc = subprocess.Popen([sys.executable, "-c", _script(path, """
        log.flush()  # everything so far shipped to the writer
        writer = log._writer._process.pid
        print(writer, flush=True)
        os.kill(writer, 19)  # SIGSTOP
        while open(f"/proc/{writer}/stat").read().rsplit(")", 1)[1].split()[0] != "T":
            time.sleep(0.01)  # until it is stopped
        os.kill(os.getpid(), 9)
    """)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    writer = None
    try:
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == -9, err
        writer = int(out.split()[0])
        _finished(path)
    finally:
        if writer is not None:  # never left behind, whatever happened above
            with suppress(ProcessLookupError):
                os.kill(writer, signal.SIGKILL)
    with path.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        seqs = [m.sequence for _, _, m in reader.iter_messages()]
    assert summary.statistics.message_count == 5000 and seqs == list(range(5000))


def test_stop_signals_reach_the_run_process_not_the_writer(tmp_path):
    """The writer runs in a session of its own, the stop signals ignored: a Ctrl-C sent to the run's process
    group (a terminal's) or to the writer itself leaves it writing, and the run process closes the log."""
    clock = VirtualClock(1.8e9)
    path = tmp_path / "run.mcap"
    log = RunLog(path, clock, {}, separate_process=True)
    pid = log._writer._process.pid
    assert os.getsid(pid) != os.getsid(0) and os.getpgid(pid) != os.getpgid(0)
    status = Path(f"/proc/{pid}/status")
    if status.exists():  # (Linux) ignored, not only blocked as the run process's mask left them at its start
        ignored = int(next(line for line in status.read_text().splitlines() if line.startswith("SigIgn:"))
                      .split()[1], 16)
        assert all(ignored >> (signum - 1) & 1 for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP))
    for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        os.kill(pid, signum)
    _write_some(log, clock, 1500)
    log.close()
    assert log.failure is None and len(_messages(path)) > 1500


def _full_disk_sentence(tmp_path: Path, separate: bool) -> str:
    path = tmp_path / f"{'separate' if separate else 'inline'}.mcap"
    path.symlink_to("/dev/full")  # every write to it: ENOSPC
    clock = VirtualClock(1.8e9)
    log = RunLog(path, clock, {}, separate_process=separate)
    with pytest.raises(OutputError) as caught:
        _write_some(log, clock, 3000)
        log.close()
    assert log.closed and log.failure is not None and str(log.failure) == str(caught.value)
    log.close()  # after the failure: nothing more happens, nothing is raised
    return str(caught.value)


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full (Linux)")
def test_a_full_disk_under_the_writer_is_the_sentence_it_is_for_an_inline_writer(tmp_path):
    inline = _full_disk_sentence(tmp_path, separate=False)
    separate = _full_disk_sentence(tmp_path, separate=True)
    assert inline.startswith("no space left on the device holding ")
    assert separate == inline.replace("inline.mcap", "separate.mcap")


def test_a_writer_that_dies_ends_the_log_in_one_sentence_naming_it(tmp_path):
    clock = VirtualClock(1.8e9)
    path = tmp_path / "run.mcap"
    log = RunLog(path, clock, {}, separate_process=True)
    _write_some(log, clock, 200)
    os.kill(log._writer._process.pid, signal.SIGKILL)
    log._writer._process.wait()
    with pytest.raises(OutputError) as caught:
        _write_some(log, clock, 3000)
        log.close()
    sentence = str(caught.value)
    assert sentence.startswith("the run log's writer process was killed by SIGKILL while writing run.mcap in ")
    assert sentence.endswith("run again (what was logged before can be salvaged with 'bench log recover')")
    assert "\n" not in sentence and log.closed


@pytest.mark.parametrize("executable, reason", [
    ("no-python", "the run log's writer process could not start (No such file or directory)"),
    ("/bin/true", "the run log's writer process exited with status 0"),
])
def test_a_writer_that_cannot_start_leaves_the_log_to_the_run_process(tmp_path, monkeypatch, executable, reason):
    """No writer process (an interpreter that cannot start, or exits at once): nothing was written yet, so the
    run process writes the log itself, and says why (the runner logs it as a warning)."""
    monkeypatch.setattr(sys, "executable", executable if executable.startswith("/") else str(tmp_path / executable))
    clock = VirtualClock(1.8e9)
    path = tmp_path / "run.mcap"
    log = RunLog(path, clock, {}, separate_process=True)
    assert log.writer_fallback == reason
    _write_some(log, clock, 500)
    log.close()
    assert log.failure is None and log.writer_cpu_time_s() is None and len(_messages(path)) > 500


def test_a_message_the_writer_cannot_encode_is_a_bug_and_the_log_keeps_every_message_before_it(tmp_path):
    """A bug (fields its encoder cannot take) fails in the writer, not the run process: the run ends as a bug
    does (WriterBug, the writer's traceback in a note), and the file is finished with every message before
    the bad one, those shipped with it too."""
    clock = VirtualClock(1.8e9)
    path = tmp_path / "run.mcap"
    log = RunLog(path, clock, {}, separate_process=True)
    _write_some(log, clock, 1000)
    before = log.message_count
    log.write_later(BUS_TRANSACTION, clock.now(), log.handle_for(TransactionPayloads("emulated")), (1, 2))
    with pytest.raises(WriterBug) as caught:
        _write_some(log, clock, 3000)
        log.close()
    assert str(caught.value).startswith("the run log's writer could not encode a message (TypeError: ")
    assert any("Traceback" in note and "encode" in note for note in caught.value.__notes__)
    assert log.closed and log.bug is caught.value and log.failure is None
    log.write(PROCEDURE_EVENT, {"time": 1.8e9, "step": "", "event": "e", "message": "after"})  # ignored now
    log.close()
    assert len(_messages(path)) == before  # finished by the writer: everything before the bad message


def test_fields_that_cannot_be_shipped_are_a_bug_naming_the_topic_and_the_rest_is_logged(tmp_path):
    clock = VirtualClock(1.8e9)
    path = tmp_path / "run.mcap"
    log = RunLog(path, clock, {}, separate_process=True)
    handle = log.handle_for(TransactionPayloads("emulated"))
    for i in range(300):
        fields = (i, clock.now(), clock.now(), 0x68, b"\x75", 1, b"\x71", "ok", "")
        log.write_later(BUS_TRANSACTION, clock.now(), handle, (lambda: 0,) if i == 150 else fields)
        clock.advance(1e-3)
    with pytest.raises(WriterBug) as caught:
        log.flush()
    assert str(caught.value).startswith("a /bus/transaction message's fields cannot go to the run log's writer "
                                        "process (")
    log.close()  # (stopped: nothing more)
    assert [m[1] for m in _messages(path)] == [*range(150), *range(150, 299)]  # every other one, numbered on


def _no_writer_may_start(monkeypatch) -> list:
    """A list that a RemoteWriter's start appends to (and then fails): empty afterwards when none was started."""
    started = []
    monkeypatch.setattr(RemoteWriter, "__init__", lambda self, *a, **k: started.append(1) or 1 / 0)
    return started


def test_a_short_record_keeps_its_log_in_the_run_process(tmp_path, monkeypatch):
    """Below SEPARATE_WRITER_MIN_S the writer's start-up would cost more than it saves."""
    assert not RecordCapture(SEPARATE_WRITER_MIN_S - 1).separate_log_writer
    started = _no_writer_may_start(monkeypatch)
    result, _ = _record(tmp_path, monkeypatch, SEPARATE_WRITER_MIN_S - 1)
    assert not result.record.error and result.outcome.value == "PASS" and not started


def test_one_core_keeps_the_log_in_the_run_process(tmp_path, monkeypatch):
    started = _no_writer_may_start(monkeypatch)
    result, _ = _record(tmp_path, monkeypatch, cores=1)
    assert result.outcome.value == "PASS" and not started


def test_a_stopped_writer_ends_the_run_in_one_sentence_instead_of_hanging_it(tmp_path, monkeypatch):
    """A writer that takes nothing (stopped, or stuck on a dead disk) would fill the pipe and hold the run
    process in a write with its stop signals blocked: every wait is bounded, then the writer is killed."""
    monkeypatch.setattr(RemoteWriter, "patience_s", 1.0)
    clock = VirtualClock(1.8e9)
    log = RunLog(tmp_path / "run.mcap", clock, {}, separate_process=True)
    process = log._writer._process
    os.kill(process.pid, signal.SIGSTOP)
    started = time.monotonic()
    try:
        with pytest.raises(OutputError) as caught:
            _write_some(log, clock, 30000)  # far more than the pipe holds
            log.close()
    finally:
        with suppress(ProcessLookupError):  # (killed and reaped already, as it should be)
            os.kill(process.pid, signal.SIGCONT)
    assert time.monotonic() - started < 20
    sentence = str(caught.value)
    assert sentence.startswith("the run log's writer process stopped answering for 1 s (it was killed) while "
                               "writing run.mcap in ") and "\n" not in sentence
    assert process.wait(timeout=10) == -signal.SIGKILL  # killed, not left behind


class _GonePipe:
    """The run process's end of the answers, closed: writing to it is a broken pipe."""

    def write(self, data):
        raise BrokenPipeError(32, "Broken pipe")

    def flush(self):
        pass


def test_a_writer_whose_run_process_died_while_it_answered_still_writes_and_finishes_the_file(tmp_path):
    """Killed while it waited for an answer (the capture's last question, say): the writer's answer meets a
    broken pipe, and it reads on to the end of what was sent, then finishes the file."""
    payloads = TransactionPayloads("emulated")
    sent = [("hello",), ("start", "", "adcs-bench"), ("schema", "s", "jsonschema", b"{}"), ("channel", "/t", "json", 1),
            ("encoder", 1, payloads)]
    sent += [("batches", [(1, 10 + i, 10 + i, 1, (i, 1.0, 2.0, 0x68, b"\x75", 1, b"\x71", "ok", ""))])
             for i in range(3)]
    sent += [("cpu",), ("batches", [(1, 20, 20, 1, (3, 1.0, 2.0, 0x68, b"\x75", 1, b"\x71", "ok", ""))])]
    requests = io.BytesIO(b"".join(frame(m) for m in sent))
    path = tmp_path / "run.mcap"
    with path.open("wb") as handle:
        Serving(_GonePipe(), handle, 1 << 20).serve(requests)
    with path.open("rb") as fh:
        reader = make_reader(fh)
        assert reader.get_summary().statistics.message_count == 4
        assert [m.sequence for _, _, m in reader.iter_messages()] == [0, 1, 2, 3]


def _record(tmp_path, monkeypatch, seconds=SEPARATE_WRITER_MIN_S, cores=2):
    """A seeded emulated record of ``seconds`` on a host of ``cores``: (its result, its log)."""
    monkeypatch.setattr(runner, "usable_cores", lambda: cores)
    setup, _ = emulated_setup(procedures.get("record"), load_profile(DEFAULT_PROFILE), tmp_path, seed=5,
                              options=RecordOptions(duration_s=seconds))
    result = execute(setup)
    [log] = tmp_path.rglob("run.mcap")
    return result, log


def test_a_record_whose_writer_cannot_start_is_logged_by_the_run_and_says_so(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "executable", "/bin/true")
    result, log = _record(tmp_path, monkeypatch)
    assert result.outcome.value == "PASS" and verify(log) == []
    events = [json.loads(m[4]) for m in _messages(log) if m[0] == "/procedure/event"]
    [warning] = [e for e in events if e["event"] == "log_writer_inline"]
    assert warning["level"] == "warning" and warning["message"] == (
        "the run log's writer process exited with status 0: the log is written by the run's own process")


def test_a_bug_in_the_shipped_fields_ends_a_record_as_a_bug_with_its_traceback(tmp_path, monkeypatch):
    """Fields that cannot be pickled (here: a magnetometer sample's, made so by the test) are a software bug:
    ERROR with traceback.txt, and a finished log holding every message but the bad one up to the stop."""
    import procedures.record.messages as messages

    real = messages.mag_fields
    calls = []

    def spoilt(sample_time, source, reading):
        calls.append(1)
        fields = real(sample_time, source, reading)
        return (*fields[:2], (lambda: 0)) if len(calls) == 300 else fields

    monkeypatch.setattr(messages, "mag_fields", spoilt)
    result, log = _record(tmp_path, monkeypatch)
    assert result.outcome.value == "ERROR"
    error = result.record.error
    assert error.startswith("internal error during 'Capture 15 s' (WriterBug: a /mag/sample message's fields cannot "
                            "go to the run log's writer process (")
    assert error.endswith("this is a bench software bug, please report it with the run folder")
    assert "WriterBug" in (log.parent / "traceback.txt").read_text()
    assert verify(log) == ["the log holds no /result message: the run did not end normally"]
    samples = [m for m in _messages(log) if m[0] == "/mag/sample"]
    assert 250 <= len(samples) < 300 + 512  # what came before, the shipment with the bad one less that one


def test_a_run_started_with_its_standard_streams_closed_still_gets_its_whole_log(tmp_path):
    """With 0, 1 and 2 closed the log opens on one of them, where the writer's pipes and stderr go: the writer
    is given a copy of the descriptor above them (before, its MCAP went into its stderr's temporary file)."""
    path, said = tmp_path / "run.mcap", tmp_path / "said.txt"
    script = _script(path, f"""
        separate = log.writer_cpu_time_s() is not None
        log.close()
        open({str(said)!r}, "w").write(repr((separate, log.writer_fallback, str(log.failure))))
    """, first="os.close(0); os.close(1); os.close(2)", transactions=2000)
    subprocess.run([sys.executable, "-c", script], timeout=120, check=True)
    assert said.read_text() == repr((True, "", "None"))
    assert [m[1] for m in _messages(path)] == list(range(2000))
