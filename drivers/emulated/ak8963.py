"""Register-level emulated AK8963, behind the emulated MPU-9250's I2C bypass.

Measurements are made on the virtual clock (continuous 8 or 100 Hz, or one
after a single-measurement request) from the world's field through the
unit's error model (see ``fixtures/profile.py``): in the accelerometer frame

    m = soft_iron · B_body + hard_iron + noise,      B_body = A(q) · B_lab

then put on the chip's own axes (HX = m_y, HY = m_x, HZ = −m_z) and divided
by the resolution and the fuse-ROM sensitivity adjustment, so that the
datasheet's correction gives m back. A measurement is held while the host
is part-way through reading the data, until it reads ST2.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from drivers import ak8963_registers as regs
from drivers.emulated.register_device import RegisterDevice

OVERFLOW_UT = 4912.0


class FieldTruth(Protocol):
    def field_body_uT(self, t: float) -> np.ndarray: ...


class EmulatedAK8963(RegisterDevice):
    def __init__(self, world: FieldTruth, model, rng: np.random.Generator):
        self.world = world
        self.model = model  # fixtures.profile.MagnetometerProfile
        self.rng = rng
        self._next_at: float | None = None  # when the next measurement completes
        self._reading = False  # the host has read data registers but not yet ST2
        self._held: bytes | None = None  # a measurement that came while the host was reading
        super().__init__(regs.MAP)
        self.registers[regs.MAP["WIA"].address] = model.wia

    def _mode(self) -> int:
        return regs.MAP["CNTL1"].decode(self.registers[regs.MAP["CNTL1"].address])["MODE"]

    def _bits(self) -> int:
        return 16 if regs.MAP["CNTL1"].decode(self.registers[regs.MAP["CNTL1"].address])["BIT"] else 14

    def write_byte(self, address: int, value: int) -> None:
        super().write_byte(address, value)
        if address == regs.MAP["CNTL1"].address:
            mode = self._mode()
            now = self._now
            if mode in regs.CONTINUOUS_RATE_HZ:
                self._next_at = now + 1.0 / regs.CONTINUOUS_RATE_HZ[mode]
            elif mode in (regs.MODE_SINGLE, regs.MODE_SELF_TEST):
                self._next_at = now + regs.MEASUREMENT_TIME_S
            else:
                self._next_at = None

    def on_self_clearing(self, register: str, field: str) -> None:
        if field == "SRST":
            self.reset_registers()
            self.registers[regs.MAP["WIA"].address] = self.model.wia
            self._next_at, self._reading, self._held = None, False, None

    def transaction(self, write: bytes, read_length: int, now: float) -> bytes:
        self._now = now
        return super().transaction(write, read_length, now)

    def update(self, now: float) -> None:
        self._now = now
        mode = self._mode()
        while self._next_at is not None and now >= self._next_at:
            self._measure(self._next_at, self_test=mode == regs.MODE_SELF_TEST)
            if mode in regs.CONTINUOUS_RATE_HZ:
                self._next_at += 1.0 / regs.CONTINUOUS_RATE_HZ[mode]
                if now - self._next_at > 1.0:  # long idle: skip ahead, the data overran anyway
                    self._next_at = now
            else:  # single and self-test measurements fall back to power-down
                self._next_at = None
                cntl1 = regs.MAP["CNTL1"]
                self.registers[cntl1.address] &= ~cntl1.field("MODE").mask & 0xFF

    def _measure(self, t: float, self_test: bool) -> None:
        bits = self._bits()
        scale = regs.UT_PER_LSB[bits]
        if self_test:
            h = np.array([-30.0, 40.0, -1600.0]) * regs.UT_PER_LSB[16]  # a healthy chip's self-test field
        else:
            m = self.model.soft_iron @ self.world.field_body_uT(t) + self.model.hard_iron_uT
            if self.model.noise_uT > 0:
                m = m + self.rng.normal(0.0, self.model.noise_uT, 3)
            h = np.array([m[1], m[0], -m[2]])  # the chip's axes
        adj = np.array([regs.adjustment(a) for a in self.model.asa])
        overflow = bool(np.any(np.abs(h) > OVERFLOW_UT))
        raw = np.clip(np.round(h / scale / adj), -regs.MAX_COUNTS[bits], regs.MAX_COUNTS[bits]).astype(int)
        st2 = regs.MAP["ST2"].compose(BITM=int(bits == 16), HOFL=int(overflow))
        data = b"".join(int(v).to_bytes(2, "little", signed=True) for v in raw) + bytes([st2])
        if self._reading:
            self._held = data
            return
        self._latch(data)

    def _latch(self, data: bytes) -> None:
        st1 = regs.MAP["ST1"]
        drdy = st1.decode(self.registers[st1.address])["DRDY"]
        self.registers[regs.DATA_START:regs.DATA_START + 7] = data
        self.registers[st1.address] = st1.compose(DRDY=1, DOR=int(bool(drdy)))

    def read_byte(self, address: int) -> int:
        if address in (0x10, 0x11, 0x12):  # ASA: only in fuse-ROM mode
            return self.model.asa[address - 0x10] if self._mode() == regs.MODE_FUSE_ROM else 0x00
        value = self.registers[address]
        if regs.DATA_START <= address < regs.DATA_START + 6:
            self._reading = True
        elif address == regs.MAP["ST2"].address:
            self._reading = False
            self.registers[regs.MAP["ST1"].address] = 0  # DRDY and DOR cleared by reading ST2
            if self._held is not None:
                held, self._held = self._held, None
                self._latch(held)
        return value


class BypassGate:
    """Connects the AK8963 to the host bus when the MPU-9250's bypass is on (BYPASS_EN, I2C master off)."""

    def __init__(self, mpu, ak: EmulatedAK8963, address: int = regs.ADDRESS):
        self.mpu, self.ak, self.address = mpu, ak, address

    def downstream(self, address: int):
        return self.ak if address == self.address and self.mpu.bypass_enabled else None
