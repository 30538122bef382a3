"""A unit's wiring: where each of its devices answers, the same for an emulated unit and a real one."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fixtures.profile import Profile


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

    @classmethod
    def from_profile(cls, profile: Profile) -> UnitWiring:
        return cls(profile.imu.address, profile.mux_address,
                   tuple(FaceWiring(f.face, np.asarray(f.normal_body, float), f.mux_channel) for f in profile.faces))
