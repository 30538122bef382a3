"""MPU-9250 accelerometer/gyroscope driver.

Speaks only through an :class:`~drivers.i2c.I2CBus`, so the same code runs on
i2c-dev, a serial bridge, a CAN bridge, the emulator or a replayed log.
Register facts come from :mod:`drivers.mpu9250_registers`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from drivers import mpu9250_registers as regs
from drivers import registers
from drivers.chip import ChipIdentity, DeviceIdentityError, Sleeper, confirm_identity
from drivers.i2c import BusDisconnected, I2CBus, I2CError, I2CNack, I2CTimeout, max_read_bytes, read_registers
from drivers.readings import frozen_dataclass
from drivers.registers import Field, Register

# -- every register, field and value used below, bound when the module is imported: a misspelt
# name fails the import, not the rare path (an overflow, a link fault) that uses it -------------
# (related registers share a statement, and each register's fields share one)
_WHO_AM_I, _PWR_MGMT_1, _PWR_MGMT_2 = regs.MAP.WHO_AM_I, regs.MAP.PWR_MGMT_1, regs.MAP.PWR_MGMT_2
_CONFIG, _SMPLRT_DIV, _GYRO_CONFIG, _ACCEL_CONFIG, _ACCEL_CONFIG2 = (
    regs.MAP.CONFIG, regs.MAP.SMPLRT_DIV, regs.MAP.GYRO_CONFIG, regs.MAP.ACCEL_CONFIG, regs.MAP.ACCEL_CONFIG2)
_INT_PIN_CFG, _INT_STATUS, _USER_CTRL = regs.MAP.INT_PIN_CFG, regs.MAP.INT_STATUS, regs.MAP.USER_CTRL
_FIFO_EN, _FIFO_R_W = regs.MAP.FIFO_EN, regs.MAP.FIFO_R_W
_FIFO_COUNT = regs.MAP.FIFO_COUNT  # the FIFO's byte count, 13 bits in FIFO_COUNTH:L
_SAMPLE = regs.MAP.SAMPLE  # the 14-byte burst from ACCEL_XOUT_H, also the FIFO's frame
_ACCEL_COLUMNS, _GYRO_COLUMNS = (slice(c.start, c.stop) for c in (_SAMPLE.columns(regs.MAP.ACCEL),
                                                                  _SAMPLE.columns(regs.MAP.GYRO)))
_TEMP_COLUMN = _SAMPLE.columns(regs.MAP.TEMP).start
_WORD_BYTES = _SAMPLE.dtype.itemsize  # 2: big-endian int16 words

_DLPF_CFG = _CONFIG.DLPF_CFG
_GYRO_FS_SEL, _GYRO_FCHOICE_B = _GYRO_CONFIG.GYRO_FS_SEL, _GYRO_CONFIG.FCHOICE_B
_ACCEL_FS_SEL = _ACCEL_CONFIG.ACCEL_FS_SEL
_ACCEL_FCHOICE_B, _A_DLPF_CFG = _ACCEL_CONFIG2.ACCEL_FCHOICE_B, _ACCEL_CONFIG2.A_DLPF_CFG
_I2C_MST_EN, _FIFO_OFLOW_INT = _USER_CTRL.I2C_MST_EN, _INT_STATUS.FIFO_OFLOW_INT
_FIFO_SLV0 = regs.AUX_SLAVES[0].fifo_en  # FIFO_EN.SLV0: slave 0's EXT_SENS_DATA bytes after the gyro's

_HARDWARE_RESET = _PWR_MGMT_1.compose(H_RESET=1)
_WAKE_ON_PLL = _PWR_MGMT_1.compose(CLKSEL=1)
_ALL_SENSORS_ON = _PWR_MGMT_2.compose()
_BYPASS_ON = _INT_PIN_CFG.compose(LATCH_INT_EN=1, BYPASS_EN=1)
_FIFO_QUEUES_NOTHING = _FIFO_EN.compose()
_FIFO_RESET = _USER_CTRL.compose(FIFO_RST=1)  # each OR'd with the I2C master's bit when it runs
_FIFO_ENABLE = _USER_CTRL.compose(FIFO_EN=1)
_FIFO_ENABLE_AND_RESET = _USER_CTRL.compose(FIFO_EN=1, FIFO_RST=1)
_USER_CTRL_ALL_OFF = _USER_CTRL.compose()
_MASTER_ON = _USER_CTRL.compose(I2C_MST_EN=1)
_HELD_CONFIG = (_CONFIG, _SMPLRT_DIV, _GYRO_CONFIG, _ACCEL_CONFIG, _ACCEL_CONFIG2, _PWR_MGMT_1)  # read back
_POP_FIFO = bytes([_FIFO_R_W.address])  # the write that points a burst read at FIFO_R_W
_GYRO_CODES, _ACCEL_CODES = regs.SELF_TEST_GYRO_CODES, regs.SELF_TEST_ACCEL_CODES  # factory trim, x, y, z
_GYRO_ST_ON = _GYRO_CONFIG.compose(XGYRO_CTEN=1, YGYRO_CTEN=1, ZGYRO_CTEN=1)  # GYRO_CONFIG bits 7:5
_ACCEL_ST_ON = _ACCEL_CONFIG.compose(AX_ST_EN=1, AY_ST_EN=1, AZ_ST_EN=1)  # ACCEL_CONFIG bits 7:5

RESET_SETTLE_S = 0.1  # H_RESET needs 100 ms before the chip answers normally
INT_STATUS_RESERVED = _INT_STATUS.unnamed_bits  # bits 7, 5, 2, 1 of INT_STATUS read 0


@dataclass(frozen=True)
class ImuConfig:
    """Measurement set-up. Defaults suit static capture: ±2 g, ±250 °/s, ~41-45 Hz filters, 1 kHz."""

    accel_range_g: int = 2
    gyro_range_dps: int = 250
    dlpf_cfg: int = 3  # gyro/temperature DLPF: 41 Hz bandwidth, 1 kHz internal rate
    accel_dlpf_cfg: int = 3  # accelerometer DLPF: 44.8 Hz bandwidth
    sample_rate_divider: int = 0  # output rate = 1 kHz / (1 + divider) with the DLPF on

    def __post_init__(self) -> None:
        if self.accel_range_g not in regs.ACCEL_RANGE_G_TO_FS_SEL:
            raise ValueError(f"accelerometer range must be one of 2, 4, 8, 16 g, not {self.accel_range_g}")
        if self.gyro_range_dps not in regs.GYRO_RANGE_DPS_TO_FS_SEL:
            raise ValueError(f"gyro range must be one of 250, 500, 1000, 2000 °/s, not {self.gyro_range_dps}")
        if not 0 <= self.dlpf_cfg <= 7 or not 0 <= self.accel_dlpf_cfg <= 7:
            raise ValueError("DLPF settings take 0..7")
        if not 0 <= self.sample_rate_divider <= 255:
            raise ValueError("the sample-rate divider takes 0..255")

    @property
    def accel_lsb_per_g(self) -> float:
        return regs.ACCEL_SENSITIVITY_LSB_PER_G[self.accel_range_g]

    @property
    def gyro_lsb_per_dps(self) -> float:
        return regs.GYRO_SENSITIVITY_LSB_PER_DPS[self.gyro_range_dps]

    @property
    def sample_rate_hz(self) -> float:
        return regs.sample_rate_hz(self.dlpf_cfg, 0, self.sample_rate_divider)


@frozen_dataclass  # made quickly: drivers.readings
class ImuCounts:
    """Raw samples: arrays of shape (n, 3) for accel and gyro, (n,) for temperature, in LSB; from the FIFO, the
    bytes the I2C master's slaves read at each sample too (``slave_bytes``, (n, k) uint8, EXT_SENS_DATA_00 on;
    None when the FIFO queues none). ``frames`` is the (n, 7) int64 array the three are views of (accel x, y, z,
    temperature, gyro x, y, z: the FIFO's order), for the plausibility check, which would otherwise join them
    again (``bench.analysis.imu_plausibility.frames_of``); None when the counts were made some other way."""

    accel: np.ndarray
    gyro: np.ndarray
    temperature: np.ndarray
    slave_bytes: np.ndarray | None = None
    frames: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.temperature)


@frozen_dataclass  # made quickly: drivers.readings
class FifoRead:
    counts: ImuCounts
    overflowed: bool  # samples were lost since the previous read (see ``cause``); the FIFO was reset
    cause: str = ""  # when overflowed: "overflow" (the FIFO filled up) or "link" (the link garbled a read)
    detail: str = ""  # what was seen, for the log


def fifo_frame_bytes(fifo_en: int, slave_bytes: int = 0) -> int:
    """The FIFO's frame for a FIFO_EN value (RM §4.7: the sensors in register order, accel, temperature, gyro,
    then the EXT_SENS_DATA bytes of the slaves it enables): the bench queues every sensor, and slave 0's
    ``slave_bytes`` when FIFO_EN.SLV0 is set (22 bytes with the AK8963's ST1..ST2)."""
    if fifo_en & ~_FIFO_SLV0.mask != regs.FIFO_EN_ALL_SENSORS:
        raise ValueError(f"FIFO_EN 0x{fifo_en:02x}: the driver decodes frames with every sensor queued")
    return regs.FIFO_FRAME_BYTES + (slave_bytes if _FIFO_SLV0.decode(fifo_en) else 0)


def _decode_frames(data: bytes, slave_bytes: int = 0) -> ImuCounts:
    """Whole FIFO frames (or one data burst) to counts: the sample part through the map, the slaves' bytes as
    they are.

    The sample words are read in place, a strided view of ``data`` (each frame's first 14 bytes as seven
    big-endian int16 words), and cast to int64 once: the arrays ``_SAMPLE.decode`` makes of the same bytes
    (tests/drivers/test_mpu9250_decode.py), without copying the sample part out of 22-byte frames first, at a
    third of the numpy calls (a drain decodes 50 or 100 times a simulated second).
    """
    width = _SAMPLE.length + slave_bytes
    if len(data) % width:
        raise ValueError(f"{len(data)} bytes are not whole frames of {width}")
    n = len(data) // width
    frames = np.ndarray((n, _SAMPLE.width), _SAMPLE.dtype, data, 0, (width, _WORD_BYTES)).astype(np.int64)
    slaves = None
    if slave_bytes:
        slaves = (np.ndarray((n, slave_bytes), np.uint8, data, _SAMPLE.length, (width, 1)).copy() if n
                  else np.empty((0, slave_bytes), np.uint8))
    return ImuCounts(accel=frames[:, _ACCEL_COLUMNS], temperature=frames[:, _TEMP_COLUMN],
                     gyro=frames[:, _GYRO_COLUMNS], slave_bytes=slaves, frames=frames)


class MPU9250:
    """Driver for one MPU-9250 at ``address`` on ``bus``."""

    def __init__(self, bus: I2CBus, clock: Sleeper, address: int = regs.ADDRESS_AD0_LOW):
        self.bus = bus
        self.clock = clock
        self.address = address
        self.config = ImuConfig()
        self.written: dict[str, int] = {}  # last value written to each configuration register
        self._last_status = 0  # INT_STATUS as last read
        self._user_ctrl = _USER_CTRL_ALL_OFF  # USER_CTRL bits kept by every FIFO write: the I2C master's when on
        self._fifo_en = regs.FIFO_EN_ALL_SENSORS  # what the FIFO queues, and slave 0's bytes per frame
        self.fifo_slave_bytes = 0
        self._divisors_of: tuple | None = None  # the (accel, gyro) ranges ``_divisors`` was made for (physical)
        self._divisors = np.ones(_SAMPLE.width)

    @property
    def fifo_frame_bytes(self) -> int:
        """Bytes of one FIFO frame as the FIFO is set up: 14, or 14 + slave 0's bytes."""
        return fifo_frame_bytes(self._fifo_en, self.fifo_slave_bytes)

    # -- identity and set-up -------------------------------------------------
    def probe(self) -> ChipIdentity:
        """Read WHO_AM_I; accept an MPU-9250, accept an MPU-9255 with a warning, refuse the rest.

        An unexpected value is read again a few times before the chip is blamed: a chip answers
        its identity the same way every time, so values that differ mean the link corrupted them
        (a :class:`~drivers.i2c.LinkFaultError`). Only a consistent wrong value is a wrong chip.
        """
        def who_am_i() -> int:
            return registers.read(self.bus, self.address, _WHO_AM_I)

        value = confirm_identity(self.bus, who_am_i, who_am_i(), (regs.WHO_AM_I_MPU9250, regs.WHO_AM_I_MPU9255),
                                 f"the device at 0x{self.address:02x} (WHO_AM_I)", self.address)
        if value == regs.WHO_AM_I_MPU9250:
            return ChipIdentity("MPU-9250", value, self.address)
        if value == regs.WHO_AM_I_MPU9255:
            return ChipIdentity(
                "MPU-9255", value, self.address,
                warning=f"the device at 0x{self.address:02x} is an MPU-9255 (WHO_AM_I 0x{regs.WHO_AM_I_MPU9255:02x}), "
                        "not an MPU-9250; it is register-compatible and the run continues",
            )
        known = regs.KNOWN_WHO_AM_I.get(value)
        what = f" (an {known})" if known else ""
        raise DeviceIdentityError(
            f"the device at I2C address 0x{self.address:02x} answered WHO_AM_I = 0x{value:02x}{what}, "
            f"not 0x{regs.WHO_AM_I_MPU9250:02x} (MPU-9250): check which chip is fitted and its address"
        )

    def reset(self) -> None:
        """Hardware reset, then wake with the PLL clock (the datasheet's start-up sequence)."""
        registers.write(self.bus, self.address, _PWR_MGMT_1, _HARDWARE_RESET)
        self._user_ctrl, self._fifo_en, self.fifo_slave_bytes = _USER_CTRL_ALL_OFF, regs.FIFO_EN_ALL_SENSORS, 0
        self.clock.sleep(RESET_SETTLE_S)
        registers.write(self.bus, self.address, _PWR_MGMT_1, _WAKE_ON_PLL)
        registers.write(self.bus, self.address, _PWR_MGMT_2, _ALL_SENSORS_ON)

    def configure(self, config: ImuConfig) -> None:
        """Filters, sample rate and ranges; each register written whole, its other bits zero."""
        w = self._write
        w(_CONFIG, _DLPF_CFG.encode(config.dlpf_cfg))
        w(_SMPLRT_DIV, config.sample_rate_divider)
        w(_GYRO_CONFIG, _GYRO_FS_SEL.encode(regs.GYRO_RANGE_DPS_TO_FS_SEL[config.gyro_range_dps])
          | _GYRO_FCHOICE_B.encode(0))
        w(_ACCEL_CONFIG, _ACCEL_FS_SEL.encode(regs.ACCEL_RANGE_G_TO_FS_SEL[config.accel_range_g]))
        w(_ACCEL_CONFIG2, _ACCEL_FCHOICE_B.encode(0) | _A_DLPF_CFG.encode(config.accel_dlpf_cfg))
        self.config = config

    def set_self_test(self, on: bool) -> None:
        """The self-test enables of all six axes on or off (GYRO_CONFIG and ACCEL_CONFIG bits 7:5), each register
        written whole at the configured full scale (AN-MPU-9250A-03 §3 steps 3 and 7 write 0xE0, then 0x00, at
        ±250 °/s and ±2 g)."""
        c = self.config
        self._write(_GYRO_CONFIG, _GYRO_FS_SEL.encode(regs.GYRO_RANGE_DPS_TO_FS_SEL[c.gyro_range_dps])
                    | _GYRO_FCHOICE_B.encode(0) | (_GYRO_ST_ON if on else 0))
        self._write(_ACCEL_CONFIG, _ACCEL_FS_SEL.encode(regs.ACCEL_RANGE_G_TO_FS_SEL[c.accel_range_g])
                    | (_ACCEL_ST_ON if on else 0))

    def read_self_test_codes(self) -> tuple[tuple[int, int, int], tuple[int, int, int]]:
        """The factory self-test trim codes (gyro x, y, z; accel x, y, z) from SELF_TEST_X/Y/Z_GYRO and _ACCEL."""
        gyro = read_registers(self.bus, self.address, _GYRO_CODES[0].address, len(_GYRO_CODES))
        accel = read_registers(self.bus, self.address, _ACCEL_CODES[0].address, len(_ACCEL_CODES))
        return tuple(gyro), tuple(accel)

    def enable_bypass(self) -> None:
        """Put the AK8963 on the host bus: I2C master off (USER_CTRL's other bits kept), then BYPASS_EN on."""
        self._update(_I2C_MST_EN, 0)
        self._user_ctrl = _USER_CTRL_ALL_OFF
        self._write(_INT_PIN_CFG, _BYPASS_ON)

    def enable_i2c_master(self) -> None:
        """I2C_MST_EN on (USER_CTRL's other bits kept), and kept on by every FIFO start, stop and restart after
        (the master's own set-up is ``drivers.mpu9250_i2c_master``)."""
        self._update(_I2C_MST_EN, 1)
        self._user_ctrl = _MASTER_ON

    def queue_slave_bytes(self, length: int) -> None:
        """From the next FIFO start, each frame carries slave 0's ``length`` EXT_SENS_DATA bytes (FIFO_EN.SLV0)."""
        self._fifo_en = regs.FIFO_EN_ALL_SENSORS | _FIFO_SLV0.encode(1)
        self.fifo_slave_bytes = length

    def read_back_config(self) -> dict[str, int]:
        """The configuration registers as the chip holds them (for the log and for checks)."""
        return {r.name: registers.read(self.bus, self.address, r) for r in _HELD_CONFIG}

    # -- polled samples --------------------------------------------------------
    def read_counts(self) -> ImuCounts:
        """One 14-byte burst from ACCEL_XOUT_H: accel, temperature and gyro of the same sample."""
        return _decode_frames(read_registers(self.bus, self.address, _SAMPLE.address, _SAMPLE.length))

    def accel_g(self, counts: ImuCounts) -> np.ndarray:
        return counts.accel / self.config.accel_lsb_per_g

    def gyro_dps(self, counts: ImuCounts) -> np.ndarray:
        return counts.gyro / self.config.gyro_lsb_per_dps

    @staticmethod
    def temperature_c(counts: ImuCounts) -> np.ndarray:
        return regs.temperature_c(counts.temperature)

    def physical(self, counts: ImuCounts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(:meth:`accel_g`, :meth:`gyro_dps`, :meth:`temperature_c`) of ``counts``, the same numbers: from its
        (n, 7) ``frames``, one division by each column's LSB per unit and the temperature's offset added (views of
        one array, where the three make three; a drain at 1 kHz converts 50 times a simulated second)."""
        frames = counts.frames
        if frames is None:
            return self.accel_g(counts), self.gyro_dps(counts), self.temperature_c(counts)
        scaled = self.physical_frames(frames)
        return scaled[:, _ACCEL_COLUMNS], scaled[:, _GYRO_COLUMNS], scaled[:, _TEMP_COLUMN]

    def physical_frames(self, frames: np.ndarray) -> np.ndarray:
        """(n, 7) counts in the FIFO's order (accel x, y, z, temperature, gyro x, y, z) as the (n, 7) physical
        values in the same order (g, °C, °/s): :meth:`physical`'s numbers, in one array (a drain's log message
        takes them so: bench.log.imu_samples.packed_frames)."""
        config = self.config
        key = (config.accel_range_g, config.gyro_range_dps)
        if self._divisors_of != key:
            divisors = np.empty(_SAMPLE.width)
            divisors[_ACCEL_COLUMNS] = config.accel_lsb_per_g
            divisors[_TEMP_COLUMN] = regs.TEMPERATURE_LSB_PER_C
            divisors[_GYRO_COLUMNS] = config.gyro_lsb_per_dps
            self._divisors_of, self._divisors = key, divisors
        scaled = frames / self._divisors
        scaled[:, _TEMP_COLUMN] += regs.TEMPERATURE_OFFSET_C
        return scaled

    # -- FIFO streaming ----------------------------------------------------------
    def start_fifo(self) -> None:
        """Empty the FIFO and start queueing every sample (accel, temperature, gyro)."""
        self._write(_FIFO_EN, _FIFO_QUEUES_NOTHING)
        self._write(_USER_CTRL, self._user_ctrl | _FIFO_RESET)
        registers.read(self.bus, self.address, _INT_STATUS)  # clear a stale overflow flag
        self._write(_USER_CTRL, self._user_ctrl | _FIFO_ENABLE)
        self._write(_FIFO_EN, self._fifo_en)

    def stop_fifo(self) -> None:
        self._write(_FIFO_EN, _FIFO_QUEUES_NOTHING)
        self._write(_USER_CTRL, self._user_ctrl)

    def fifo_count_bytes(self) -> int:
        (count,) = registers.read_value(self.bus, self.address, _FIFO_COUNT)
        return count

    def read_fifo(self) -> FifoRead:
        """Every whole frame queued so far.

        An overflow breaks the FIFO's frame boundary (the oldest bytes go, not the oldest frames), so
        whatever it holds then is discarded, the FIFO is reset and the caller learns that samples were lost.
        When the count says the FIFO is full, INT_STATUS (clear on read) is checked before popping. On a
        slow link the FIFO can also overflow between the count and the last byte popped, and frames popped
        from a shifted stream look like samples: so when the bytes counted plus those the sample clock can
        have added since reach the FIFO's depth, INT_STATUS is checked after the pop too. (Checking after
        every drain would cost a transaction per drain, a sixth more bus traffic at 1 kHz.)
        """
        started = self._now()
        count = self.fifo_count_bytes()
        if count > regs.FIFO_DEPTH_BYTES:  # more than the FIFO holds: the count was corrupted on the link
            again = self.fifo_count_bytes()
            if again > regs.FIFO_DEPTH_BYTES:
                return self._restart_fifo("link", f"FIFO_COUNT read {count} and {again} bytes, more than the "
                                                  f"{regs.FIFO_DEPTH_BYTES} the FIFO holds")
            count = again
        frame = self.fifo_frame_bytes
        if count > regs.FIFO_DEPTH_BYTES - frame and self._overflow_status() != "clear":
            return self._restart_fifo(*self._overflow_cause())
        frames = count // frame
        remaining = frames * frame
        chunks = []
        limit = max_read_bytes(self.bus)  # 252 (18 frames of 14, 11 of 22) unless the transport says it reads more
        chunk = max(frame, limit - limit % frame)
        pop = getattr(self.bus, "transfer_without_retry", self.bus.transfer)  # popping the FIFO is not idempotent
        try:
            while remaining:
                n = min(remaining, chunk)
                data = pop(self.address, _POP_FIFO, n)
                if len(data) != n:
                    raise I2CTimeout(f"the FIFO read from 0x{self.address:02x} returned {len(data)} of {n} bytes",
                                     self.address)
                chunks.append(data)
                remaining -= n
        except (BusDisconnected, I2CNack):
            raise  # nothing was read (a NACK is retried below us): the unit or the link is gone
        except I2CError as exc:
            # A timeout or a garbled reply while popping: the popped bytes may be lost and the frame
            # boundary with them. Start again from an empty FIFO and report the loss, caused by the link.
            return self._restart_fifo("link", f"a FIFO read was garbled ({exc})")
        if self._may_have_overflowed(count, started, frame) and self._overflow_status() != "clear":
            return self._restart_fifo(*self._overflow_cause())  # the popped frames may be shifted
        return FifoRead(_decode_frames(b"".join(chunks), self._queued_slave_bytes()), overflowed=False)

    def _queued_slave_bytes(self) -> int:
        return self.fifo_slave_bytes if _FIFO_SLV0.decode(self._fifo_en) else 0

    def _now(self) -> float | None:
        now = getattr(self.clock, "now", None)
        return None if now is None else now()

    def _may_have_overflowed(self, count: int, started: float | None, frame: int) -> bool:
        """Could the FIFO have reached its depth since ``started``, when it held ``count`` bytes of ``frame``-byte
        frames?"""
        now = self._now()
        if started is None or now is None:
            return True  # no clock to reason with: always look
        # frames, with 10 % for a sample clock faster than nominal and one frame in flight at each end
        added = (now - started) * self.config.sample_rate_hz * 1.1 + 2
        return count + added * frame >= regs.FIFO_DEPTH_BYTES

    def _overflow_status(self) -> str:
        """"overflow", "clear", or "garbled" when INT_STATUS has reserved bits set (it is clear-on-read,
        so it cannot be read again: the FIFO is restarted as after a link fault)."""
        value = registers.read(self.bus, self.address, _INT_STATUS)
        self._last_status = value
        if value & INT_STATUS_RESERVED:
            return "garbled"
        return "overflow" if _FIFO_OFLOW_INT.decode(value) else "clear"

    def _overflow_cause(self) -> tuple[str, str]:
        if self._last_status & INT_STATUS_RESERVED:
            return "link", f"INT_STATUS read 0x{self._last_status:02x}, with reserved bits set"
        return "overflow", "the FIFO overflowed"

    def _restart_fifo(self, cause: str = "overflow", detail: str = "the FIFO overflowed") -> FifoRead:
        self._write(_USER_CTRL, self._user_ctrl | _FIFO_ENABLE_AND_RESET)
        return FifoRead(_decode_frames(b"", self._queued_slave_bytes()), overflowed=True, cause=cause, detail=detail)

    def _write(self, register: Register, value: int) -> None:
        registers.write(self.bus, self.address, register, value)
        self.written[register.name] = value

    def _update(self, field: Field, value: int) -> None:
        """Read-modify-write of one field, noted in :attr:`written` like any configuration write."""
        self.written[field.register] = registers.update(self.bus, self.address, field, value)
