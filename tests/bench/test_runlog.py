"""The MCAP run log: readable by any MCAP reader, and recoverable after a crash."""

import json
import subprocess
import sys
import textwrap

from mcap.reader import NonSeekingReader, make_reader

from bench.log.runlog import RunLog
from bench.log.schema import MAG_SAMPLE, PROCEDURE_EVENT, with_metadata_crc
from bench.run.clock import VirtualClock


def test_messages_schemas_and_metadata_round_trip(tmp_path):
    clock = VirtualClock(100.0)
    log = RunLog(tmp_path / "run.mcap", clock, {"procedure": "p", "serial": "S"})
    log.write(PROCEDURE_EVENT, {"time": 100.0, "step": "s", "event": "e", "message": "m"})
    clock.sleep(0.5)
    log.write(MAG_SAMPLE, {"sample_time": 100.5, "accel_counts": [1, 2, 3]})
    log.close({"outcome": "PASS"})
    with open(tmp_path / "run.mcap", "rb") as fh:
        reader = make_reader(fh)
        got = [(ch.topic, m.log_time, json.loads(m.data)) for _, ch, m in reader.iter_messages()]
        schemas = {s.name: json.loads(s.data) for s in reader.get_summary().schemas.values()}
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert got[0][0] == "/procedure/event" and got[1] == ("/mag/sample", 100_500_000_000,
                                                           {"sample_time": 100.5, "accel_counts": [1, 2, 3]})
    assert schemas["adcs_bench.MagSample"]["type"] == "object"
    # each metadata record carries the CRC of its other entries (the summary-only readers check it)
    assert meta == {"run": with_metadata_crc({"procedure": "p", "serial": "S"}),
                    "result": with_metadata_crc({"outcome": "PASS"})}
    assert set(meta["run"]) == {"procedure", "serial", "crc32"} and len(meta["run"]["crc32"]) == 8


