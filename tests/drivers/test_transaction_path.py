"""The layers a transaction goes through keep their behaviour with their fast paths (issue 12's speed targets).

- The retrying bus's first try is a straight call: what it retries, how often, with which back-off and which
  ``on_retry`` calls, stays what the module says (a NACK or a timeout retried ``retries`` times, 1 ms more
  back-off each time; a FIFO pop only after a NACK).
- The emulated bus works a transaction's wire time out once per shape: it is still 9 bit times a byte (8 data
  bits and the acknowledge, UM10204 I2C-bus specification §3.1.6) plus START and STOP, at the bus's speed now.
- A multi-register value decoded and encoded with one struct gives the words byte by byte would
  (AK8963 datasheet §8.3.4: HXL then HXH, two's complement, little-endian; RM-MPU-9250A-00 §4.37-4.38:
  FIFO_COUNTH holds bits 12:8, its upper bits read as anything).
- The emulated TCS34725's counts, in plain floats, are the module's formula as numpy worked it (the same random
  draws, rounded half to even, clipped to the integration's full scale: TCS34725 datasheet, "RGBC Timing
  Register": the maximum count is 1024 × (256 − ATIME), at most 65535).
- The AK8963 driver's adjustment factors follow the ASA it holds (AK8963 datasheet §8.3.11:
  Hadj = H × ((ASA − 128) × 0.5 / 128 + 1)).
"""

from __future__ import annotations

import numpy as np
import pytest

from bench.run.clock import VirtualClock
from bench.run.retrying_bus import BACKOFF_S, RetryingBus
from drivers import tcs34725_registers as tcs_regs
from drivers.ak8963 import AK8963
from drivers.emulated.bus import EmulatedI2CBus
from drivers.emulated.tcs34725 import G2_PER_CLEAR, SPECTRUM_FRACTIONS, EmulatedTCS34725
from drivers.i2c import I2CError, I2CNack, I2CTimeout
from drivers.register_values import Words


class FailingBus:
    """Fails with ``failures`` in turn, then answers zeros; counts the tries."""

    def __init__(self, failures):
        self.failures = list(failures)
        self.tries = 0

    def transfer(self, address, write, read_length=0):
        self.tries += 1
        if self.failures:
            raise self.failures.pop(0)
        return bytes(read_length)

    def close(self):
        pass


def retrying(failures, retries=3):
    clock = VirtualClock(0.0)
    calls = []
    bus = RetryingBus(FailingBus(failures), clock, lambda address, attempt, exc: calls.append((address, attempt,
                                                                                               str(exc))),
                      retries=retries)
    return bus, clock, calls


def test_a_transaction_that_succeeds_at_once_is_tried_once_and_waits_for_nothing():
    bus, clock, calls = retrying([])
    assert bus.transfer(0x68, b"\x75", 1) == b"\x00"
    assert (bus.inner.tries, bus.retried, calls, clock.now()) == (1, 0, [], 0.0)


def test_each_retry_is_reported_with_its_attempt_number_after_a_growing_back_off():
    bus, clock, calls = retrying([I2CNack("n1", 0x68), I2CTimeout("t2", 0x68)])
    assert bus.transfer(0x68, b"\x75", 2) == b"\x00\x00"
    assert bus.inner.tries == 3 and bus.retried == 2
    assert calls == [(0x68, 1, "n1"), (0x68, 2, "t2")]
    assert clock.now() == pytest.approx(BACKOFF_S * (1 + 2))


def test_after_retries_more_tries_the_last_error_stands():
    bus, clock, calls = retrying([I2CNack("first", 0x0C), I2CNack("second", 0x0C), I2CTimeout("last", 0x0C)],
                                 retries=2)
    with pytest.raises(I2CTimeout, match="last"):
        bus.transfer(0x0C, b"\x02", 8)
    assert bus.inner.tries == 3 and [attempt for _, attempt, _ in calls] == [1, 2]


def test_no_retries_means_the_first_error_stands_at_once():
    bus, clock, calls = retrying([I2CNack("only", 0x29)], retries=0)
    with pytest.raises(I2CNack, match="only"):
        bus.transfer(0x29, b"\xb3", 9)
    assert (bus.inner.tries, calls, clock.now()) == (1, [], 0.0)


def test_an_error_that_is_not_transient_is_not_retried():
    bus, _, calls = retrying([I2CError("broken", 0x68)])
    with pytest.raises(I2CError, match="broken"):
        bus.transfer(0x68, b"\x75", 1)
    assert bus.inner.tries == 1 and calls == []


def test_a_fifo_pop_is_retried_after_a_nack_but_not_after_a_timeout():
    bus, _, _ = retrying([I2CNack("nack", 0x68)])
    assert bus.transfer_without_retry(0x68, b"\x74", 14) == bytes(14) and bus.inner.tries == 2
    bus, _, _ = retrying([I2CTimeout("timeout", 0x68)])
    with pytest.raises(I2CTimeout):
        bus.transfer_without_retry(0x68, b"\x74", 14)
    assert bus.inner.tries == 1


class Echo:
    def __init__(self):
        self.seen = []

    def transaction(self, write, read_length, now):
        self.seen.append((type(write), write, now))
        return bytes(i & 0xFF for i in range(read_length))


