"""TCS34725 RGBC light sensor driver, used as a coarse sun sensor on each face.

Lux and colour temperature follow ams design note DN40. ``measure_auto``
re-measures a face that reads near saturation or near the dark floor at a
better gain and integration time.
"""

from __future__ import annotations

import struct

from drivers import tcs34725_registers as regs
from drivers.chip import ChipIdentity, DeviceIdentityError, Sleeper, confirm_identity
from drivers.i2c import I2CBus, I2CTimeout
from drivers.readings import frozen_dataclass
from drivers.registers import BYTE_MASK, Register

# -- every register, field and value used below, bound when the module is imported: a misspelt
# name fails the import, not the rare path (a reading that never becomes valid) that uses it -----
_ID = regs.MAP.ID
_ENABLE = regs.MAP.ENABLE
_ATIME = regs.MAP.ATIME
_CONTROL = regs.MAP.CONTROL
_STATUS = regs.MAP.STATUS  # the register just before CDATAL
_RGBC = regs.MAP.RGBC  # clear, red, green, blue, little-endian uint16 from CDATAL

_AGAIN = _CONTROL.AGAIN
_AVALID = _STATUS.AVALID

# a streaming read: STATUS and C, R, G, B in one burst (one command byte with auto-increment), in one unpack
_CONTINUOUS_READ = bytes([regs.COMMAND | regs.AUTO_INCREMENT | _STATUS.address])
_CONTINUOUS_BYTES = 1 + _RGBC.length
_CONTINUOUS_LAYOUT = struct.Struct(("<" if _RGBC.byteorder == "little" else ">") + "B"
                                   + ("h" if _RGBC.signed else "H") * _RGBC.count)
if _RGBC.address != _STATUS.address + 1 or _RGBC.valid_bits != 16 or _CONTINUOUS_LAYOUT.size != _CONTINUOUS_BYTES:
    raise ImportError("the TCS34725 map's STATUS, CDATAL..BDATAH are not the one burst _CONTINUOUS_LAYOUT reads")
_AVALID_MASK = _AVALID.mask

_POWER_ON = _ENABLE.compose(PON=1)  # the oscillator on, no integration
_POWER_ON_AND_INTEGRATE = _ENABLE.compose(PON=1, AEN=1)

# Gain/integration settings from least to most sensitive: (ATIME, gain).
# 24 ms x1, 154 ms x1, 154 ms x4, 154 ms x16, 614 ms x60 (10, 64, 64, 64 and 256 cycles of 2.4 ms).
RANGE_LADDER: tuple[tuple[int, int], ...] = (
    (regs.atime_for_cycles(10), 1), (regs.atime_for_cycles(64), 1), (regs.atime_for_cycles(64), 4),
    (regs.atime_for_cycles(64), 16), (regs.atime_for_cycles(256), 60))
DARK_FLOOR_FRACTION = 0.02  # a clear count below 2 % of full scale is too close to the dark floor
AVALID_TIMEOUT_FACTOR = 3.0  # wait at most this many integration times for AVALID


@frozen_dataclass  # made quickly: drivers.readings
class RgbcReading:
    clear: int
    red: int
    green: int
    blue: int
    atime: int
    gain: int

    @property
    def integration_ms(self) -> float:
        return regs.integration_ms(self.atime)

    @property
    def full_scale(self) -> int:
        return regs.full_scale_counts(self.atime)

    @property
    def saturated(self) -> bool:
        limit = regs.usable_limit_counts(self.atime)
        return max(self.clear, self.red, self.green, self.blue) >= limit

    @property
    def counts_per_lux(self) -> float:
        return regs.counts_per_lux(self.atime, self.gain)

    def as_dict(self) -> dict:
        return {"clear": self.clear, "red": self.red, "green": self.green, "blue": self.blue, "atime": self.atime,
                "gain": self.gain, "integration_ms": self.integration_ms, "saturated": self.saturated}


