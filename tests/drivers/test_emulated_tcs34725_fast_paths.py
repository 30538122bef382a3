"""The emulated TCS34725's fast paths give what its slow paths give, byte for byte and side effect for side effect.

- A read that does not wrap is one slice of the register file: the datasheet defines it register by register
  ("RGBC Channel Data Registers": reading a channel's low byte latches its high byte in a shadow register, which
  the next read of the high byte returns), so a slice must equal the same registers read one at a time, with the
  shadow left as they leave it, whatever the shadow held before and wherever the read starts and ends.
- A cycle's counts and thresholds are packed and unpacked with structs bound at import: the register file must
  hold what the map's Words.set writes, and the interrupt be judged on what Words.get reads.
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers import tcs34725_registers as regs
from drivers.emulated.tcs34725 import EmulatedTCS34725

AUTO_INCREMENT = 0xA0  # command byte: CMD, TYPE 01
STATUS, CDATAL = 0x13, 0x14


class SteadyLight:
    def face_illuminance_lux(self, normal_body, t0, t1):
        return 800.0 + 100.0 * t0


def chip() -> EmulatedTCS34725:
    tcs = EmulatedTCS34725(SteadyLight(), [0.0, 0.0, 1.0], dark_counts=3.0, noise_counts=2.0,
                           rng=np.random.default_rng(5))
    tcs.transaction(bytes([0x80 | 0x01, 0xC0]), 0, 0.0)  # ATIME: 64 cycles
    tcs.transaction(bytes([0x80 | 0x00, 0x03]), 0, 0.0)  # PON, AEN
    tcs.update(0.5)  # a few cycles latched
    return tcs


def byte_by_byte(tcs: EmulatedTCS34725, length: int) -> bytes:
    """The reads one register at a time, as the datasheet defines them."""
    return tcs._read_byte_by_byte(length)


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.integers(0, regs.REGISTER_SPACE - 1), st.integers(0, 40)), min_size=1, max_size=6))
def test_reads_anywhere_give_the_bytes_and_shadows_of_reading_register_by_register(reads):
    fast = chip()
    slow = chip()  # the same chip: made the same way from the same seed
    for start, length in reads:
        fast.pointer = slow.pointer = start
        assert fast._read(length) == byte_by_byte(slow, length)
        assert fast.pointer == slow.pointer and fast._shadow == slow._shadow
        fast.update(fast._now + 0.2)  # a new cycle latched between reads: a stale shadow shows
        slow.update(slow._now + 0.2)


@pytest.mark.parametrize("start", [CDATAL + 1, CDATAL + 3, STATUS])
def test_a_read_starting_at_a_latched_high_byte_returns_the_shadow(start):
    fast = chip()
    slow = chip()  # the same chip: made the same way from the same seed
    for tcs in (fast, slow):
        tcs.pointer = start - 1 if start != STATUS else CDATAL + 6
        tcs._read(1)  # a low byte alone: its high byte latched
        tcs.update(1.0)  # newer counts in the registers meanwhile
    fast.pointer = slow.pointer = start
    assert fast._read(9) == byte_by_byte(slow, 9) and fast._shadow == slow._shadow


def test_a_cycle_s_counts_and_the_thresholds_are_the_map_s_words():
    tcs = chip()
    regs.MAP.AILT.set(tcs.registers, [1234])
    regs.MAP.AIHT.set(tcs.registers, [54321])
    regs.MAP.PERS.APERS.set(tcs.registers, 1)  # one cycle out of range sets AINT (APERS 0: every cycle does)
    regs.MAP.STATUS.AINT.set(tcs.registers, 0)  # (set by the cycles before, under the reset thresholds 0..0)
    tcs._latch(0.0, 0.15, 0xC0)
    counts = list(regs.MAP.RGBC.get(tcs.registers))
    reference = chip()
    reference._normals, reference._normals_at = tcs._normals, tcs._normals_at - 1  # the same noise draw
    regs.MAP.AILT.set(reference.registers, [1234])
    regs.MAP.AIHT.set(reference.registers, [54321])
    regs.MAP.PERS.APERS.set(reference.registers, 1)
    light = SteadyLight().face_illuminance_lux(None, 0.0, 0.15)
    signal = light * regs.counts_per_lux(0xC0, 1) / (0.136 * 0.36 + 0.34 - 0.444 * 0.26)
    noise = reference._standard_normals()
    expected = [min(max(round(signal * f + 3.0 + 2.0 * z), 0), regs.full_scale_counts(0xC0))
                for f, z in zip((1.0, 0.36, 0.34, 0.26), noise, strict=True)]
    assert counts == expected and regs.MAP.STATUS.AVALID.get(tcs.registers) == 1
    assert regs.MAP.STATUS.AINT.get(tcs.registers) == 0 and 1234 <= counts[0] <= 54321
    regs.MAP.AILT.set(tcs.registers, [60000])  # the next cycle's count below the low threshold
    tcs._latch(0.15, 0.3, 0xC0)
    assert regs.MAP.STATUS.AINT.get(tcs.registers) == 1
