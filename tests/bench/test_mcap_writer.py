"""The run log's own MCAP writer: what it writes is read whole by the mcap package's reader, every CRC and index
checked there and by the bench's reader, and a bus transaction's hand-made JSON is json.dumps' own."""

from __future__ import annotations

import json

from mcap.reader import make_reader

from bench.log.logfile import summarise, verify
from bench.log.mcap_reader import McapFile
from bench.log.runlog import RunLog
from bench.log.schema import BUS_TRANSACTION, MAG_SAMPLE, PROCEDURE_EVENT
from bench.run.clock import VirtualClock
from bench.run.recording_bus import RecordingBus


def _write(path, clock) -> list[tuple[str, int, bytes]]:
    """Three topics interleaved over 3.5 s, batches reaching back before the clock; what went in (with the
    times the messages are of: their publish times)."""
    log = RunLog(path, clock, {"procedure": "record", "serial": "S"})
    sent = []
    for i in range(350):
        clock.sleep(0.01)
        times = [clock.now() - 0.01 + k * 0.001 for k in range(10)]
        payloads = [json.dumps({"sample_time": t, "i": i, "k": k}).encode() for k, t in enumerate(times)]
        log.write_encoded(MAG_SAMPLE, times, payloads)
        sent += [("/mag/sample", round(t * 1e9), p) for t, p in zip(times, payloads, strict=True)]
        event = {"time": clock.now(), "step": "s", "event": "e", "message": f"m{i}"}
        log.write(PROCEDURE_EVENT, event)
        sent.append(("/procedure/event", round(clock.now() * 1e9), json.dumps(event, separators=(",", ":")).encode()))
    log.close({"outcome": "PASS", "measurements": "[]"})
    return sent


def test_an_independent_reader_reads_every_message_with_every_crc_checked(tmp_path, monkeypatch):
    from bench.log import runlog

    monkeypatch.setattr(runlog, "CHUNK_BYTES", 64 * 1024)  # chunks of 64 KiB: the 3.5 s take several
    path = tmp_path / "run.mcap"
    sent = _write(path, VirtualClock(1.8e9))
    with path.open("rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        read = list(reader.iter_messages(log_time_order=False))
        got = [(c.topic, m.publish_time, m.data) for _, c, m in read]
        log_times = [m.log_time for _, _, m in read]
        summary = reader.get_summary()
    with path.open("rb") as fh:
        sequences = [m.sequence for _, _, m in make_reader(fh).iter_messages(topics=["/mag/sample"],
                                                                            log_time_order=False)]
    assert got == sent
    assert log_times == sorted(log_times)  # when the bench wrote them: never backwards in the file
    assert sequences == list(range(3500))
    stats = summary.statistics
    assert stats.message_count == len(sent) and stats.metadata_count == 2
    assert stats.chunk_count == len(summary.chunk_indexes) >= 4
    assert all(c.uncompressed_size < 64 * 1024 + 4096 for c in summary.chunk_indexes)  # cut by size
    with McapFile(path) as mcap:
        assert mcap.data_section_crc_ok(mcap.summary()) is True
    assert verify(path) == ["the log holds no /result message: the run did not end normally"]  # only that
    assert summarise(path).message_count == len(sent)


class _Log:
    def __init__(self):
        self.got = []

    def write_encoded(self, topic, times, payloads):
        self.got.append((topic, times, payloads))


class _Clock:
    def now(self) -> float:
        return 1797496488.0835783


class _Bus:
    def transfer(self, address, write, read_length=0):
        return bytes(range(read_length))


def test_a_bus_transaction_is_encoded_as_json_dumps_encodes_it():
    log = _Log()
    bus = RecordingBus(_Bus(), log, _Clock(), 'emu"lated é')
    bus._record(3, 1797496488.0834835, 0x68, bytearray(b"\x3b"), 2, b"\x01\x02", "ok", "")
    bus._record(4, 1797496488.0834835, 0x0C, b"\x03\x04", 0, b"", "nack", 'no "ack" é\n')
    bus.transfer(0x68, b"\x75", 1)
    expected = [
        {"seq": 3, "time": 1797496488.0834835, "end": 1797496488.0835783, "bus": 'emu"lated é', "address": 104,
         "write": "Ow==", "read_length": 2, "read": "AQI=", "status": "ok"},
        {"seq": 4, "time": 1797496488.0834835, "end": 1797496488.0835783, "bus": 'emu"lated é', "address": 12,
         "write": "AwQ=", "read_length": 0, "read": "", "status": "nack", "error": 'no "ack" é\n'},
        {"seq": 0, "time": 1797496488.0835783, "end": 1797496488.0835783, "bus": 'emu"lated é', "address": 104,
         "write": "dQ==", "read_length": 1, "read": "AA==", "status": "ok"},
    ]
    assert [topic for topic, _, _ in log.got] == [BUS_TRANSACTION] * 3
    assert [p for _, _, (p,) in log.got] == [json.dumps(m, separators=(",", ":")).encode() for m in expected]
    assert [t for _, (t,), _ in log.got] == [m["time"] for m in expected]


def test_every_summary_offset_points_at_a_group_that_is_there(tmp_path):
    """MCAP spec, Summary Offset: "the location of a group of records of the same opcode in the summary section".
    A log has no attachments, so it has no offset for the attachment index group (pymcap-cli doctor: an error)."""
    from mcap.records import SummaryOffset
    from mcap.stream_reader import StreamReader

    path = tmp_path / "run.mcap"
    _write(path, VirtualClock(1.8e9))
    data = path.read_bytes()
    offsets = [r for r in StreamReader(path.open("rb")).records if isinstance(r, SummaryOffset)]
    assert {o.group_opcode for o in offsets} == {0x03, 0x04, 0x0B, 0x08, 0x0D}  # schema channel stats chunk metadata
    for o in offsets:
        assert o.group_length > 0 and data[o.group_start] == o.group_opcode
