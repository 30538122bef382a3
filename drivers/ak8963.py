"""AK8963 magnetometer driver, reached through the MPU-9250: its bypass or its I2C master.

The chip is the same either way; only the way its registers are reached differs, so the driver speaks
through a small :class:`RegisterPort`: :class:`BypassPort` (the host bus at 0x0C, the MPU-9250's bypass
on) or ``drivers.mpu9250_i2c_master.MasterPort`` (single-register transfers through slave 4, and slave 0
reading ST1..ST2 at the sample rate into EXT_SENS_DATA and the FIFO).

Reads go ST1, HXL..ST2 in one 8-byte burst: reading ST2 is what releases the data registers for the next
measurement. Values are adjusted by the fuse-ROM sensitivity (ASA) and rotated into the accelerometer
frame. Those same 8 bytes, wherever they come from (a bypass burst, EXT_SENS_DATA, a FIFO frame), are
judged and decoded here and nowhere else (:meth:`AK8963.reading_from`, :meth:`AK8963.decode`).
"""

from __future__ import annotations

import struct
from dataclasses import replace
from typing import Protocol

import numpy as np

from drivers import ak8963_registers as regs
from drivers.chip import ChipIdentity, DeviceIdentityError, Sleeper, confirm_identity
from drivers.i2c import I2CBus, I2CTimeout, read_registers, write_register
from drivers.readings import frozen_dataclass

# -- every register, field and value used below, bound when the module is imported: a misspelt
# name fails the import, not the rare path (a garbled status byte) that uses it -----------------
_WIA, _ST1, _ST2, _CNTL1 = regs.MAP.WIA, regs.MAP.ST1, regs.MAP.ST2, regs.MAP.CNTL1
_ASA = (regs.MAP.ASAX, regs.MAP.ASAY, regs.MAP.ASAZ)  # the fuse ROM's sensitivity adjustment, x, y, z
_H = regs.MAP.H  # HX, HY, HZ, little-endian int16 on the chip's own axes

_DRDY, _DOR = _ST1.DRDY, _ST1.DOR
_BITM, _HOFL = _ST2.BITM, _ST2.HOFL
_MODE, _OUTPUT_16_BIT = _CNTL1.MODE, _CNTL1.BIT

_POWER_DOWN = _CNTL1.compose(MODE=regs.MODE_POWER_DOWN)
_ASTC = regs.MAP.ASTC
_SELF_ON, _SELF_OFF = _ASTC.compose(SELF=1), _ASTC.compose()  # the internal source on; every ASTC bit 0
SELF_TEST_POLL_S = 1e-3  # between DRDY polls while the self-test measurement is made

ST1_RESERVED = _ST1.unnamed_bits  # ST1 bits 7..2 read 0 (register map)
ST2_RESERVED = _ST2.unnamed_bits  # ST2 bits 7..5 and 2..0 read 0
POLL_BYTES = _ST2.address - _ST1.address + 1  # ST1, HXL..HZH, ST2
POLL_START = _ST1.address
_DRDY_MASK, _DOR_MASK, _BITM_MASK, _HOFL_MASK = _DRDY.mask, _DOR.mask, _BITM.mask, _HOFL.mask
_UT_PER_LSB_16, _UT_PER_LSB_14 = regs.UT_PER_LSB[16], regs.UT_PER_LSB[14]
_FLAGGED = _DRDY_MASK | ST1_RESERVED  # an ST1 with a new measurement, or one that cannot be the chip's
# a poll's 8 bytes in one unpack: ST1, the map's HX, HY, HZ words (as _H.decode reads them), ST2
_POLL_LAYOUT = struct.Struct(("<" if _H.byteorder == "little" else ">") + "B"
                             + ("h" if _H.signed else "H") * _H.count + "B")
if (_POLL_LAYOUT.size != POLL_BYTES or _H.address != _ST1.address + 1 or _H.valid_bits != 16
        or _ST2.address != _H.addresses.stop):
    raise ImportError("the AK8963 map's ST1, HXL..HZH, ST2 are not the one burst _POLL_LAYOUT reads")

BYPASS = "bypass"  # the two ways to the chip, as a unit's wiring names them (magnetometer_path)
I2C_MASTER = "i2c-master"


@frozen_dataclass  # made quickly: drivers.readings
class MagReading:
    field_uT: np.ndarray  # (3,) in the accelerometer frame, sensitivity-adjusted
    raw_counts: tuple[int, int, int]  # HX, HY, HZ as the chip reported them (its own axes)
    overflow: bool  # HOFL: the field exceeded the range; the sample is invalid
    data_overrun: bool  # DOR: a measurement was skipped because the previous one was not read
    garbled: str = ""  # why the status bytes cannot be the chip's (reserved bits set, BITM not as set up)


