"""The MCAP run log: readable by any MCAP reader, and recoverable after a crash."""

import json
import subprocess
import sys
import textwrap

from mcap.reader import NonSeekingReader, make_reader

from bench.log.runlog import RunLog
from bench.log.schema import IMU_SAMPLE, PROCEDURE_EVENT, with_metadata_crc
from bench.run.clock import VirtualClock


def test_messages_schemas_and_metadata_round_trip(tmp_path):
    clock = VirtualClock(100.0)
    log = RunLog(tmp_path / "run.mcap", clock, {"procedure": "p", "serial": "S"})
    log.write(PROCEDURE_EVENT, {"time": 100.0, "step": "s", "event": "e", "message": "m"})
    clock.sleep(0.5)
    log.write(IMU_SAMPLE, {"sample_time": 100.5, "accel_counts": [1, 2, 3]})
    log.close({"outcome": "PASS"})
    with open(tmp_path / "run.mcap", "rb") as fh:
        reader = make_reader(fh)
        got = [(ch.topic, m.log_time, json.loads(m.data)) for _, ch, m in reader.iter_messages()]
        schemas = {s.name: json.loads(s.data) for s in reader.get_summary().schemas.values()}
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    assert got[0][0] == "/procedure/event" and got[1] == ("/imu/sample", 100_500_000_000,
                                                           {"sample_time": 100.5, "accel_counts": [1, 2, 3]})
    assert schemas["adcs_bench.ImuSample"]["type"] == "object"
    # each metadata record carries the CRC of its other entries (the summary-only readers check it)
    assert meta == {"run": with_metadata_crc({"procedure": "p", "serial": "S"}),
                    "result": with_metadata_crc({"outcome": "PASS"})}
    assert set(meta["run"]) == {"procedure", "serial", "crc32"} and len(meta["run"]["crc32"]) == 8


def test_a_killed_writer_leaves_all_but_the_last_second(tmp_path):
    path = tmp_path / "run.mcap"
    script = textwrap.dedent(f"""
        import os
        from bench.run.clock import VirtualClock
        from bench.log.schema import IMU_SAMPLE
        from bench.log.runlog import RunLog
        clock = VirtualClock(0.0)
        log = RunLog({str(path)!r}, clock, {{}})
        for i in range(10_000):  # 10 s of data at 1 kHz
            clock.sleep(0.001)
            log.write(IMU_SAMPLE, {{"sample_time": clock.now(), "i": i}})
        os.kill(os.getpid(), 9)
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True)
    assert proc.returncode == -9
    saved = []
    with open(path, "rb") as fh:
        try:
            for record in NonSeekingReader(fh).iter_messages(log_time_order=False):
                saved.append(json.loads(record[2].data)["i"])
        except Exception:
            pass  # the file has no footer: the reader stops where the damage begins
    assert saved == list(range(len(saved)))
    assert len(saved) >= 9_000


def test_no_chunk_spans_a_second_of_log_time(tmp_path):
    clock = VirtualClock(1000.0)
    log = RunLog(tmp_path / "run.mcap", clock, {})
    for i in range(5000):  # 5 s of samples, each batch with times reaching back before the clock
        clock.sleep(0.001)
        if i % 20 == 0:
            log.write_encoded(IMU_SAMPLE, [clock.now() - 0.02 + k * 0.001 for k in range(20)], [b"{}"] * 20)
        log.write(PROCEDURE_EVENT, {"time": clock.now()})
    log.close()
    from mcap.reader import make_reader
    with open(tmp_path / "run.mcap", "rb") as fh:
        chunks = make_reader(fh).get_summary().chunk_indexes
    assert len(chunks) >= 5
    assert all(c.message_end_time - c.message_start_time < 1_000_000_000 for c in chunks)


def test_numpy_values_in_a_message_are_logged_as_plain_json(tmp_path):
    import numpy as np

    log = RunLog(tmp_path / "run.mcap", VirtualClock(0.0), {})
    log.write(PROCEDURE_EVENT, {"time": 0.0, "step": "s", "event": "e", "message": "m",
                                "fields": {"still": np.bool_(False), "n": np.int64(3), "v": np.arange(3.0)}})
    log.close()
    with open(tmp_path / "run.mcap", "rb") as fh:
        (message,) = [json.loads(m.data) for _, _, m in make_reader(fh).iter_messages()]
    assert message["fields"] == {"still": False, "n": 3, "v": [0.0, 1.0, 2.0]}
