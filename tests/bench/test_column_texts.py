"""The texts of a drain's counts and scaled values, looked up by count: always each value's own repr.

The cache is keyed by column and count, so these tests give it what would fool a cache that trusted the
count alone: a count scaled by another range, one count with two values in one drain, -0.0 beside +0.0,
values that are no function of their counts at all, and the non-finite floats json.dumps writes its own way.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from bench.log.column_texts import ScaledTexts, count_texts, float_text


def columns(rng, n: int, scale: float = 1 / 16384.0):
    counts = rng.integers(-32768, 32768, (n, 7))
    return counts, counts * scale


def expected(counts, values):
    return ([[str(c) for c in column] for column in counts.T.tolist()],
            [[json.dumps(v) for v in column] for column in values.T.tolist()])


def test_every_sixteen_bit_count_has_its_own_text():
    table = count_texts()
    assert len(table) == 65536
    assert (table[0], table[32768], table[65535]) == ("-32768", "0", "32767")
    assert all(table[i] == str(i - 32768) for i in range(0, 65536, 997))


def test_the_texts_are_each_values_repr_drain_after_drain_as_the_cache_fills():
    rng = np.random.default_rng(1)
    texts = ScaledTexts()
    for _ in range(20):
        counts, values = columns(rng, 25)
        counts[:, :3] = rng.integers(-30, 30, (25, 3))  # few distinct counts: looked up from the cache
        values[:, :3] = counts[:, :3] / 16384.0
        assert texts.texts(counts, values) == expected(counts, values)


@pytest.mark.parametrize("scale", [1 / 2048.0, 1 / 131.0, 0.0])
def test_a_count_scaled_by_another_range_gets_the_new_values_text(scale):
    rng = np.random.default_rng(2)
    texts = ScaledTexts()
    counts, values = columns(rng, 40)
    texts.texts(counts, values)
    assert texts.texts(counts, counts * scale) == expected(counts, counts * scale)


def test_one_count_with_two_values_in_one_drain_gives_each_its_own():
    counts = np.zeros((4, 7), dtype=np.int64)
    values = np.array([[0.5] * 7, [0.25] * 7, [0.5] * 7, [-0.0] * 7])
    assert ScaledTexts().texts(counts, values) == expected(counts, values)


def test_minus_zero_and_the_non_finite_floats_are_written_as_json_dumps_writes_them():
    counts = np.zeros((5, 7), dtype=np.int64)
    values = np.array([[-0.0] * 7, [0.0] * 7, [np.inf] * 7, [-np.inf] * 7, [np.nan] * 7])
    got = ScaledTexts().texts(counts, values)[1]
    assert got[0] == ["-0.0", "0.0", "Infinity", "-Infinity", "NaN"]
    assert [float_text(v) for v in (1e-300, 1.8e9 + 0.1, -2.5)] == [repr(v) for v in (1e-300, 1.8e9 + 0.1, -2.5)]


def test_values_that_are_no_function_of_their_counts_are_still_each_their_own():
    rng = np.random.default_rng(3)
    texts = ScaledTexts()
    for _ in range(5):
        counts = rng.integers(-3, 3, (30, 7))
        values = rng.normal(size=(30, 7))
        assert texts.texts(counts, values) == expected(counts, values)


def test_counts_beyond_sixteen_bits_have_no_entry():
    counts = np.zeros((2, 7), dtype=np.int64)
    values = np.zeros((2, 7))
    for beyond in (32768, -32769, 1 << 40):
        counts[1, 6] = beyond
        assert ScaledTexts().texts(counts, values) is None
