"""Samples the MPU-9250 cannot have produced (a byte corrupted on the link, filler) against real motion."""

import numpy as np
import pytest

from bench.analysis.imu_plausibility import check_samples, frames_of, last_plausible


def still_frames(n=40, seed=0):
    rng = np.random.default_rng(seed)
    accel = np.array([0, 0, 16384]) + rng.normal(0, 30, (n, 3)).round()
    gyro = np.array([40, -20, 10]) + rng.normal(0, 10, (n, 3)).round()
    return frames_of(accel, np.full(n, 1000), gyro)


def corrupt_high_byte(frames, sample, channel):
    out = frames.copy()
    raw = int(out[sample, channel]) & 0xFFFF
    value = raw ^ 0x5A00
    out[sample, channel] = value - 0x10000 if value >= 0x8000 else value
    return out


def test_a_clean_still_stream_is_plausible():
    assert check_samples(still_frames()).count == 0


def test_every_corrupted_high_byte_is_caught_wherever_it_falls():
    frames = still_frames()
    for channel in range(7):
        for sample in (0, 17, 39):
            check = check_samples(corrupt_high_byte(frames, sample, channel))
            assert check.implausible.tolist() == [i == sample for i in range(40)], (channel, sample)


def test_the_first_sample_is_judged_against_the_previous_read():
    frames = still_frames()
    bad = corrupt_high_byte(frames, 0, 2)
    check = check_samples(bad[:5], previous=frames[-1])
    assert check.implausible.tolist() == [True, False, False, False, False]
    assert "sample 0 of 5" in check.evidence


def test_filler_frames_from_an_empty_fifo_are_implausible():
    frames = still_frames(10)
    frames[7:] = -1  # 0xFF bytes
    assert check_samples(frames).implausible.tolist() == [False] * 7 + [True] * 3


def dlpf_step(n, at, step_counts, bandwidth_hz=41.0):
    """A step of ``step_counts`` at sample ``at``, as a critically damped 2nd-order low-pass passes it."""
    t = np.clip(np.arange(n) - at, 0, None) / 1000.0
    w = 2 * np.pi * bandwidth_hz
    return step_counts * (1 - (1 + w * t) * np.exp(-w * t))


def test_a_knock_through_the_low_pass_filter_is_motion_not_corruption():
    # a full-scale knock (-2 g to +2 g) and a 1.5 g shake at 8 Hz, cut into 15-sample FIFO reads at every phase
    t = np.arange(300) / 1000.0
    for at in range(100, 116):
        accel = np.zeros((300, 3))
        accel[:, 0] = -32768 + dlpf_step(300, at, 65535)
        accel[:, 2] = 16384 * (1 + 1.5 * np.sin(2 * np.pi * 8 * t))
        frames = frames_of(np.clip(accel, -32768, 32767).round(), np.full(300, 1000), np.zeros((300, 3)))
        previous = None
        for start in range(0, 300, 15):
            check = check_samples(frames[start:start + 15], previous)
            assert check.count == 0, (at, start, check.evidence)
            previous = last_plausible(frames[start:start + 15], check)


def test_no_spike_test_without_the_low_pass_filter():
    bad = corrupt_high_byte(still_frames(), 17, 0)
    assert check_samples(bad, spikes=False).count == 0


def test_the_next_read_is_judged_against_the_last_good_sample():
    frames = still_frames()
    bad = corrupt_high_byte(frames, 39, 1)
    check = check_samples(bad)
    assert np.array_equal(last_plausible(bad, check), frames[38])


def test_a_clean_verdict_cannot_be_changed_by_whoever_holds_it():
    frames = np.tile([100, -200, 16384, 1000, 3, -4, 5], (10, 1))
    first = check_samples(frames)
    with pytest.raises(ValueError):
        first.implausible[0] = True  # shared by every clean read of ten samples: read-only
    assert check_samples(frames).implausible.tolist() == [False] * 10
