"""Repeated TCS34725 readings that disagree: what a corrupted byte does, and what noise does not."""

from bench.analysis.light_plausibility import disagreeing
from drivers.tcs34725 import RgbcReading


def readings(*clears, atime=0xC0, red=700):
    return [RgbcReading(c, red, 650, 500, atime, 1) for c in clears]


def test_repeats_within_noise_agree():
    assert disagreeing(readings(2120, 2123, 2118), noise_counts=2.0) == []
    assert disagreeing(readings(20, 22, 19, 21, 18, 20, 23, 21)) == []  # a dark frame, noise from the repeats


def test_a_corrupted_high_byte_stands_out():
    assert disagreeing(readings(2120, 2120 ^ 0x5A00, 2118), noise_counts=2.0) == [1]
    assert disagreeing(readings(20, 22, 19, 21, 18, 23060, 23, 21)) == [5]


def test_a_corrupted_channel_other_than_clear_stands_out():
    rs = readings(2120, 2123, 2118)
    rs[2] = RgbcReading(2118, 700 ^ 0x5A00, 650, 500, 0xC0, 1)
    assert disagreeing(rs, noise_counts=2.0) == [2]


def test_a_count_beyond_the_integration_s_full_scale_is_impossible():
    # 24 ms (ATIME 0xF6): 10 cycles, at most 10 240 counts
    assert disagreeing(readings(9000, 9000 ^ 0x5A00 & 0xFFFF, atime=0xF6)[:2]) == [1]


def test_a_lamp_s_slow_drift_of_a_percent_is_not_corruption():
    assert disagreeing(readings(30000, 30150, 30300), noise_counts=2.0) == []
