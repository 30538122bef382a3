"""The TCS34725 driver's streaming read (STATUS, CDATAL..BDATAH in one burst) unpacks the 9 bytes at once: it must
give the reading the plain decode gives (AVALID from STATUS, C, R, G, B by the map's RGBC words), send the same
command byte, and still refuse a reply of another length as the plain decode does."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers import tcs34725_registers as regs
from drivers.tcs34725 import TCS34725, RgbcReading

AVALID = 0x01  # STATUS bit 0


class CannedBus:
    """Answers every transfer with the next canned reply, keeping what was sent."""

    def __init__(self, *replies: bytes):
        self.replies, self.sent = list(replies), []

    def transfer(self, address, write, read_length=0):
        self.sent.append((address, bytes(write), read_length))
        return self.replies.pop(0)


class NoClock:
    def now(self):
        return 0.0

    def sleep(self, seconds):
        pass


@settings(max_examples=300, deadline=None)
@given(st.integers(0, 255), st.lists(st.integers(0, 255), min_size=8, max_size=8), st.sampled_from(regs.GAINS),
       st.integers(0, 255))
def test_a_streaming_read_is_the_plain_decode_of_its_bytes(status, data, gain, atime):
    reply = bytes([status, *data])
    sensor = TCS34725(CannedBus(reply), NoClock())
    sensor.atime, sensor.gain = atime, gain
    got = sensor.read_continuous()
    expected = (RgbcReading(*regs.MAP.RGBC.decode(reply[1:]), atime, gain)
                if regs.MAP.STATUS.AVALID.decode(status) else None)
    assert got == expected and (got is None or all(type(v) is int for v in (got.clear, got.red, got.green, got.blue)))
    assert sensor.bus.sent == [(regs.ADDRESS, bytes([regs.COMMAND | regs.AUTO_INCREMENT | 0x13]), 9)]


def test_a_short_reply_is_refused_as_the_plain_decode_refuses_it():
    sensor = TCS34725(CannedBus(bytes([AVALID, 1, 2, 3])), NoClock())
    with pytest.raises(ValueError, match="RGBC takes 8 bytes, not 3"):
        sensor.read_continuous()
    assert TCS34725(CannedBus(bytes([0, 1, 2])), NoClock()).read_continuous() is None  # no AVALID: nothing decoded
