"""The emulated MPU-9250's samples made ahead, a block at a time, and served drain by drain.

A FIFO drain every 10 ms at 1 kHz asks for ten samples; working out ten rows of the error model
(:meth:`~drivers.emulated.mpu9250.EmulatedMPU9250._sample_frames`) costs a few dozen numpy calls whatever the row
count, most of a drain's emulation. Every sample is a function of its index on the sample clock, its time and the
world's truth at that time (the noise too: :mod:`drivers.emulated.noise`), and each row is worked out with the
same element-wise arithmetic whatever the rows beside it; so the next :data:`AHEAD_SAMPLES` can be made in one
go and served as slices, giving exactly the samples made drain by drain, for as long as nothing that shapes them
changes:

- the chip's side (``shape_key``): the error model as the registers configure it (full scales, filters, offset
  and self-test registers, the profile's models), the sample clock (its origin, period and noise index);
- the world's side (``truth_key``): a key the world gives for the block's span while its truth there is known
  ahead (at rest, no bump, the air's history its own), None otherwise: then only the samples asked are made.

Either key changing (a register write, a turn, a knock, a new air temperature) drops the block; the samples from
the first not yet served on are made again from the state as it now is, as drain-by-drain production would.
"""

from __future__ import annotations

from collections.abc import Hashable
from typing import Protocol

import numpy as np

AHEAD_SAMPLES = 2048  # samples made at once: two seconds at 1 kHz, a hundred drains of twenty


class FrameSource(Protocol):
    def shape_key(self) -> Hashable:
        """What shapes the frames on the chip's side, equal while it stays the same."""

    def truth_key(self, first: int, stop: int) -> Hashable | None:
        """The world's key for the span of samples first..stop-1, None when their truth is not known ahead."""

    def make_frames(self, first: int, stop: int) -> np.ndarray:
        """Frames (stop − first, 7) of samples first..stop-1 on the current sample clock."""


class FramesAhead:
    """One block of frames made ahead (see the module's text)."""

    def __init__(self) -> None:
        self._block: tuple | None = None  # (shape key, truth key, first sample, frames (n, 7))

    def frames(self, source: FrameSource, first: int, stop: int) -> np.ndarray:
        """Frames of samples first..stop-1: slices of the block while it holds them and both keys are unchanged."""
        block = self._block
        if block is not None:
            shape, truth, start, frames = block
            end = start + len(frames)
            if start <= first and stop <= end and shape == source.shape_key() and \
                    truth == source.truth_key(start, end):
                return frames[first - start:stop - start]
        end = max(stop, first + AHEAD_SAMPLES)
        truth = source.truth_key(first, end)
        if truth is None:
            self._block = None
            return source.make_frames(first, stop)
        frames = source.make_frames(first, end)
        self._block = (source.shape_key(), truth, first, frames)
        return frames[:stop - first]
