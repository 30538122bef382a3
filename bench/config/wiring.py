"""A unit's wiring: where each of its devices answers, the same for an emulated unit and a real one.

Plain values, importing nothing of the bench: a station's [unit] table is read into them
(:mod:`bench.config.station`) and an emulation profile describes its own (``fixtures.profile.Profile.wiring``),
so the fixtures below the configuration can name a wiring without importing the configuration readers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FaceWiring:
    """A light sensor on one face of the unit: the face's name, its outward normal and its multiplexer channel."""

    name: str  # "+X"
    normal_body: np.ndarray
    mux_channel: int


@dataclass(frozen=True)
class UnitWiring:
    """Where the unit's devices answer: the same for an emulated unit and a real one."""

    imu_address: int = 0x68
    mux_address: int = 0x70
    faces: tuple[FaceWiring, ...] = ()