@pytest.mark.parametrize("write_length, read_length", [(1, 0), (1, 2), (2, 0), (1, 8), (1, 280)])
def test_a_transaction_takes_nine_bit_times_a_byte_and_start_and_stop_at_the_speed_the_bus_has_now(write_length,
                                                                                                   read_length):
    clock = VirtualClock(0.0)
    bus = EmulatedI2CBus(clock)
    bus.attach(0x68, Echo())
    frames = 1 + write_length + (1 + read_length if read_length else 0)  # address, writes, address again, reads
    for speed_hz in (400_000.0, 100_000.0, 400_000.0):
        bus.speed_hz = speed_hz
        before = clock.now()
        bus.transfer(0x68, bytes(write_length), read_length)
        assert clock.now() - before == pytest.approx((frames * 9 + 2) / speed_hz, rel=1e-12)


def test_the_device_gets_bytes_whatever_the_caller_wrote_with_and_the_time_the_transaction_started():
    clock = VirtualClock(1.0)
    bus = EmulatedI2CBus(clock)
    device = Echo()
    bus.attach(0x0C, device)
    assert bus.transfer(0x0C, bytearray(b"\x02"), 3) == b"\x00\x01\x02"
    assert bus.transfer(0x0C, b"\x03", 1) == b"\x00"
    assert [(kind, write) for kind, write, _ in device.seen] == [(bytes, b"\x02"), (bytes, b"\x03")]
    assert device.seen[0][2] == 1.0 and device.seen[1][2] > 1.0
    with pytest.raises(I2CNack, match="0x0d"):
        bus.transfer(0x0D, b"\x00", 1)


def _word_by_word(data: bytes, words: Words) -> tuple[int, ...]:
    """The words as the datasheets define them: two bytes each, in the value's byte order, masked to its bits."""
    values = [int.from_bytes(data[i:i + 2], words.byteorder, signed=words.signed) for i in range(0, len(data), 2)]
    return tuple(v if words.signed else v & ((1 << words.valid_bits) - 1) for v in values)


@pytest.mark.parametrize("words", [Words("H", "HXL", 3, byteorder="little"),
                                   Words("ACCEL", "ACCEL_XOUT_H", 3),
                                   Words("FIFO_COUNT", "FIFO_COUNTH", signed=False, valid_bits=13),
                                   Words("RGBC", "CDATAL", 4, byteorder="little", signed=False)])
def test_a_value_decodes_and_encodes_as_word_by_word(words):
    rng = np.random.default_rng(5)
    for _ in range(200):
        data = rng.integers(0, 256, words.length, dtype=np.uint8).tobytes()
        values = words.decode(data)
        assert values == _word_by_word(data, words)
        assert words.decode(list(data)) == values  # register values as a list of ints decode the same
        assert _word_by_word(words.encode(values), words) == values
    with pytest.raises(ValueError, match="bytes"):
        words.decode(bytes(words.length + 1))
    high = (1 << 15) if words.signed else (1 << words.valid_bits)
    with pytest.raises(ValueError, match="values in"):
        words.encode([high] * words.count)
    with pytest.raises(ValueError, match="values in"):
        words.encode([0] * (words.count + 1))


class Steady:
    """A face lit by a fixed illuminance."""

    def __init__(self, lux):
        self.lux = lux

    def face_illuminance_lux(self, normal_body, t0, t1):
        return self.lux


@pytest.mark.parametrize("atime, gain", [(0xF6, 1), (0xC0, 16), (0x00, 60)])
def test_the_emulated_light_counts_are_the_formula_rounded_half_to_even_and_clipped(atime, gain):
    noise, dark, responsivity = 2.5, 3.0, 0.9
    for lux in (0.0, 0.4, 17.3, 250.0, 3.0e3, 2.0e5):
        chip = EmulatedTCS34725(Steady(lux), (0, 0, 1), responsivity, dark, noise, np.random.default_rng(11))
        chip.registers[tcs_regs.MAP.CONTROL.address] = tcs_regs.MAP.CONTROL.AGAIN.encode(tcs_regs.GAINS.index(gain))
        draws = np.random.default_rng(11).normal(0.0, noise, 4)  # the chip's first draw, from the same seed
        chip._latch(0.0, 0.1, atime)
        signal = responsivity * lux * tcs_regs.counts_per_lux(atime, gain) / G2_PER_CLEAR
        expected = np.clip(np.round(signal * SPECTRUM_FRACTIONS + dark + draws), 0,
                           tcs_regs.full_scale_counts(atime)).astype(int)
        assert tcs_regs.MAP.RGBC.get(chip.registers) == tuple(expected.tolist())


def test_the_magnetometer_driver_adjusts_by_the_asa_it_holds_now():
    ak = AK8963(bus=None, clock=None)
    data = (1000).to_bytes(2, "little", signed=True) * 3 + bytes([0x10])  # HX = HY = HZ = 1000, ST2.BITM 16-bit
    first = ak.decode(data).field_uT
    assert first.tolist() == pytest.approx([150.0, 150.0, -150.0])  # 0.15 µT a count, ASA 128: no adjustment
    ak.asa = (176, 128, 64)  # adjustment 1.1875, 1.0, 0.75 (HX, HY, HZ; HX lies along accel +Y)
    assert ak.decode(data).field_uT.tolist() == pytest.approx([150.0, 150.0 * 1.1875, -150.0 * 0.75])
    ak.asa = (128, 128, 128)
    assert ak.decode(data).field_uT.tolist() == first.tolist()
