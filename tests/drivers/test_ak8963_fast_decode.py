"""The AK8963 driver's judgement of a poll's 8 bytes (ST1, HXL..HZH, ST2) takes a fast path for a plain new
measurement: it must give the reading the plain path gives (:meth:`AK8963.decode` of HXL..ST2, with DOR from
ST1), float for float, and leave every other case (no DRDY, reserved bits, BITM not as set up) as it was."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.ak8963 import AK8963, ST1_RESERVED, ST2_RESERVED
from drivers.emulated.bus import EmulatedI2CBus
from drivers.registers import BYTE_MASK

DRDY, DOR = 0x01, 0x02  # ST1 (datasheet §8.3.2)
BITM, HOFL = 0x10, 0x08  # ST2 (§8.3.5)


class NoClock:
    def sleep(self, seconds):
        pass

    def now(self):
        return 0.0


def plain_reading(driver: AK8963, data: bytes):
    """What reading_from gave before its fast path, written out from decode (the plain path)."""
    st1, st2 = data[0], data[7]
    if st1 & ST1_RESERVED:
        return "garbled-st1"
    if not st1 & DRDY:
        return None
    if st2 & ST2_RESERVED or bool(st2 & BITM) != (driver.bits == 16):
        return "garbled-st2"
    return driver.decode(data[1:], bool(st1 & DOR))


def same(a, b) -> bool:
    return (a.field_uT.dtype == b.field_uT.dtype and a.field_uT.tobytes() == b.field_uT.tobytes()
            and a.raw_counts == b.raw_counts and type(a.raw_counts[0]) is int and a.overflow is b.overflow
            and a.data_overrun is b.data_overrun and a.garbled == b.garbled)


@settings(max_examples=400, deadline=None)
@given(st.integers(0, BYTE_MASK), st.lists(st.integers(0, BYTE_MASK), min_size=6, max_size=6),
       st.integers(0, BYTE_MASK), st.sampled_from([14, 16]),
       st.tuples(*[st.integers(0, BYTE_MASK)] * 3))
def test_a_poll_is_judged_and_decoded_as_the_plain_path_does(st1, h, st2, bits, asa):
    driver = AK8963(EmulatedI2CBus(NoClock()), NoClock())
    driver.bits, driver.asa = bits, asa
    data = bytes([st1, *h, st2])
    expected, got = plain_reading(driver, data), driver.reading_from(data)
    if expected is None:
        assert got is None
    elif isinstance(expected, str):
        assert got is not None and got.garbled.startswith("ST1" if expected == "garbled-st1" else "ST2")
    else:
        assert same(got, expected), (got, expected)


def test_plain_measurements_at_the_extremes_are_the_plain_path_s():
    driver = AK8963(EmulatedI2CBus(NoClock()), NoClock())
    driver.asa = (255, 0, 128)
    for raw in ((-32768, 0, 32767), (32767, -32768, -1), (0, 0, 0)):
        for st1 in (DRDY, DRDY | DOR):
            for st2 in (BITM, BITM | HOFL):
                data = bytes([st1]) + np.array(raw, "<i2").tobytes() + bytes([st2])
                got = driver.reading_from(data)
                assert same(got, plain_reading(driver, data))
                assert got.raw_counts == raw and got.overflow == bool(st2 & HOFL)
                assert got.data_overrun == bool(st1 & DOR)


def test_a_longer_buffer_is_judged_on_its_first_eight_bytes():
    driver = AK8963(EmulatedI2CBus(NoClock()), NoClock())
    data = bytes([DRDY, 1, 0, 2, 0, 3, 0, BITM])
    assert same(driver.reading_from(data + b"\xff\xff"), driver.reading_from(data))


def plain_readings_in_frames(driver: AK8963, frames) -> list:
    """What readings_in_frames gave before it scanned the frames as bytes: numpy's flagged rows, each judged."""
    frames = np.asarray(frames, dtype=np.uint8)
    if frames.ndim != 2 or frames.shape[1] < 8:
        return []
    flagged = np.flatnonzero((frames[:, 0] & (DRDY | ST1_RESERVED)) != 0)
    out = []
    for i in flagged.tolist():
        reading = driver.reading_from(frames[i, :8].tobytes())
        if reading is not None:
            out.append((i, reading))
    return out


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 40), st.integers(8, 14), st.data())
def test_the_measurements_in_fifo_frames_are_those_the_plain_scan_finds(n, width, data):
    driver = AK8963(EmulatedI2CBus(NoClock()), NoClock())
    st1 = st.sampled_from([0x00, DRDY, DRDY | DOR, DOR, 0x04, 0x80])  # mostly plain, some garbled
    rows = [[data.draw(st1), *data.draw(st.lists(st.integers(0, BYTE_MASK), min_size=width - 1,
                                                 max_size=width - 1))] for _ in range(n)]
    frames = np.array(rows, dtype=np.uint8).reshape(n, width)
    got, expected = driver.readings_in_frames(frames), plain_readings_in_frames(driver, frames)
    assert [i for i, _ in got] == [i for i, _ in expected]
    assert all(same(a, b) for (_, a), (_, b) in zip(got, expected, strict=True))


def test_frames_too_narrow_or_not_a_table_hold_no_measurement():
    driver = AK8963(EmulatedI2CBus(NoClock()), NoClock())
    assert driver.readings_in_frames(np.ones((3, 7), np.uint8)) == []
    assert driver.readings_in_frames(np.ones(8, np.uint8)) == []
    assert [i for i, _ in driver.readings_in_frames([[DRDY, 0, 0, 0, 0, 0, 0, BITM]] * 2)] == [0, 1]