class RegisterPort(Protocol):
    """How the driver reaches the chip's registers. ``path`` is the wiring's name for it, ``where`` says it in
    a sentence ("behind the MPU-9250's bypass"); ``in_fifo`` is true when the continuous read's bytes also go
    into the IMU's FIFO frames."""

    path: str
    where: str
    in_fifo: bool

    def read(self, register: int, length: int) -> bytes: ...

    def write(self, register: int, value: int) -> None: ...

    def start_polling(self, register: int, length: int) -> None: ...  # from now on, read_polled gives them

    def read_polled(self) -> bytes: ...  # the ``length`` bytes from ``register``, as last read


class BypassPort:
    """The chip on the host bus (the MPU-9250's bypass on): each access one transaction at its address."""

    path = BYPASS
    where = "behind the MPU-9250's bypass"
    in_fifo = False

    def __init__(self, bus: I2CBus, address: int = regs.ADDRESS):
        self.bus, self.address = bus, address
        self._poll = (POLL_START, POLL_BYTES)

    def read(self, register: int, length: int) -> bytes:
        return read_registers(self.bus, self.address, register, length)

    def write(self, register: int, value: int) -> None:
        write_register(self.bus, self.address, register, value)

    def start_polling(self, register: int, length: int) -> None:
        self._poll = (register, length)  # nothing to set up: each poll is a burst read of its own

    def read_polled(self) -> bytes:
        return read_registers(self.bus, self.address, *self._poll)  # read(), without its call: 100 a second