@frozen_dataclass  # made quickly: drivers.readings
class LuxCct:
    ir: float
    lux: float
    cct_k: float | None  # None when R′ is not positive


def dn40(clear: float, red: float, green: float, blue: float, atime: int, gain: int,
         glass_attenuation: float = 1.0) -> LuxCct:
    """Lux and correlated colour temperature by the ams DN40 formulas."""
    ir = (red + green + blue - clear) / 2.0
    ir = ir if ir > 0 else 0.0
    r, g, b = red - ir, green - ir, blue - ir
    g2 = 0.136 * r + 1.000 * g - 0.444 * b
    lux = g2 / regs.counts_per_lux(atime, gain, glass_attenuation)
    cct = 3810.0 * b / r + 1391.0 if r > 0 else None
    return LuxCct(ir, lux, cct)


class TCS34725:
    def __init__(self, bus: I2CBus, clock: Sleeper, address: int = regs.ADDRESS, where: str = ""):
        self.bus = bus
        self.clock = clock
        self.address = address
        self.where = where or f"address 0x{address:02x}"
        self.atime = _ATIME.reset
        self.gain = 1
        self._ready_at = 0.0

    def _read(self, first: int, length: int) -> bytes:
        """``length`` bytes from register address ``first`` on (the command byte with auto-increment)."""
        return self.bus.transfer(self.address, bytes([regs.COMMAND | regs.AUTO_INCREMENT | first]), length)

    def _write(self, register: Register, value: int) -> None:
        self.bus.transfer(self.address, bytes([regs.COMMAND | register.address, value & BYTE_MASK]))

    def probe(self) -> ChipIdentity:
        """Read ID; an unexpected value is read again before the sensor is blamed (see confirm_identity)."""

        def chip_id() -> int:
            return self._read(_ID.address, 1)[0]

        value = confirm_identity(self.bus, chip_id, chip_id(), regs.KNOWN_IDS, f"the light sensor on {self.where}",
                                 self.address)
        part = regs.KNOWN_IDS.get(value)
        if part is None:
            raise DeviceIdentityError(
                f"the light sensor on {self.where} answered ID = 0x{value:02x}, not 0x{regs.ID_TCS34725:02X} "
                f"(TCS34725) or 0x{regs.ID_TCS34727:02X} (TCS34727): check which sensor is fitted on that channel")
        return ChipIdentity(part, value, self.address)

    def power_on(self) -> None:
        """PON, the datasheet's 2.4 ms wait, then AEN: the first result comes one integration later."""
        self._write(_ENABLE, _POWER_ON)
        self.clock.sleep(regs.POWER_ON_WAIT_S)
        self._write(_ENABLE, _POWER_ON_AND_INTEGRATE)

    def configure(self, atime: int, gain: int) -> None:
        if gain not in regs.GAINS:
            raise ValueError(f"gain must be one of {regs.GAINS}, not {gain}")
        if not 0 <= atime <= 255:
            raise ValueError("ATIME takes 0..255")
        self._write(_ATIME, atime)
        self._write(_CONTROL, _AGAIN.encode(regs.GAINS.index(gain)))
        self.atime, self.gain = atime, gain

    def start(self) -> None:
        """Restart the integration (AEN off, then on): the next result integrates only light from now on."""
        self._write(_ENABLE, _POWER_ON)
        self._write(_ENABLE, _POWER_ON_AND_INTEGRATE)
        self._ready_at = self.clock.now() + regs.POWER_ON_WAIT_S + regs.integration_ms(self.atime) / 1000.0

    @property
    def ready_at(self) -> float:
        """When the integration that :meth:`start` began completes (clock time)."""
        return self._ready_at

    def collect(self) -> RgbcReading:
        """Wait for the integration :meth:`start` began, then read C, R, G, B in one burst."""
        integration_s = regs.integration_ms(self.atime) / 1000.0
        self.clock.sleep(self._ready_at - self.clock.now())
        waited, step = 0.0, max(integration_s / 10.0, 0.0024)
        while not _AVALID.decode(self._read(_STATUS.address, 1)[0]):
            if waited > AVALID_TIMEOUT_FACTOR * integration_s + 0.01:
                raise I2CTimeout(f"the light sensor on {self.where} never reported a valid reading (AVALID)",
                                 self.address)
            self.clock.sleep(step)
            waited += step
        c, r, g, b = _RGBC.decode(self._read(_RGBC.address, _RGBC.length))
        return RgbcReading(c, r, g, b, self.atime, self.gain)

    def read_continuous(self) -> RgbcReading | None:
        """While the chip integrates back to back: STATUS and C, R, G, B in one 9-byte burst.

        Returns the latest result (None before the first one); the next is
        expected one integration time later. Cheaper than :meth:`measure` for
        streaming, since the integration is not restarted.
        """
        data = self.bus.transfer(self.address, _CONTINUOUS_READ, _CONTINUOUS_BYTES)  # _read, its command made once
        self._ready_at += regs.integration_ms(self.atime) / 1000.0
        if not data[0] & _AVALID_MASK:
            return None
        if len(data) != _CONTINUOUS_BYTES:
            c, r, g, b = _RGBC.decode(data[1:])  # a reply of another length: decode says what is wrong with it
        else:
            _, c, r, g, b = _CONTINUOUS_LAYOUT.unpack(data)  # what _RGBC.decode makes of data[1:], in one go
        return RgbcReading(c, r, g, b, self.atime, self.gain)

    def measure(self) -> RgbcReading:
        """A fresh reading: restart the integration, wait for AVALID, read."""
        self.start()
        return self.collect()

    def measure_auto(self, start: int = 1, ladder=RANGE_LADDER, max_steps: int = 6) -> tuple[RgbcReading, int]:
        """Measure, stepping down the ladder on saturation and up near the dark floor.

        Returns the reading and the ladder index it was taken at. A face that is
        saturated even at the least sensitive setting is returned saturated.
        """
        (reading, index), = measure_auto_many([self], [start], ladder, max_steps)
        return reading, index


