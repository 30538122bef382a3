"""Could these IMU samples have come from the chip, or did the link corrupt them? Pure functions.

The Bus Pirate's binary protocol (like most serial bridges) carries no
checksum, so a corrupted data byte arrives as a plausible-looking number. The
physics gives two checks that need no extra bus traffic:

- A sample the link corrupted in its high byte jumps by thousands of counts
  and comes straight back at the next sample. The chip's own output cannot do
  that: with the digital low-pass filter on (DLPF settings 2..6, 5 to 99 Hz)
  a swing away and back within two sample periods (a 500 Hz component at a
  1 kHz rate) is attenuated at least tenfold, and the input is clipped at full
  scale before the filter, so even a violent knock moves the output smoothly.
  A knock moves many consecutive samples; a corrupted byte moves one.
- A frame of nothing but 0xFF (or 0x00) bytes is filler (what a chip reads
  past the end of its FIFO, or a stuck line), not a measurement: under gravity
  the three accelerometer axes cannot all read -1 (or 0) counts.

Corruption of a low byte (at most 255 counts: 16 mg or 2 °/s at the default
ranges, in one sample of thousands averaged) cannot be told from noise, and
does not need to be: it shifts a capture's mean by microg.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

SPIKE_COUNTS = 4000  # a jump away and straight back larger than this is not the chip's output (any channel)
CALM_FRACTION = 0.25  # an edge sample is judged only when the rest of the batch moves less than this of the limit
MIN_CALM_STEPS = 2  # steps besides the edge one needed to call the rest of a batch calm
FILLER_VALUES = (-1, 0)  # every channel of a frame reading this (0xFFFF or 0x0000) is filler
SPIKE_DLPF_SETTINGS = range(2, 7)  # DLPF settings (gyro and accelerometer) under which the spike test holds
_MAX = np.maximum  # its reduce: no ndarray.max's Python wrapper
_FILLER_ROWS = tuple(np.full(7, v, np.int64).tobytes() for v in FILLER_VALUES)  # a filler frame's bytes, as held


@dataclass(frozen=True)
class Plausibility:
    implausible: np.ndarray  # (n,) bool: samples the chip cannot have produced
    evidence: str  # the first few, for the log ("" when none)
    count: int  # how many there are


def frames_of(accel: np.ndarray, temperature: np.ndarray, gyro: np.ndarray, dtype=np.int64) -> np.ndarray:
    """(n, 7) counts in the FIFO's order: accel x, y, z, temperature, gyro x, y, z (one concatenation, cast as
    it goes: a drain's ten rows cost their numpy calls, not their numbers); with ``dtype`` float64, the
    physical values in the same order."""
    return np.concatenate((np.asarray(accel).reshape(-1, 3), np.asarray(temperature).reshape(-1, 1),
                           np.asarray(gyro).reshape(-1, 3)), axis=1, dtype=dtype, casting="unsafe")


def _spikes(x: np.ndarray, limit: int) -> np.ndarray:
    """(m,) bool over the rows of ``x`` (m, 7): interior rows that jump away and straight back."""
    flagged = np.zeros(len(x), bool)
    if len(x) < 3:
        return flagged
    before = x[1:-1] - x[:-2]
    after = x[1:-1] - x[2:]
    across = np.abs(x[2:] - x[:-2])
    spike = ((np.abs(before) > limit) & (np.abs(after) > limit) & (np.sign(before) == np.sign(after))
             & (across < limit / 2))
    flagged[1:-1] = spike.any(axis=1)
    return flagged


def _edge_jump(x: np.ndarray, edge: int, limit: int) -> bool:
    """Does the row at ``edge`` (0 or -1) jump by more than ``limit`` from its one neighbour, while every
    other step of ``x`` is calm? (A knock moves many steps; a corrupted sample moves one.)"""
    if len(x) < 2 + MIN_CALM_STEPS:
        return False
    steps = np.abs(np.diff(x, axis=0))
    edge_step, others = (steps[0], steps[1:]) if edge == 0 else (steps[-1], steps[:-1])
    return bool(edge_step.max() > limit and others.max() < CALM_FRACTION * limit)


def check_samples(frames: np.ndarray, previous: np.ndarray | None = None, spikes: bool = True,
                  limit: int = SPIKE_COUNTS) -> Plausibility:
    """Flag the samples of one FIFO read (``frames``, (n, 7) counts) that the chip cannot have produced.

    ``previous`` is the last plausible sample before them (None right after the FIFO started), so the
    first one is judged against its real neighbour; ``spikes`` False (a DLPF setting outside
    :data:`SPIKE_DLPF_SETTINGS`) keeps only the filler check. Nearly every read steps by far less than
    ``limit`` everywhere and holds no filler: one difference over the read says the first, the accelerometer's
    squares the second (:func:`_filler`), and the rest is then skipped, the verdict an array of False made once
    at the end (a drain every 10 or 20 ms at 1 kHz runs this 50 or 100 times a second).
    """
    if type(frames) is not np.ndarray or frames.dtype != np.int64 or frames.ndim != 2 or frames.shape[1] != 7:
        frames = np.asarray(frames, dtype=np.int64).reshape(-1, 7)
    n = len(frames)
    flagged = _filler(frames)  # None: no filler
    if spikes and n and (n > 1 or previous is not None):
        lead = 0 if previous is None else 1
        x = frames if previous is None else np.concatenate(
            (np.asarray(previous, dtype=np.int64).reshape(1, 7), frames))
        steps = x[1:] - x[:-1]
        if _MAX.reduce(np.abs(steps, out=steps), axis=None) > limit:  # else neither a spike nor an edge jump
            if flagged is None:
                flagged = np.zeros(n, bool)
            flagged |= _spikes(x, limit)[lead:]
            if previous is None and _edge_jump(x, 0, limit):
                flagged[0] = True
            if _edge_jump(x, -1, limit):
                flagged[-1] = True
    if flagged is None:
        return _clean(n)
    return _plausibility(frames, flagged)


@functools.lru_cache(maxsize=64)
def _clean(n: int) -> Plausibility:
    """The verdict on ``n`` samples that all passed, made once per count (a drain's count is nearly always one of
    a few): its array read-only, so that no holder can change it for the others."""
    implausible = np.zeros(n, bool)
    implausible.flags.writeable = False
    return Plausibility(implausible, "", 0)


def _filler(frames: np.ndarray) -> np.ndarray | None:
    """(n,) bool: frames whose every channel reads one of FILLER_VALUES, or None when there is none. A filler
    frame is seven int64 words of 0 or of -1 (``_FILLER_ROWS``), so 56 bytes in a row of 0x00 or of 0xFF in the
    array's bytes. A measurement cannot give that run: gravity puts thousands of counts on at least one
    accelerometer axis of every frame (1 g is 2,048 counts even at ±16 g). So two byte searches rule nearly every
    read out, whichever way the unit stands, and only a read with such a run takes the full test (a comparison
    and a row reduction per value). The searches cost a quarter of the accelerometer's sum of squares they
    replace; a drain every 20 ms runs this 50 times a simulated second."""
    data = frames.tobytes()
    for row in _FILLER_ROWS:
        if row in data:
            break
    else:
        return None
    flagged = np.zeros(len(frames), bool)
    for value in FILLER_VALUES:
        flagged |= np.all(frames == value, axis=1)
    return flagged if flagged.any() else None


def _plausibility(frames: np.ndarray, flagged: np.ndarray) -> Plausibility:
    """The check's result, with the first few flagged samples as its evidence."""
    evidence = ""
    count = int(np.count_nonzero(flagged))
    if count:
        shown = np.flatnonzero(flagged)[:3]
        evidence = "; ".join(f"sample {i} of {len(frames)}: {frames[i].tolist()}" for i in shown)
    return Plausibility(flagged, evidence, count)


def last_plausible(frames: np.ndarray, check: Plausibility) -> np.ndarray | None:
    """The last sample of a read that passed, to judge the next read's first one against."""
    implausible = check.implausible
    if not check.count and len(implausible):  # the usual case: every one passed, the last with them
        if type(frames) is np.ndarray and frames.dtype == np.int64 and frames.shape[1:] == (7,):
            return frames[-1]
        return np.asarray(frames, dtype=np.int64).reshape(-1, 7)[-1]
    if len(implausible) and not implausible[-1]:
        return np.asarray(frames, dtype=np.int64).reshape(-1, 7)[-1]
    good = np.flatnonzero(~implausible)
    return None if not len(good) else np.asarray(frames, dtype=np.int64).reshape(-1, 7)[good[-1]]