class AK8963:
    def __init__(self, bus: I2CBus, clock: Sleeper, address: int = regs.ADDRESS, port: RegisterPort | None = None):
        self.bus = bus
        self.clock = clock
        self.address = address
        self.port: RegisterPort = port if port is not None else BypassPort(bus, address)
        self.asa = (128, 128, 128)
        self.bits = 16
        self._adjustment_of: tuple[int, ...] | None = None  # the ASA that _factors were worked out for
        self._factors = (1.0, 1.0, 1.0)

    @property
    def path(self) -> str:
        return self.port.path

    def probe(self) -> ChipIdentity:
        """Read WIA; an unexpected value is read again before the chip is blamed (see confirm_identity)."""

        def wia() -> int:
            return self.port.read(_WIA.address, 1)[0]

        value = confirm_identity(self.bus, wia, wia(), (regs.WIA_VALUE,),
                                 f"the magnetometer at 0x{self.address:02x} (WIA)", self.address)
        if value != regs.WIA_VALUE:
            check = ("check that the MPU-9250's bypass is on" if self.port.path == BYPASS
                     else "check that the MPU-9250's I2C master reaches it")
            raise DeviceIdentityError(
                f"the magnetometer at I2C address 0x{self.address:02x} answered WIA = 0x{value:02x}, not "
                f"0x{regs.WIA_VALUE:02x} (AK8963): {check} and which chip is fitted")
        return ChipIdentity("AK8963", value, self.address)

    def _mode(self, mode: int, bits: int = 16) -> None:
        self.port.write(_CNTL1.address, _POWER_DOWN)
        self.clock.sleep(regs.MODE_SWITCH_WAIT_S)
        if mode != regs.MODE_POWER_DOWN:
            value = _MODE.encode(mode) | _OUTPUT_16_BIT.encode(int(bits == 16))
            self.port.write(_CNTL1.address, value)
            self.clock.sleep(regs.MODE_SWITCH_WAIT_S)

    def read_sensitivity_adjustment(self) -> tuple[int, int, int]:
        """ASAX..ASAZ from the fuse ROM (readable only in fuse-ROM mode)."""
        self._mode(regs.MODE_FUSE_ROM)
        self.asa = tuple(self.port.read(_ASA[0].address, len(_ASA)))
        self._mode(regs.MODE_POWER_DOWN)
        return self.asa

    def start_continuous(self, rate_hz: float = 100.0, bits: int = 16) -> None:
        """Continuous measurement; then ST1..ST2 are read as the port polls them (through the I2C master:
        at every sample, into EXT_SENS_DATA and the FIFO)."""
        mode = regs.MODE_CONTINUOUS_100HZ if rate_hz >= 100 else regs.MODE_CONTINUOUS_8HZ
        self.bits = bits
        self._mode(mode, bits)
        self.port.start_polling(POLL_START, POLL_BYTES)

    def self_test(self, bits: int = 16) -> MagReading:
        """The datasheet's self-test sequence (MS1356-E-02 §6.4.5): power-down, ASTC.SELF = 1, self-test mode
        (MODE 1000) at ``bits`` output, DRDY polled, the data read (HXL..ST2, which ends the read), ASTC = 0,
        power-down. The reading is sensitivity-adjusted with :attr:`asa` (read the fuse ROM first); its
        ``raw_counts`` are the chip's, to be judged after adjustment against ``regs.SELF_TEST_RANGE_LSB``."""
        self._mode(regs.MODE_POWER_DOWN)
        self.port.write(_ASTC.address, _SELF_ON)
        self._mode(regs.MODE_SELF_TEST, bits)
        self.clock.sleep(regs.MEASUREMENT_TIME_S)
        waited = regs.MEASUREMENT_TIME_S
        while not self.data_ready():
            if waited >= regs.SELF_TEST_TIMEOUT_S:
                self.port.write(_ASTC.address, _SELF_OFF)
                raise I2CTimeout(f"the AK8963 at 0x{self.address:02x} set no DRDY within "
                                 f"{regs.SELF_TEST_TIMEOUT_S * 1e3:g} ms of its self-test request", self.address)
            self.clock.sleep(SELF_TEST_POLL_S)
            waited += SELF_TEST_POLL_S
        data = self.port.read(_H.address, _ST2.address - _H.address + 1)  # HXL..HZH, ST2
        self.port.write(_ASTC.address, _SELF_OFF)
        self._mode(regs.MODE_POWER_DOWN)
        return self.decode(data)

    def data_ready(self) -> bool:
        return bool(_DRDY.decode(self.port.read(_ST1.address, 1)[0]))

    def read(self) -> MagReading | None:
        """The newest measurement, or None when none is ready.

        One 8-byte burst ST1, HXL..HZH, ST2 (through the bypass a single transaction per poll, and ending
        on ST2 releases the data registers whether or not DRDY was set). Through the I2C master it is the
        bytes slave 0 read at the IMU's last sample, from EXT_SENS_DATA: that read released the data, so
        DRDY shows there for one IMU sample period after each measurement; a poll can miss a measurement
        (the IMU sampling faster than the magnetometer) or see one twice (polled twice within a sample
        period). Every measurement, once, is in the FIFO frames (:meth:`readings_in_frames`).
        """
        return self.reading_from(self.port.read_polled())

    def reading_from(self, data: bytes) -> MagReading | None:
        """ST1, HXL..HZH, ST2 as read in one burst (from the chip, EXT_SENS_DATA or a FIFO frame), judged: None
        when ST1 says no new measurement, a ``garbled`` reading when the status bytes cannot be the chip's.

        A new measurement with plain status bytes (every poll but a rare one) is decoded here from one unpack
        of the 8 bytes, with the same numbers and operations as :meth:`decode` (which the other cases take, and
        the tests hold this one to): it runs 100 times a second in a recording."""
        st1, hx, hy, hz, st2 = _POLL_LAYOUT.unpack_from(data)
        if st1 & ST1_RESERVED:  # not the chip's ST1: the link corrupted it, DRDY with it
            return replace(self.decode(data[1:]), garbled=f"ST1 read 0x{st1:02x}, with reserved bits set")
        if not st1 & _DRDY_MASK:
            return None
        sixteen = self.bits == 16
        if st2 & ST2_RESERVED or bool(st2 & _BITM_MASK) != sixteen:
            return replace(self.decode(data[1:], bool(st1 & _DOR_MASK)),
                           garbled=f"ST2 read 0x{st2:02x} ({self.bits}-bit output set up)")
        scale = _UT_PER_LSB_16 if sixteen else _UT_PER_LSB_14  # BITM is as set up (just checked)
        ax, ay, az = self._adjustment()
        return MagReading(np.array(regs.accel_frame(hx * ax * scale, hy * ay * scale, hz * az * scale)),
                          (hx, hy, hz), bool(st2 & _HOFL_MASK), bool(st1 & _DOR_MASK))

    def readings_in_frames(self, frames: np.ndarray) -> list[tuple[int, MagReading]]:
        """The measurements in FIFO frames' slave bytes ((n, k) bytes, ST1..ST2 first): (frame index, reading)
        for each frame whose ST1 has DRDY set (a new measurement) or cannot be the chip's (garbled)."""
        frames = np.asarray(frames, dtype=np.uint8)
        if frames.ndim != 2 or frames.shape[1] < POLL_BYTES:
            return []
        # the frames' ST1..ST2 as one bytes object, 8 a frame, and ST1 every 8th byte: a drain holds a few tens
        # of frames, 100 drains a second, where numpy's per-call cost was most of it
        data = frames[:, :POLL_BYTES].tobytes()
        out = []
        for i, st1 in enumerate(data[::POLL_BYTES]):
            if st1 & _FLAGGED:
                reading = self.reading_from(data[i * POLL_BYTES:(i + 1) * POLL_BYTES])
                if reading is not None:
                    out.append((i, reading))
        return out

    def decode(self, data: bytes, data_overrun: bool = False) -> MagReading:
        """HXL..HZH and ST2 (7 bytes) to a reading in the accelerometer frame."""
        raw = _H.decode(data[:_H.length])
        st2 = data[_H.length]
        scale = regs.UT_PER_LSB[16 if _BITM.decode(st2) else 14]
        ax, ay, az = self._adjustment()
        hx, hy, hz = raw
        return MagReading(np.array(regs.accel_frame(hx * ax * scale, hy * ay * scale, hz * az * scale)), raw,
                          bool(_HOFL.decode(st2)), data_overrun)

    def _adjustment(self) -> tuple[float, float, float]:
        """The fuse ROM's sensitivity adjustment factors for ``asa``, worked out once per ASA (a poll every 10 ms
        decodes with them)."""
        if self._adjustment_of != self.asa:
            self._adjustment_of, self._factors = self.asa, tuple(regs.adjustment(a) for a in self.asa)
        return self._factors