def next_range(reading: RgbcReading, index: int, tried: set[int], ladder=RANGE_LADDER) -> int | None:
    """The ladder index to measure at next, or None when this reading is the one to keep."""
    if reading.saturated and index > 0 and index - 1 not in tried:
        return index - 1
    if (not reading.saturated and reading.clear < DARK_FLOOR_FRACTION * reading.full_scale
            and index < len(ladder) - 1 and index + 1 not in tried):
        return index + 1
    return None


def measure_together(sensors: list[TCS34725], settings: list[tuple[int, int]]) -> list[RgbcReading]:
    """Integrate on every sensor at once (each at its own setting): one wait for them all, not one each."""
    for sensor, (atime, gain) in zip(sensors, settings, strict=True):
        if (sensor.atime, sensor.gain) != (atime, gain):
            sensor.configure(atime, gain)
        sensor.start()
    return [sensor.collect() for sensor in sensors]


def measure_auto_many(sensors: list[TCS34725], starts: list[int], ladder=RANGE_LADDER,
                      max_steps: int = 6) -> list[tuple[RgbcReading, int]]:
    """Auto-ranged readings of several sensors, the ones still ranging measured together each round."""
    index = [min(max(s, 0), len(ladder) - 1) for s in starts]
    tried: list[set[int]] = [set() for _ in sensors]
    result: list[tuple[RgbcReading, int] | None] = [None] * len(sensors)
    pending = list(range(len(sensors)))
    for _ in range(max_steps):
        if not pending:
            break
        readings = measure_together([sensors[i] for i in pending], [ladder[index[i]] for i in pending])
        still = []
        for i, reading in zip(pending, readings, strict=True):
            tried[i].add(index[i])
            result[i] = (reading, index[i])
            step = next_range(reading, index[i], tried[i], ladder)
            if step is not None:
                index[i] = step
                still.append(i)
        pending = still
    return result  # type: ignore[return-value]
