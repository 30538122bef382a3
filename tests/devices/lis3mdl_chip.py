"""A second magnetometer part, defined outside the framework: an LIS3MDL-like chip, reduced to what the bench uses.

The four pieces docs/adding_a_chip.md names: the register map (one place, used by driver and twin), the
driver (satisfies bench.devices.capabilities.Magnetometer), the emulated twin (answers on the emulated bus
as the datasheet says) and the registry line (:data:`PART`, registered by the test).

Facts taken from the LIS3MDL datasheet: WHO_AM_I (0x0F) reads 0x3D; CTRL_REG1..3 at 0x20..0x22 (CTRL_REG3
MD = 00 is continuous conversion, 11 power-down, its reset value); STATUS_REG (0x27) bit 3 ZYXDA; OUT_X_L ..
OUT_Z_H (0x28..0x2D), int16 little-endian; a register address with bit 7 set reads on with auto-increment;
±4 gauss full scale is 6842 LSB/gauss (1 gauss = 100 µT). The chip's axes are taken as the body's here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bench.devices.capabilities import Magnetometer
from bench.devices.parts import Part, Started, TwinSite
from drivers.chip import ChipIdentity, DeviceIdentityError, confirm_identity
from drivers.i2c import read_register, read_registers, write_register

# -- register map -------------------------------------------------------------------------------------------
ADDRESS = 0x1C  # SDO/SA1 low
WHO_AM_I, WHO_AM_I_VALUE = 0x0F, 0x3D
CTRL_REG1, CTRL_REG2, CTRL_REG3 = 0x20, 0x21, 0x22
CTRL_REG1_80HZ = 0x1C  # DO = 111: 80 Hz output
CTRL_REG2_4GAUSS = 0x00  # FS = 00: ±4 gauss
CTRL_REG3_CONTINUOUS, CTRL_REG3_POWER_DOWN = 0x00, 0x03
STATUS_REG, ZYXDA = 0x27, 0x08
OUT_X_L = 0x28  # to OUT_Z_H at 0x2D
AUTO_INCREMENT = 0x80
RATE_HZ = 80.0
UT_PER_LSB = 100.0 / 6842.0  # ±4 gauss


# -- driver ---------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Lis3Reading:
    field_uT: np.ndarray
    raw_counts: tuple[int, int, int]
    overflow: bool = False
    data_overrun: bool = False
    garbled: str = ""


class LIS3MDL:
    def __init__(self, bus, clock, address: int = ADDRESS):
        self.bus, self.clock, self.address = bus, clock, address

    def probe(self) -> ChipIdentity:
        def who() -> int:
            return read_register(self.bus, self.address, WHO_AM_I)

        value = confirm_identity(self.bus, who, who(), (WHO_AM_I_VALUE,), f"the magnetometer at 0x{self.address:02x}",
                                 self.address)
        if value != WHO_AM_I_VALUE:
            raise DeviceIdentityError(f"the magnetometer at 0x{self.address:02x} answered WHO_AM_I = 0x{value:02x}, "
                                      "not 0x3D (LIS3MDL)")
        return ChipIdentity("LIS3MDL", value, self.address)

    def start_continuous(self) -> None:
        write_register(self.bus, self.address, CTRL_REG1, CTRL_REG1_80HZ)
        write_register(self.bus, self.address, CTRL_REG2, CTRL_REG2_4GAUSS)
        write_register(self.bus, self.address, CTRL_REG3, CTRL_REG3_CONTINUOUS)

    def read(self) -> Lis3Reading | None:
        """STATUS_REG and the three axes in one auto-incrementing burst; None when ZYXDA says nothing is new."""
        data = read_registers(self.bus, self.address, STATUS_REG | AUTO_INCREMENT, 7)
        if not data[0] & ZYXDA:
            return None
        raw = tuple(int.from_bytes(data[i:i + 2], "little", signed=True) for i in (1, 3, 5))
        return Lis3Reading(np.array(raw, float) * UT_PER_LSB, raw)


def start(mag: LIS3MDL) -> Started:
    mag.start_continuous()
    return Started(RATE_HZ, "±4 gauss", {"full_scale_gauss": 4})


# -- emulated twin ----------------------------------------------------------------------------------------------
class EmulatedLIS3MDL:
    """Register-level twin: m = soft_iron · B_body + hard_iron_uT (the profile's [ak8963] model), quantised."""

    def __init__(self, world, model):
        self.world, self.model = world, model
        self.registers = bytearray(0x40)
        self.registers[WHO_AM_I] = WHO_AM_I_VALUE
        self.registers[CTRL_REG3] = CTRL_REG3_POWER_DOWN
        self.pointer = 0
        self.next_at: float | None = None
        self.produced: list[tuple[int, int, int]] = []  # every sample made, for the test to compare

    def _measure(self, now: float) -> None:
        if self.registers[CTRL_REG3] & 0x03 != CTRL_REG3_CONTINUOUS:
            self.next_at = None
            return
        if self.next_at is None:
            self.next_at = now + 1.0 / RATE_HZ
        if now < self.next_at:
            return
        field = self.model.soft_iron @ self.world.field_body_uT(now) + self.model.hard_iron_uT
        counts = tuple(int(c) for c in np.clip(np.round(field / UT_PER_LSB), -32768, 32767))
        self.registers[OUT_X_L:OUT_X_L + 6] = b"".join(c.to_bytes(2, "little", signed=True) for c in counts)
        self.registers[STATUS_REG] |= ZYXDA
        self.produced.append(counts)
        self.next_at += 1.0 / RATE_HZ * max(1, int((now - self.next_at) * RATE_HZ) + 1)

    def transaction(self, write: bytes, read_length: int, now: float) -> bytes:
        if write:
            self.pointer, increment = write[0] & 0x7F, bool(write[0] & AUTO_INCREMENT)
            for offset, value in enumerate(write[1:]):
                self.registers[self.pointer + offset] = value
        else:
            increment = True
        self._measure(now)
        out = bytes(self.registers[self.pointer + (i if increment else 0)] for i in range(read_length))
        if read_length and self.pointer <= STATUS_REG < self.pointer + max(read_length, 1):
            self.registers[STATUS_REG] &= ~ZYXDA & 0xFF  # read: the next sample sets it again
        return out


def twin(site: TwinSite) -> EmulatedLIS3MDL:
    device = EmulatedLIS3MDL(site.world, site.profile.magnetometer)
    site.bus.attach(ADDRESS, device)
    return device


# -- the registry line ---------------------------------------------------------------------------------------------
PART = Part("lis3mdl", "LIS3MDL", Magnetometer, LIS3MDL, twin, "WHO_AM_I", start=start)
