"""An /imu/samples message in the bench's own layout, read without a full JSON decode.

Re-analysis reads every drain of a capture, and ``json.loads`` of one (20 samples, 2 kB) and the checks of all
its 200 values took about 80 µs: a 20 s six-position capture's re-analysis fell to 180× real time by CPU, under
the 200× it must keep. The fit needs only the sample times, the accelerometer's and gyro's counts and the
position, so this reads those with one regular expression that accepts only the layout
:class:`bench.log.imu_samples.BatchEncoder` writes (the keys in its order, no escape in a name, each count
``-?[0-9]{1,6}``, each time a plain number), checks them in full (every time a float from 2000 to 2100, every
count within int16, every column as long as the others), and leaves the other columns unread but for their
length. Anything else, or any value out of range, gives None: the caller then decodes the message as JSON and
checks it in full, which names what is wrong.
"""

from __future__ import annotations

import re
from typing import NamedTuple

import numpy as np

from bench.log.specs import EPOCH_HIGH_S, EPOCH_LOW_S, MAX_NAME

_NUMBER = rb"[0-9][0-9.eE+-]{0,30}+"
_COUNT = rb"-?[0-9]{1,6}+"
_LIST_TEXT = rb"\[([^]\[\"\\\n]*+)\]"  # a column the fit does not read: only its length is taken
_TIMES = rb"\[(" + _NUMBER + rb"(?:," + _NUMBER + rb")*+)\]"
_COUNTS = rb"\[(" + _COUNT + rb"(?:," + _COUNT + rb")*+)\]"


def _xyz(column: bytes) -> bytes:
    return rb'\{"x":' + column + rb',"y":' + column + rb',"z":' + column + rb"\}"


_HEAD = re.compile(rb'\{"source":"(?:fifo|poll)","position":"([^"\\\n]*+)","phase":"([^"\\\n]*+)",')
_BODY = re.compile(rb'"sample_time":' + _TIMES + rb',"accel_counts":' + _xyz(_COUNTS) + rb',"gyro_counts":'
                   + _xyz(_COUNTS) + rb',"temperature_counts":' + _COUNTS + rb',"accel_g":' + _xyz(_LIST_TEXT)
                   + rb',"gyro_dps":' + _xyz(_LIST_TEXT) + rb',"temperature_c":' + _LIST_TEXT + rb"\}")


class Drain(NamedTuple):
    """What the fit reads of one drain: its samples' times (n,) s, accel and gyro counts (n, 3) int16."""

    position: str
    times: np.ndarray
    accel: np.ndarray
    gyro: np.ndarray


def phase_of(data: bytes) -> str | None:
    """The phase of a message that begins in the bench's layout (ASCII names without escapes), else None."""
    head = _HEAD.match(data)
    if head is None:
        return None
    try:
        return head.group(2).decode("ascii")
    except UnicodeDecodeError:
        return None


def read_drain(data: bytes) -> Drain | None:
    """The drain's times and counts, checked, when the message is in the bench's layout with every value in range
    (the same ``float`` and ``int`` of the same bytes a JSON decode gives); None otherwise."""
    head = _HEAD.match(data)
    body = _BODY.fullmatch(data, head.end()) if head is not None else None
    if body is None:
        return None
    times_text, *columns = body.groups()
    try:
        position = head.group(1).decode("ascii")
        times = [float(t) for t in times_text.split(b",")]
    except (UnicodeDecodeError, ValueError):
        return None
    n = len(times)
    if not (len(position) <= MAX_NAME and all(_items(text) == n for text in columns)
            and EPOCH_LOW_S <= min(times) and max(times) <= EPOCH_HIGH_S):  # a NaN fails both comparisons
        return None
    counts = np.fromstring(b",".join(columns[:7]), dtype=np.int64, sep=",")  # the layout's digits only
    if len(counts) != 7 * n or counts.min() < -32768 or counts.max() > 32767:
        return None
    columns7 = counts.reshape(7, n).astype(np.int16)
    return Drain(position, np.array(times, dtype=np.float64), columns7[:3].T, columns7[3:6].T)


def _items(text: bytes) -> int:
    """The items of a column's text (comma-separated, none empty: an empty column is not the bench's)."""
    return text.count(b",") + 1 if text else 0
