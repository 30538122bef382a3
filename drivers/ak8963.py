"""AK8963 magnetometer driver, reached through the MPU-9250's I2C bypass.

Reads go HXL..ST2 in one 7-byte burst: reading ST2 is what releases the data
registers for the next measurement. Values are adjusted by the fuse-ROM
sensitivity (ASA) and rotated into the accelerometer frame.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from drivers import ak8963_registers as regs
from drivers import registers
from drivers.chip import ChipIdentity, DeviceIdentityError, Sleeper, confirm_identity
from drivers.i2c import I2CBus, read_registers

# -- every register, field and value used below, bound when the module is imported: a misspelt
# name fails the import, not the rare path (a garbled status byte) that uses it -----------------
_WIA, _ST1, _ST2, _CNTL1 = regs.MAP.WIA, regs.MAP.ST1, regs.MAP.ST2, regs.MAP.CNTL1
_ASA = (regs.MAP.ASAX, regs.MAP.ASAY, regs.MAP.ASAZ)  # the fuse ROM's sensitivity adjustment, x, y, z
_H = regs.MAP.H  # HX, HY, HZ, little-endian int16 on the chip's own axes

_DRDY, _DOR = _ST1.DRDY, _ST1.DOR
_BITM, _HOFL = _ST2.BITM, _ST2.HOFL
_MODE, _OUTPUT_16_BIT = _CNTL1.MODE, _CNTL1.BIT

_POWER_DOWN = _CNTL1.compose(MODE=regs.MODE_POWER_DOWN)

ST1_RESERVED = _ST1.unnamed_bits  # ST1 bits 7..2 read 0 (register map)
ST2_RESERVED = _ST2.unnamed_bits  # ST2 bits 7..5 and 2..0 read 0
POLL_BYTES = _ST2.address - _ST1.address + 1  # ST1, HXL..HZH, ST2


@dataclass(frozen=True)
class MagReading:
    field_uT: np.ndarray  # (3,) in the accelerometer frame, sensitivity-adjusted
    raw_counts: tuple[int, int, int]  # HX, HY, HZ as the chip reported them (its own axes)
    overflow: bool  # HOFL: the field exceeded the range; the sample is invalid
    data_overrun: bool  # DOR: a measurement was skipped because the previous one was not read
    garbled: str = ""  # why the status bytes cannot be the chip's (reserved bits set, BITM not as set up)


class AK8963:
    def __init__(self, bus: I2CBus, clock: Sleeper, address: int = regs.ADDRESS):
        self.bus = bus
        self.clock = clock
        self.address = address
        self.asa = (128, 128, 128)
        self.bits = 16

    def probe(self) -> ChipIdentity:
        """Read WIA; an unexpected value is read again before the chip is blamed (see confirm_identity)."""

        def wia() -> int:
            return registers.read(self.bus, self.address, _WIA)

        value = confirm_identity(self.bus, wia, wia(), (regs.WIA_VALUE,),
                                 f"the magnetometer at 0x{self.address:02x} (WIA)", self.address)
        if value != regs.WIA_VALUE:
            raise DeviceIdentityError(
                f"the magnetometer at I2C address 0x{self.address:02x} answered WIA = 0x{value:02x}, not "
                f"0x{regs.WIA_VALUE:02x} (AK8963): check that the MPU-9250's bypass is on and which chip is fitted")
        return ChipIdentity("AK8963", value, self.address)

    def _mode(self, mode: int, bits: int = 16) -> None:
        registers.write(self.bus, self.address, _CNTL1, _POWER_DOWN)
        self.clock.sleep(regs.MODE_SWITCH_WAIT_S)
        if mode != regs.MODE_POWER_DOWN:
            value = _MODE.encode(mode) | _OUTPUT_16_BIT.encode(int(bits == 16))
            registers.write(self.bus, self.address, _CNTL1, value)
            self.clock.sleep(regs.MODE_SWITCH_WAIT_S)

    def read_sensitivity_adjustment(self) -> tuple[int, int, int]:
        """ASAX..ASAZ from the fuse ROM (readable only in fuse-ROM mode)."""
        self._mode(regs.MODE_FUSE_ROM)
        self.asa = tuple(read_registers(self.bus, self.address, _ASA[0].address, len(_ASA)))
        self._mode(regs.MODE_POWER_DOWN)
        return self.asa

    def start_continuous(self, rate_hz: float = 100.0, bits: int = 16) -> None:
        mode = regs.MODE_CONTINUOUS_100HZ if rate_hz >= 100 else regs.MODE_CONTINUOUS_8HZ
        self.bits = bits
        self._mode(mode, bits)

    def data_ready(self) -> bool:
        return bool(_DRDY.decode(registers.read(self.bus, self.address, _ST1)))

    def read(self) -> MagReading | None:
        """The newest measurement, or None when none is ready.

        One 8-byte burst ST1, HXL..HZH, ST2: a single transaction per poll, and
        ending on ST2 releases the data registers whether or not DRDY was set.
        """
        data = read_registers(self.bus, self.address, _ST1.address, POLL_BYTES)
        if data[0] & ST1_RESERVED:  # not the chip's ST1: the link corrupted it, DRDY with it
            return replace(self.decode(data[1:]), garbled=f"ST1 read 0x{data[0]:02x}, with reserved bits set")
        if not _DRDY.decode(data[0]):
            return None
        reading = self.decode(data[1:], bool(_DOR.decode(data[0])))
        st2 = data[-1]
        if st2 & ST2_RESERVED or bool(_BITM.decode(st2)) != (self.bits == 16):
            return replace(reading, garbled=f"ST2 read 0x{st2:02x} ({self.bits}-bit output set up)")
        return reading

    def decode(self, data: bytes, data_overrun: bool = False) -> MagReading:
        """HXL..HZH and ST2 (7 bytes) to a reading in the accelerometer frame."""
        raw = _H.decode(data[:_H.length])
        bits = 16 if _BITM.decode(data[_H.length]) else 14
        scale = regs.UT_PER_LSB[bits]
        adjusted = [r * regs.adjustment(a) * scale for r, a in zip(raw, self.asa, strict=True)]
        return MagReading(np.array(regs.accel_frame(*adjusted)), raw, bool(_HOFL.decode(data[_H.length])),
                          data_overrun)
