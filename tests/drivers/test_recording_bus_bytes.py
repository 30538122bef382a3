"""The recording bus's hand-encoded /bus/transaction messages are the bytes json.dumps makes of them.

bench.log.schema's message: seq, time, end, bus, address, write and read in base64, read_length, status, and an
error for a failed transaction; the recording bus formats them by hand for speed (one message per transaction),
so each kind of outcome is compared with ``json.dumps(message, separators=(",", ":"))`` here.
"""

import base64
import json

import pytest

from bench.run.clock import VirtualClock
from bench.run.recording_bus import RecordingBus
from drivers.i2c import I2CNack, I2CTimeout


class RawLog:
    def __init__(self):
        self.payloads = []

    def write_encoded(self, topic, times, payloads):
        self.payloads += [(topic, bytes(p)) for p in payloads]


class ScriptedBus:
    """Answers each transfer with the next of ``outcomes``: bytes, or an exception to raise; 1 ms on the clock."""

    def __init__(self, clock, outcomes):
        self.clock, self.outcomes = clock, list(outcomes)

    def transfer(self, address, write, read_length=0):
        self.clock.advance(1e-3)
        outcome = self.outcomes.pop(0)
        if isinstance(outcome, Exception):
            raise outcome
        return outcome


def expected(seq, t, end, address, write, read_length, read, status, error=""):
    message = {"seq": seq, "time": t, "end": end, "bus": "bus \"A\"", "address": address,
               "write": base64.b64encode(write).decode(), "read_length": read_length,
               "read": base64.b64encode(read).decode(), "status": status}
    if error:
        message["error"] = error
    return json.dumps(message, separators=(",", ":")).encode()


def test_every_outcome_is_encoded_as_json_dumps_encodes_it():
    clock = VirtualClock(1797534944.7052453)
    outcomes = [bytes(range(14)), b"", I2CNack("device 0x0c did not acknowledge: \"busy\"", 0x0C),
                I2CTimeout("the FIFO read returned 3 of 14 bytes", 0x68), bytes([0xFF]) * 200]
    log = RawLog()
    bus = RecordingBus(ScriptedBus(clock, outcomes), log, clock, "bus \"A\"")
    want = []
    for seq, (address, write, read_length) in enumerate([(0x68, b"\x3b", 14), (0x68, bytearray(b"\x6a\x40"), 0),
                                                        (0x0C, b"\x02", 8), (0x68, b"\x74", 14),
                                                        (0x68, b"\x74", 200)]):
        t = clock.now()
        outcome = outcomes[seq]
        if isinstance(outcome, Exception):
            with pytest.raises(type(outcome)):
                bus.transfer(address, write, read_length)
            status = "nack" if isinstance(outcome, I2CNack) else "timeout"
            want.append(expected(seq, t, clock.now(), address, bytes(write), read_length, b"", status, str(outcome)))
        else:
            assert bus.transfer(address, write, read_length) == outcome
            want.append(expected(seq, t, clock.now(), address, bytes(write), read_length, outcome, "ok"))
    assert [p for _, p in log.payloads] == want


class ScriptedClock:
    """Tells the times given, one per call of now()."""

    def __init__(self, times):
        self.times = list(times)

    def now(self):
        return self.times.pop(0)


def test_a_start_that_equals_the_last_end_is_written_as_that_float_is_even_at_zero():
    """A transaction starting when the one before it ended reuses that end's text; -0.0 equals 0.0 but reads
    otherwise, and a start after a different end is its own repr."""
    # (start, end) of each transaction: equal to the end before, -0.0 after 0.0, unequal, equal again
    spans = [(5.0, 0.0), (-0.0, -0.0), (-0.0, 0.1), (0.1, 0.30000000000000004), (0.3, 1797534944.7052453),
             (1797534944.7052453, 1797534944.7052453)]
    clock = ScriptedClock([t for span in spans for t in span])
    log = RawLog()
    bus = RecordingBus(ScriptedBus(VirtualClock(0.0), [b"\x01"] * len(spans)), log, clock, "bus \"A\"")
    for _ in spans:
        bus.transfer(0x0C, b"\x02", 1)
    assert [p for _, p in log.payloads] == [expected(seq, t, end, 0x0C, b"\x02", 1, b"\x01", "ok")
                                            for seq, (t, end) in enumerate(spans)]
    assert b'"time":-0.0,"end":-0.0' in log.payloads[1][1] and b'"time":0.3,' in log.payloads[4][1]
