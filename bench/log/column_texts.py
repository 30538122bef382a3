"""The JSON text of a FIFO drain's count columns and of the values they scale to, by table look-up.

A drain's message (bench.log.imu_samples) is mostly numbers: per sample seven 16-bit counts (accel x, y, z,
temperature, gyro x, y, z: the FIFO's order) and the seven values they scale to (g, °C, °/s). Formatting them one by one
(``str`` of each count, ``repr`` of each float) was most of the message's cost, and most of the log writer
process's time in a 1 kHz recording. Here the text of each is looked up in numpy object arrays, a drain's
worth at once:

- a count's text is ``str(count)``, from a table of every 16-bit value, made once (:func:`count_texts`);
- a scaled value's text is ``repr(value)``, cached per column and count in :class:`ScaledTexts`: a column's
  value is its count times a scale (its range's), so a count keeps giving the same float and its repr is
  made once. The cache never trusts that: each entry holds the float's bits beside its text, and a value
  whose bits differ from its count's entry (the range changed, a calibrated value, -0.0) is formatted
  afresh, so the text is always the value's own repr, whatever the values are.

Counts beyond 16 bits have no entry: :meth:`ScaledTexts.texts` gives None, and the caller formats them one
by one as before.
"""

from __future__ import annotations

import json
import math
from functools import cache

import numpy as np

COLUMNS = 7  # a drain's count and value columns (the FIFO's order: accel x, y, z, temperature, gyro x, y, z)
_SPAN = 1 << 16  # entries per column: every 16-bit count
_BIAS = 1 << 15  # a count's entry is count + _BIAS (-32768 .. 32767 -> 0 .. 65535)
_COLUMN_BASES = np.arange(COLUMNS, dtype=np.int64) * _SPAN  # column k's entries start at k * _SPAN


@cache
def count_texts() -> np.ndarray:
    """``str(c)`` of every 16-bit count c, at ``c + 32768`` (made once per process: some 10 ms)."""
    return np.array([str(c) for c in range(-_BIAS, _BIAS)], dtype=object)


def float_text(value: float) -> str:
    """A float as json.dumps writes it: its repr, or NaN / Infinity / -Infinity."""
    return repr(value) if math.isfinite(value) else json.dumps(value)


class ScaledTexts:
    """The texts of a drain's counts and scaled values, looked up (see the module's docstring). One per
    encoder: its cache fills with what the encoder's drains hold (at rest a few hundred counts per column)."""

    def __init__(self) -> None:
        self._bits: np.ndarray | None = None  # each entry's float, as its 64 bits (made at the first drain) ...
        self._texts: np.ndarray | None = None  # ... and its text

    def _tables(self) -> None:
        """Every entry +0.0, whose text is "0.0" (made when first needed: the run process makes an encoder only
        to hand it to the log's writer process, which makes its own)."""
        self._bits = np.zeros(COLUMNS * _SPAN, dtype=np.int64)
        self._texts = np.empty(COLUMNS * _SPAN, dtype=object)
        self._texts.fill("0.0")

    def prepare(self) -> None:
        """Make the tables now (some 20 ms), not at the first drain: a log's writer process does it as it takes
        the encoder, before the capture starts."""
        if self._bits is None:
            self._tables()
        count_texts()

    def texts(self, counts: np.ndarray, values: np.ndarray) -> tuple[list[list[str]], list[list[str]]] | None:
        """``(count columns, value columns)``: for (n, 7) integer ``counts`` and (n, 7) float64 ``values``, seven
        lists of n texts each (``str`` of the counts, :func:`float_text` of the values); None when a count is
        beyond 16 bits."""
        entries = counts.astype(np.int64, copy=False) + _BIAS  # (int16 counts would overflow at the bias)
        if (entries >> 16).any():  # a count beyond 16 bits (or below -32768): no entry
            return None
        keys = entries + _COLUMN_BASES
        if self._bits is None:
            self._tables()
        bits = np.ascontiguousarray(values, dtype=np.float64).view(np.int64)
        stale = self._bits[keys] != bits
        any_stale = stale.any()
        if any_stale:
            fresh_keys, fresh_bits = keys[stale], bits[stale]
            self._texts[fresh_keys] = [float_text(v) for v in fresh_bits.view(np.float64).tolist()]
            self._bits[fresh_keys] = fresh_bits
        texts = self._texts[keys]
        if any_stale:  # one count with two values in this drain: the entry holds one; the other is its own
            differs = self._bits[keys] != bits
            if differs.any():
                texts[differs] = [float_text(v) for v in bits[differs].view(np.float64).tolist()]
        return count_texts()[entries].T.tolist(), texts.T.tolist()
