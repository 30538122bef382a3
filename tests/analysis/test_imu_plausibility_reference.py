"""The plausibility check's numpy shortcuts give the verdicts of its rules applied sample by sample.

The rules (bench/analysis/imu_plausibility.py's text): a frame whose every channel reads 0xFFFF or 0x0000 is
filler; with the DLPF on, a sample that jumps by more than the limit away from both neighbours in the same
direction, while the neighbours agree within half the limit, is a corrupted byte, and so is an edge sample that
jumps from its one neighbour while every other step of the read is calm. The check works them out with a few
whole-array operations and skips what cannot apply (no step beyond the limit, no first channel reading a filler
value): here each rule is written out plainly, in Python, and both must flag the same samples.
"""

import numpy as np
import pytest

from bench.analysis.imu_plausibility import (
    CALM_FRACTION,
    MIN_CALM_STEPS,
    SPIKE_COUNTS,
    check_samples,
    frames_of,
    last_plausible,
)


def plain_check(frames: list[list[int]], previous: list[int] | None, spikes: bool, limit: int) -> list[bool]:
    flagged = [all(v == -1 for v in row) or all(v == 0 for v in row) for row in frames]
    if not spikes or not frames:
        return flagged
    x = frames if previous is None else [previous, *frames]
    lead = 0 if previous is None else 1
    for j in range(1, len(x) - 1):
        for c in range(7):
            before, after = x[j][c] - x[j - 1][c], x[j][c] - x[j + 1][c]
            if abs(before) > limit and abs(after) > limit and (before > 0) == (after > 0) and \
                    abs(x[j + 1][c] - x[j - 1][c]) < limit / 2 and j - lead >= 0:
                flagged[j - lead] = True
    if len(x) >= 2 + MIN_CALM_STEPS:
        steps = [max(abs(x[k + 1][c] - x[k][c]) for c in range(7)) for k in range(len(x) - 1)]
        if previous is None and steps[0] > limit and max(steps[1:]) < CALM_FRACTION * limit:
            flagged[0] = True
        if steps[-1] > limit and max(steps[:-1]) < CALM_FRACTION * limit:
            flagged[-1] = True
    return flagged


def reads(rng: np.random.Generator):
    """Reads of 0 to 20 samples at rest, some with a sample's high byte corrupted, a filler frame, a first
    channel that reads 0 or -1 alone, a knock, or an edge sample jumping."""
    for _ in range(3000):
        n = int(rng.integers(0, 21))
        frames = np.column_stack([rng.normal(0, 40, (n, 3)) + [120, -300, 16384], np.full(n, 1000),
                                  rng.normal(0, 30, (n, 3))]).round().astype(np.int64)
        kind = rng.integers(0, 7)
        if n and kind == 1:
            frames[rng.integers(n), rng.integers(7)] += int(rng.choice([-1, 1])) * 8192  # a high byte
        elif n and kind == 2:
            frames[rng.integers(n)] = int(rng.choice([-1, 0]))  # filler
        elif n and kind == 3:
            frames[rng.integers(n), 0] = int(rng.choice([-1, 0]))  # a first channel alone at a filler value
        elif n and kind == 4:
            frames[n // 2:, 2] -= 9000  # a knock: many samples move
        elif n and kind == 5:
            frames[int(rng.choice([0, n - 1])), rng.integers(7)] += 6000  # an edge sample jumps
        previous = None if rng.random() < 0.3 else (frames[0] if n else np.array([120, -300, 16384, 1000, 0, 0, 0]))
        if previous is not None and rng.random() < 0.2:
            previous = previous + 7000  # the sample before was far away
        yield frames, previous, bool(rng.random() < 0.85)


@pytest.mark.parametrize("seed", [1, 2])
def test_the_check_flags_the_samples_its_rules_flag(seed):
    kinds = set()
    for frames, previous, spikes in reads(np.random.default_rng(seed)):
        check = check_samples(frames, previous, spikes=spikes)
        expected = plain_check(frames.tolist(), None if previous is None else list(previous), spikes, SPIKE_COUNTS)
        assert check.implausible.tolist() == expected, (frames.tolist(), previous, spikes)
        good = [i for i, bad in enumerate(expected) if not bad]
        last = last_plausible(frames, check)
        assert (last is None) if not good else last.tolist() == frames[good[-1]].tolist()
        kinds.add(sum(expected))
    assert {0, 1} <= kinds  # reads with none and with one flagged sample came up


def test_frames_join_in_the_fifo_s_order_whatever_the_input_s_type():
    accel, temperature, gyro = [[1, 2, 3], [4, 5, 6]], np.array([7.0, 8.0]), np.array([[9, 10, 11], [12, 13, 14]],
                                                                                      np.int16)
    frames = frames_of(accel, temperature, gyro)
    assert frames.dtype == np.int64
    assert frames.tolist() == [[1, 2, 3, 7, 9, 10, 11], [4, 5, 6, 8, 12, 13, 14]]