def test_a_killed_writer_leaves_all_but_the_last_second_of_wall_time(tmp_path):
    """Chunks are finished by size, and the open one at least once a second of wall time: a writer killed
    after 2.5 s of a live run (the real clock) leaves everything it wrote up to a second before the kill."""
    path = tmp_path / "run.mcap"
    script = textwrap.dedent(f"""
        import os, time
        from bench.run.clock import RealClock
        from bench.log.schema import MAG_SAMPLE
        from bench.log.runlog import RunLog
        clock = RealClock()
        log = RunLog({str(path)!r}, clock, {{}})
        start, i = time.time(), 0
        while time.time() - start < 2.5:  # a live recording at about 1 kHz: far from a chunk's size
            time.sleep(0.001)
            log.write(MAG_SAMPLE, {{"sample_time": time.time(), "i": i}})
            i += 1
        print(time.time(), flush=True)
        os.kill(os.getpid(), 9)
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert proc.returncode == -9
    killed_at = float(proc.stdout.split()[-1])
    saved = []
    with open(path, "rb") as fh:
        try:
            for record in NonSeekingReader(fh).iter_messages(log_time_order=False):
                saved.append(json.loads(record[2].data))
        except Exception:
            pass  # the file has no footer: the reader stops where the damage begins
    assert [m["i"] for m in saved] == list(range(len(saved)))
    assert saved and saved[-1]["sample_time"] >= killed_at - 1.0


def test_chunks_are_cut_by_size_not_by_log_time(tmp_path, monkeypatch):
    """20 s of emulated samples: the chunks are about CHUNK_BYTES each (uncompressed), not one per second of
    log time (the wall-time flush is put out of reach so that a slow machine cannot cut a chunk short)."""
    from bench.log import runlog
    from bench.log.runlog import CHUNK_BYTES

    monkeypatch.setattr(runlog, "FLUSH_INTERVAL_S", 1e9)
    clock = VirtualClock(1000.0)
    log = RunLog(tmp_path / "run.mcap", clock, {})
    payload = b'{"sample_time":1000.0,"pad":"' + b"x" * 200 + b'"}'
    for i in range(20_000):  # 20 s of samples at 1 kHz, about 5 MB
        clock.sleep(0.001)
        if i % 20 == 0:
            log.write_encoded(MAG_SAMPLE, [clock.now() - 0.02 + k * 0.001 for k in range(20)], [payload] * 20)
        log.write(PROCEDURE_EVENT, {"time": clock.now()})
    log.close()
    with open(tmp_path / "run.mcap", "rb") as fh:
        chunks = make_reader(fh).get_summary().chunk_indexes
    sizes = [c.uncompressed_size for c in chunks]
    assert len(chunks) == -(-sum(sizes) // CHUNK_BYTES) < 20, sizes  # 20 s of log time, about 7 MiB
    assert all(size >= CHUNK_BYTES for size in sizes[:-1])
    assert all(size < CHUNK_BYTES + 64 * 1024 for size in sizes)  # finished once past the size


def test_numpy_values_in_a_message_are_logged_as_plain_json(tmp_path):
    import numpy as np

    log = RunLog(tmp_path / "run.mcap", VirtualClock(0.0), {})
    log.write(PROCEDURE_EVENT, {"time": 0.0, "step": "s", "event": "e", "message": "m",
                                "fields": {"still": np.bool_(False), "n": np.int64(3), "v": np.arange(3.0)}})
    log.close()
    with open(tmp_path / "run.mcap", "rb") as fh:
        (message,) = [json.loads(m.data) for _, _, m in make_reader(fh).iter_messages()]
    assert message["fields"] == {"still": False, "n": 3, "v": [0.0, 1.0, 2.0]}


def test_a_topic_the_procedure_did_not_declare_is_refused_by_name(tmp_path):
    """Only the declared topics are channels; writing another is a mistake in the procedure, named."""
    import pytest

    log = RunLog(tmp_path / "run.mcap", VirtualClock(0.0), {}, topics=(PROCEDURE_EVENT,))
    with pytest.raises(ValueError, match="/mag/sample is not one of this run's topics"):
        log.write(MAG_SAMPLE, {"sample_time": 0.0})
    with pytest.raises(ValueError, match="/mag/sample is not one of this run's topics"):
        log.write_encoded(MAG_SAMPLE, [0.0], [b"{}"])
    log.close()
    with open(tmp_path / "run.mcap", "rb") as fh:
        assert [c.topic for c in make_reader(fh).get_summary().channels.values()] == ["/procedure/event"]


def test_log_time_is_when_written_and_publish_time_what_the_message_is_of(tmp_path):
    clock = VirtualClock(50.0)
    log = RunLog(tmp_path / "run.mcap", clock, {})
    clock.sleep(0.1)
    log.write_encoded(MAG_SAMPLE, [49.95, 50.05], [b"{}", b"{}"])  # read at 50.1, taken before it
    log.write(PROCEDURE_EVENT, {"time": 50.1}, at=49.0)
    clock._now = 49.5  # a clock stepped back (a real one set by NTP): the log time holds
    log.write(PROCEDURE_EVENT, {"time": 49.5})
    log.close()
    with open(tmp_path / "run.mcap", "rb") as fh:
        got = [(m.log_time, m.publish_time) for _, _, m in make_reader(fh).iter_messages(log_time_order=False)]
    assert got == [(50_100_000_000, 49_950_000_000), (50_100_000_000, 50_050_000_000),
                   (50_100_000_000, 49_000_000_000), (50_100_000_000, 49_500_000_000)]


def test_a_batch_s_publish_times_are_each_time_rounded_to_the_nanosecond_as_one_message_s_is(tmp_path):
    """A drain's samples are rounded to ns together (numpy) and one message alone with round(): the same integers,
    half-way values (x.5 ns) rounded to even as round() does, for epoch-sized and small times alike."""
    times = [1765000000.0 + k * 0.001 + 1e-7 * k for k in range(200)] + [0.5e-9, 1.5e-9, 2.5e-9, 12.0, 7e-10]
    log = RunLog(tmp_path / "run.mcap", VirtualClock(1765000001.0), {})
    log.write_encoded(MAG_SAMPLE, times, [b"{}"] * len(times))
    for t in times:
        log.write_encoded(MAG_SAMPLE, [t], [b"{}"])
    log.close()
    with open(tmp_path / "run.mcap", "rb") as fh:
        got = [m.publish_time for _, _, m in make_reader(fh).iter_messages(log_time_order=False)]
    expected = [int(round(t * 1e9)) for t in times]
    assert got == expected + expected
    assert expected[-5:] == [0, 2, 2, 12_000_000_000, 1]  # half to even: 0.5 -> 0, 1.5 -> 2, 2.5 -> 2


def test_one_encoded_message_is_logged_as_write_logs_it(tmp_path, monkeypatch):
    """write_one (a bus transaction's path) and write_encoded of one message queue a lone tuple, not a batch:
    the file is byte for byte the one write() makes of the same messages (log times held back by a clock
    stepped back, publish times rounded alike, sequence numbers, chunks cut at the same message), and a
    closed log or an undeclared topic behaves alike."""
    import pytest

    from bench.log import runlog
    from bench.log.schema import BUS_TRANSACTION

    monkeypatch.setattr(runlog, "FLUSH_INTERVAL_S", 1e9)  # chunks by size only: the same on any machine
    monkeypatch.setattr(runlog, "CHUNK_BYTES", 8 * 1024)
    monkeypatch.setattr(runlog, "QUEUE_MESSAGES", 50)
    messages = [{"seq": i, "time": 1765000000.0 + i * 0.0003 + 0.5e-9, "pad": "x" * (i % 40)} for i in range(900)]
    paths = []
    for way in ("write", "write_one", "write_encoded"):
        clock = VirtualClock(1765000000.0)
        log = RunLog(tmp_path / f"{way}.mcap", clock, {"way": "same"}, topics=(BUS_TRANSACTION, PROCEDURE_EVENT))
        for i, message in enumerate(messages):
            clock._now = 1765000000.0 + (i * 0.0002 if i % 11 else i * 0.0001)  # now and then stepped back
            data = json.dumps(message, separators=(",", ":")).encode()
            if way == "write":
                log.write(BUS_TRANSACTION, message, at=message["time"])
            elif way == "write_one":
                log.write_one(BUS_TRANSACTION, message["time"], data)
            else:
                log.write_encoded(BUS_TRANSACTION, [message["time"]], [data])
            if i % 97 == 0:
                log.write(PROCEDURE_EVENT, {"time": clock.now()})
        with pytest.raises(ValueError, match="/mag/sample is not one of this run's topics"):
            log.write_one(MAG_SAMPLE, 0.0, b"{}")
        log.close()
        log.write_one(BUS_TRANSACTION, 0.0, b"{}")  # closed: nothing more is written
        assert log.message_count == 900 + 10
        paths.append(tmp_path / f"{way}.mcap")
    plain = paths[0].read_bytes()
    assert paths[1].read_bytes() == plain and paths[2].read_bytes() == plain
    with open(paths[0], "rb") as fh:
        assert len(make_reader(fh).get_summary().chunk_indexes) > 10
