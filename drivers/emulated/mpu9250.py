"""Register-level emulated MPU-9250.

Samples are produced on the chip's own sample clock (1 kHz / (1 + SMPLRT_DIV)
with the DLPF on): before each transaction the chip catches up to the
virtual time, latching the newest sample into the data registers and pushing
every sample into the FIFO when it is enabled. The values come from the
emulated world through the unit's error model (see ``fixtures/profile.py``):

    counts = round(S · ((1 + s·ΔT) · diag(1 + scale_error) · misalignment · x + offset + drift(T_die) + n))

clipped to int16, with s the accelerometer's sensitivity drift per °C (``scale_tempco``; 0 for the gyro) and
ΔT = T_die − 25 °C, drift the offsets' polynomial in the world's die temperature (which the temperature
register reports), n the noise of :mod:`drivers.emulated.noise` (a function of the sample's index and time,
whatever the reads), and shifted by the offset registers: the gyro by
X_OFFS_USR · 4 / 2^FS_SEL LSB (RM-MPU-9250A-00 §4.3), the accelerometer by (XA_OFFS − its power-up value)
· 0.98 mg (§4.39; the power-up value is the factory trim, the profile's ``accel_offset_trim``). Both are
added, as InvenSense's MotionDriver writes them (``mpu_set_gyro_bias_reg`` writes the negated bias,
``mpu_set_accel_bias_6500_reg`` subtracts the bias from the register).

With USER_CTRL.I2C_MST_EN set, the internal I2C master (:mod:`drivers.emulated.mpu9250_i2c_master`)
makes its transfers on the auxiliary bus at every sample, at the sample's time; the FIFO takes the
EXT_SENS_DATA bytes of the slaves whose FIFO enable is set after each sample's sensor bytes (register
order, RM §4.11 and §4.37). Samples are made for a run of times at once, and ahead of time in blocks while
nothing that shapes them changes (:mod:`drivers.emulated.mpu9250_ahead`).
"""

from __future__ import annotations

import math
from typing import NamedTuple, Protocol

import numpy as np

from drivers import mpu9250_registers as regs
from drivers.emulated import self_test
from drivers.emulated.mpu9250_ahead import FramesAhead
from drivers.emulated.mpu9250_fifo import fifo_columns, fifo_frames
from drivers.emulated.mpu9250_i2c_master import AuxiliaryDevice, I2CMaster
from drivers.emulated.noise import ImuNoise, noise_seed
from drivers.emulated.register_device import ADDRESS_SPACE, RegisterDevice
from drivers.emulated.tempco import TEMPCO_REFERENCE_C, offset_drift
from drivers.registers import Field

# -- every register, field and value used below, bound when the module is imported: a misspelt
# name fails the import, not the rare path (a FIFO overflow, a reset) that uses it --------------
# (related registers share a statement, and each register's fields share one)
_CONFIG, _SMPLRT_DIV, _GYRO_CONFIG, _ACCEL_CONFIG, _ACCEL_CONFIG2 = (
    regs.MAP.CONFIG, regs.MAP.SMPLRT_DIV, regs.MAP.GYRO_CONFIG, regs.MAP.ACCEL_CONFIG, regs.MAP.ACCEL_CONFIG2)
_WHO_AM_I, _FIFO_EN, _INT_STATUS = regs.MAP.WHO_AM_I, regs.MAP.FIFO_EN, regs.MAP.INT_STATUS
_USER_CTRL, _PWR_MGMT_1 = regs.MAP.USER_CTRL, regs.MAP.PWR_MGMT_1
_FIFO_COUNT = regs.MAP.FIFO_COUNT  # the FIFO's byte count as the chip reports it, FIFO_COUNTH then L
_SAMPLE = regs.MAP.SAMPLE  # the data registers' frame: accel, temperature, gyro
_ACCEL, _TEMP, _GYRO = regs.MAP.ACCEL, regs.MAP.TEMP, regs.MAP.GYRO

_DLPF_CFG, _FIFO_MODE = _CONFIG.DLPF_CFG, _CONFIG.FIFO_MODE
_GYRO_FCHOICE_B, _GYRO_FS_SEL = _GYRO_CONFIG.FCHOICE_B, _GYRO_CONFIG.GYRO_FS_SEL
_ACCEL_FS_SEL = _ACCEL_CONFIG.ACCEL_FS_SEL
_A_DLPF_CFG, _ACCEL_FCHOICE_B = _ACCEL_CONFIG2.A_DLPF_CFG, _ACCEL_CONFIG2.ACCEL_FCHOICE_B
_BYPASS_EN = regs.MAP.INT_PIN_CFG.BYPASS_EN
# USER_CTRL's FIFO enable is _FIFO_ON (FIFO_EN, the register, says what the FIFO queues)
_I2C_MST_EN, _FIFO_ON, _FIFO_RST = _USER_CTRL.I2C_MST_EN, _USER_CTRL.FIFO_EN, _USER_CTRL.FIFO_RST
_I2C_MST_RST, _SLV_3_FIFO_EN = _USER_CTRL.I2C_MST_RST, regs.MAP.I2C_MST_CTRL.SLV_3_FIFO_EN
_GYRO_OFFSET, _ACCEL_OFFSET = regs.MAP.GYRO_OFFSET, regs.ACCEL_OFFSET  # X/Y/Z_OFFS_USR; XA, YA, ZA_OFFSET
_SLEEP, _H_RESET = _PWR_MGMT_1.SLEEP, _PWR_MGMT_1.H_RESET
# (address, mask) of the bits asked of every transaction (the bypass: each one to the AK8963; SLEEP: each one
# to this chip), tested in place rather than through Field.get's two calls
_BYPASS_BIT, _MASTER_BIT, _SLEEP_BIT = ((f.register_address, f.mask) for f in (_BYPASS_EN, _I2C_MST_EN, _SLEEP))
_FIFO_ON_BIT, _SLV_3_FIFO_BIT = ((f.register_address, f.mask) for f in (_FIFO_ON, _SLV_3_FIFO_EN))  # every drain
_RAW_DATA_RDY_INT, _FIFO_OFLOW_INT = _INT_STATUS.RAW_DATA_RDY_INT, _INT_STATUS.FIFO_OFLOW_INT
_RAW_DATA_RDY_MASK = _RAW_DATA_RDY_INT.encode(1)  # the bit set at each sample, OR'd in directly
_QUEUE_SLAVES_0_2 = _FIFO_EN.compose(SLV0=1, SLV1=1, SLV2=1)  # slave 3's enable is I2C_MST_CTRL.SLV_3_FIFO_EN

_ACCEL_FS = {v: k for k, v in regs.ACCEL_RANGE_G_TO_FS_SEL.items()}
_GYRO_FS = {v: k for k, v in regs.GYRO_RANGE_DPS_TO_FS_SEL.items()}
_MAX_FIFO_FRAMES = regs.FIFO_DEPTH_BYTES // 2 + 1  # more samples than the FIFO holds, at two bytes or more each
_MASTER_CATCH_UP_SAMPLES = 4096  # a longer idle with the master on runs only its last this many cycles
_TIMING = frozenset(r.address for r in (_SMPLRT_DIV, _CONFIG, _GYRO_CONFIG))  # they set the sample clock
# what the scales and output shifts depend on: XG_OFFSET_H..ZG_OFFSET_L, SMPLRT_DIV, CONFIG, GYRO_CONFIG,
# ACCEL_CONFIG, ACCEL_CONFIG2 (one run of addresses), and XA_OFFSET_H..ZA_OFFSET_L
_SCALES = (slice(_GYRO_OFFSET.address, _ACCEL_CONFIG2.address + 1),
           slice(_ACCEL_OFFSET[0].address, _ACCEL_OFFSET[-1].address + _ACCEL_OFFSET[-1].length))
_SAMPLE_BYTES = slice(_SAMPLE.address, _SAMPLE.address + _SAMPLE.length)  # where the newest sample is latched
_ACCEL_COLUMNS, _GYRO_COLUMNS = (slice(c.start, c.stop) for c in (_SAMPLE.columns(_ACCEL), _SAMPLE.columns(_GYRO)))
_TEMP_COLUMN = _SAMPLE.columns(_TEMP).start
_INT16 = np.iinfo(np.int16)

# the addresses the per-byte paths compare against
_FIFO_R_W_ADDRESS = regs.MAP.FIFO_R_W.address
_INT_STATUS_ADDRESS = _INT_STATUS.address
_CLEARED_ON_READ = frozenset((_INT_STATUS_ADDRESS, regs.MAP.I2C_MST_STATUS.address))
_FIFO_EN_ADDRESS = _FIFO_EN.address
# the registers whose reads are more than the register file's byte (read_byte), in address order
_HOOKED_ADDRESSES = tuple(sorted((_FIFO_R_W_ADDRESS, *_FIFO_COUNT.addresses, *_CLEARED_ON_READ)))
_READ_HOOKS = bytes(int(address in _HOOKED_ADDRESSES) for address in range(ADDRESS_SPACE))  # 1 at each


class ImuTruth(Protocol):
    def imu_truth(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


class EmulatedMPU9250(RegisterDevice):
    def __init__(self, world: ImuTruth, profile, rng: np.random.Generator):
        # profile: the unit's IMU error terms (.accel and .gyro each with gain, offset, noise_density,
        # bias_instability, rate_random_walk, offset_tempco; .who_am_i; .accel_offset_trim, the XA/YA/ZA_OFFS
        # factory trim), plain values: the twin knows no emulation profile (fixtures sit above drivers)
        self.world, self.profile = world, profile
        self.noise_seed = noise_seed(rng)  # the noise streams' seed, from the run's
        self._noise = ImuNoise(self.noise_seed)
        self._noise_base = 0  # samples made on earlier sample clocks: the noise's index goes on across restarts
        self.fifo = bytearray()
        self._last_fifo_byte = 0  # what FIFO_R_W reads while the FIFO is empty: the last byte popped
        self._last_tick = None  # index of the newest sample produced, on the current sample clock
        self._tick_origin_s = 0.0
        self._tick_period_s = 1e-3
        self._frame_cache: tuple | None = None  # (registers it depends on, (accel, gyro models), _FrameModel)
        self._ahead = FramesAhead()  # the samples made ahead while nothing that shapes them changes
        super().__init__(regs.MAP)
        self.master = I2CMaster(self.registers)  # the internal I2C master, on this register file
        self._power_up_values()

    def _power_up_values(self) -> None:
        """What differs from the map's reset values on this unit: WHO_AM_I and the accelerometer's factory
        trim in XA/YA/ZA_OFFSET (XA_OFFS in bits 15:1, the reserved bit 0 clear)."""
        self.registers[_WHO_AM_I.address] = self.profile.who_am_i
        self_test.set_trim_codes(self.registers, self.profile)  # SELF_TEST_X/Y/Z_GYRO, _ACCEL
        for word, trim in zip(_ACCEL_OFFSET, self._accel_trim, strict=True):
            word.set(self.registers, (trim << regs.ACCEL_OFFSET_RESERVED_BITS,))

    @property
    def _accel_trim(self) -> tuple[int, int, int]:
        return tuple(self.profile.accel_offset_trim)

    def attach_auxiliary(self, address: int, device: AuxiliaryDevice) -> None:
        """A device on the auxiliary I2C bus (the AK8963 at 0x0C), which the I2C master reaches."""
        self.master.attach(address, device)

    # -- configuration as the registers say it -------------------------------------
    @property
    def sample_rate_hz(self) -> float:
        r = self.registers
        return regs.sample_rate_hz(_DLPF_CFG.get(r), _GYRO_FCHOICE_B.get(r), r[_SMPLRT_DIV.address])

    @property
    def bypass_enabled(self) -> bool:
        """The AK8963 is on the host bus: INT_PIN_CFG.BYPASS_EN set and the I2C master off."""
        r = self.registers
        return bool(r[_BYPASS_BIT[0]] & _BYPASS_BIT[1]) and not r[_MASTER_BIT[0]] & _MASTER_BIT[1]

    @property
    def sleeping(self) -> bool:
        return bool(self.registers[_SLEEP_BIT[0]] & _SLEEP_BIT[1])

    # -- register side effects -----------------------------------------------------
    def on_self_clearing(self, field: Field) -> None:
        if field == _H_RESET:
            self.reset_registers()
            self._power_up_values()
            self.fifo.clear()
            self.master.reset()
            self._stop_clock()
        elif field == _FIFO_RST:
            self.fifo.clear()
        elif field == _I2C_MST_RST:
            self.master.reset()

    def write_byte(self, address: int, value: int) -> None:
        before = self.sample_rate_hz
        super().write_byte(address, value)
        if address in _TIMING and self.sample_rate_hz != before:
            self._stop_clock()  # the sample clock restarts at the new rate
        if address == _FIFO_R_W_ADDRESS:
            self._push_fifo(bytes([value]))

    def transaction(self, write: bytes, read_length: int, now: float) -> bytes:
        """A drain's two reads (FIFO_COUNTH:L, then a burst of FIFO_R_W) go straight to what
        RegisterDevice.transaction makes of them (update, the pointer, the read, the pointer after it); anything
        else goes through it. A drain every 20 ms at 1 kHz makes them 100 times a second."""
        if len(write) == 1 and read_length:
            start = write[0]
            if start == _FIFO_R_W_ADDRESS:
                self.update(now)
                self.pointer = start
                return self.read_block(read_length)
            if start == _FIFO_COUNT.address and read_length == _FIFO_COUNT.length:
                self.update(now)
                self.pointer = self.next_pointer(start + read_length - 1)
                return len(self.fifo).to_bytes(_FIFO_COUNT.length, _FIFO_COUNT.byteorder)
        return super().transaction(write, read_length, now)

    def next_pointer(self, address: int) -> int:
        if address == _FIFO_R_W_ADDRESS:
            return address  # burst reads of FIFO_R_W keep popping the FIFO
        return super().next_pointer(address)

    def read_block(self, length: int) -> bytes:
        if self.pointer != _FIFO_R_W_ADDRESS:
            return super().read_block(length)
        data = bytes(self.fifo[:length])  # a burst from FIFO_R_W pops the FIFO
        del self.fifo[:length]
        if data:
            self._last_fifo_byte = data[-1]
        return data + bytes([self._last_fifo_byte]) * (length - len(data))  # empty: the last byte again

    def run_length(self, address: int, most: int) -> int:
        """Runs end at FIFO_R_W, which keeps the pointer (``next_pointer``)."""
        if address <= _FIFO_R_W_ADDRESS:
            return min(most, _FIFO_R_W_ADDRESS + 1 - address)
        return min(most, ADDRESS_SPACE - address)

    def read_run(self, start: int, count: int) -> bytes:
        """One slice of the register file, with the registers whose reads do more (``_READ_HOOKS``) read one
        by one in address order: their side effects reach no other register, so the slice stays exact."""
        if start == _FIFO_COUNT.address and count == _FIFO_COUNT.length:  # FIFO_COUNTH:L, every drain's first read
            return len(self.fifo).to_bytes(_FIFO_COUNT.length, _FIFO_COUNT.byteorder)  # what read_byte gives each
        stop = start + count
        data = self.registers[start:stop]
        if _READ_HOOKS.find(1, start, stop) >= 0:
            for address in _HOOKED_ADDRESSES:
                if start <= address < stop:
                    data[address - start] = self.read_byte(address)
        return bytes(data)

    def read_byte(self, address: int) -> int:
        if address == _FIFO_R_W_ADDRESS:
            if self.fifo:
                self._last_fifo_byte = self.fifo.pop(0)
            return self._last_fifo_byte  # register 116: an empty FIFO reads the last byte read from it
        if address in _FIFO_COUNT.addresses:  # the count as the chip reports it: FIFO_COUNTH, then L
            count = len(self.fifo).to_bytes(_FIFO_COUNT.length, _FIFO_COUNT.byteorder)  # FIFO_COUNT's encoding
            return count[address - _FIFO_COUNT.address]
        value = self.registers[address]
        if address in _CLEARED_ON_READ:
            self.registers[address] = 0  # INT_STATUS and I2C_MST_STATUS: a read clears them
        return value

    # -- the sample clock ----------------------------------------------------------
    @property
    def samples_made(self) -> int:
        """Samples made since power-up, on every sample clock so far: the next one's noise index."""
        return self._noise_base + (0 if self._last_tick is None else self._last_tick + 1)

    def _stop_clock(self) -> None:
        """The sample clock stops (asleep, reset, a new rate); the next sample starts it again at its time."""
        if self._last_tick is not None:
            self._noise_base += self._last_tick + 1
        self._last_tick = None

    def update(self, now: float) -> None:
        if self.sleeping:
            self._stop_clock()
            return
        if self._last_tick is None:
            self._tick_origin_s = now
            self._tick_period_s = 1.0 / self.sample_rate_hz
            self._last_tick = 0
            self._produce(0, 0, self._fifo_enabled(), self._master_on())  # at the clock's origin: now
            return
        newest = math.floor((now - self._tick_origin_s) / self._tick_period_s + 1e-9)
        if newest <= self._last_tick:
            return
        fifo_on, master_on = self._fifo_enabled(), self._master_on()  # what no cycle of the master changes
        first = max(self._last_tick + 1, newest - (self._fifo_frames_to_fill() if fifo_on else 0))
        if first > self._last_tick + 1 and fifo_on:
            self._overflow()  # more samples came and went than the FIFO holds
        if master_on and first > self._last_tick + 1:
            self._catch_up_master(self._last_tick + 1, first)
        self._produce(first, newest, fifo_on, master_on)
        self._last_tick = newest

    def _fifo_enabled(self) -> bool:
        r = self.registers
        return bool(r[_FIFO_ON_BIT[0]] & _FIFO_ON_BIT[1]) and (
            r[_FIFO_EN_ADDRESS] != 0 or bool(r[_SLV_3_FIFO_BIT[0]] & _SLV_3_FIFO_BIT[1]))

    def _fifo_frames_to_fill(self) -> int:
        """More samples than the FIFO could hold: _MAX_FIFO_FRAMES, or twice as many when all it queues is
        one byte of a slave's EXT_SENS_DATA a sample."""
        r = self.registers
        if fifo_columns(r[_FIFO_EN_ADDRESS]) or len(self.master.fifo_offsets()) > 1:
            return _MAX_FIFO_FRAMES
        return regs.FIFO_DEPTH_BYTES + 1

    def _master_on(self) -> bool:
        return bool(self.registers[_MASTER_BIT[0]] & _MASTER_BIT[1])

    def _catch_up_master(self, first: int, stop: int) -> None:
        """The master's cycles at samples first..stop-1, whose sensor data nobody will see (FIFO off, or
        overflowed); after a long idle only the last ones (a device behind it has overrun anyway)."""
        skipped = max(0, stop - first - _MASTER_CATCH_UP_SAMPLES)
        self.master.skip(skipped)
        self.master.run_cycles(self._tick_list(first + skipped, stop))

    def _tick_times(self, first: int, stop: int) -> np.ndarray:
        """The times of samples first..stop-1 of the current sample clock."""
        return self._tick_origin_s + np.arange(first, stop) * self._tick_period_s

    def _tick_list(self, first: int, stop: int) -> list[float]:
        """:meth:`_tick_times` as Python floats for the master's cycles: the same operations (an exact int-to-float,
        a multiplication, an addition), the same floats, without an array made to be taken apart again."""
        origin, period = self._tick_origin_s, self._tick_period_s
        return [origin + tick * period for tick in range(first, stop)]

    def _produce(self, first: int, newest: int, fifo_on: bool, master_on: bool) -> None:
        """Samples first..newest of the current sample clock: the newest latched into the data registers, every
        one queued in the FIFO if it is enabled (``fifo_on``), the master's cycle run at each if it is on."""
        frames = self._ahead.frames(self, first, newest + 1)
        external = self.master.run_cycles(self._tick_list(first, newest + 1)) if master_on else None
        r = self.registers
        r[_SAMPLE_BYTES] = frames[-1].tobytes()
        r[_INT_STATUS_ADDRESS] |= _RAW_DATA_RDY_MASK
        if fifo_on:
            self._push_fifo(self._fifo_bytes(frames, external))

    def _fifo_bytes(self, frames: np.ndarray, external: list[bytes] | None) -> bytes:
        """What the FIFO takes of ``frames`` (:func:`~drivers.emulated.mpu9250_fifo.fifo_frames`): the slaves'
        bytes from ``external`` (EXT_SENS_DATA after each sample's master cycle), or with the master off from
        the registers as they stand."""
        fifo_en = self.registers[_FIFO_EN_ADDRESS]
        queues_slaves = fifo_en & _QUEUE_SLAVES_0_2 or self.registers[_SLV_3_FIFO_BIT[0]] & _SLV_3_FIFO_BIT[1]
        offsets = self.master.fifo_offsets() if queues_slaves else ()
        if offsets and external is None:  # the same bytes in every frame
            external = [self.master.ext_sens_data()] * len(frames)
        return fifo_frames(frames, fifo_columns(fifo_en), offsets, external)

    def _push_fifo(self, data: bytes) -> None:
        self.fifo += data
        excess = len(self.fifo) - regs.FIFO_DEPTH_BYTES
        if excess > 0:
            if _FIFO_MODE.get(self.registers):
                del self.fifo[regs.FIFO_DEPTH_BYTES:]  # FIFO_MODE = 1: new data is dropped
            else:
                del self.fifo[:excess]  # FIFO_MODE = 0: the oldest bytes are overwritten
            self._overflow()

    def _overflow(self) -> None:
        _FIFO_OFLOW_INT.set(self.registers, 1)

    def _frame_model(self) -> _FrameModel:
        """The error model per frame column as configured; worked out again only when a register it depends
        on changed, or the profile."""
        r = self.registers
        key = r[_SCALES[0]] + r[_SCALES[1]]  # (a new bytearray: the registers' slices, copied)
        models = (self.profile.accel, self.profile.gyro)
        cached = self._frame_cache
        if cached is None or cached[0] != key or cached[1][0] is not models[0] or cached[1][1] is not models[1]:
            generation = 0 if cached is None else cached[3] + 1  # numbers each model worked out (shape_key)
            cached = self._frame_cache = (key, models, self._work_out_frame_model(*models), generation)
        return cached[2]

    # -- the frames made ahead (drivers.emulated.mpu9250_ahead) ---------------------
    def shape_key(self) -> tuple:
        """What shapes the frames on the chip's side: the error model as configured (its generation), the
        sample clock and the world it samples."""
        self._frame_model()
        return self._frame_cache[3], self._noise_base, self._tick_origin_s, self._tick_period_s, self.world

    def truth_key(self, first: int, stop: int):
        """The world's key for samples first..stop-1 (``steady_truth_key``), None from a world that has none."""
        steady, origin, period = getattr(self.world, "steady_truth_key", None), self._tick_origin_s, self._tick_period_s
        return None if steady is None else steady(origin + first * period, origin + (stop - 1) * period)

    def make_frames(self, first: int, stop: int) -> np.ndarray:
        return self._sample_frames(self._tick_times(first, stop), self._noise_base + first)

    def _work_out_frame_model(self, accel, gyro) -> _FrameModel:
        r = self.registers
        accel_lsb_per_g = regs.ACCEL_SENSITIVITY_LSB_PER_G[_ACCEL_FS[_ACCEL_FS_SEL.get(r)]]
        gyro_lsb_per_dps = regs.GYRO_SENSITIVITY_LSB_PER_DPS[_GYRO_FS[_GYRO_FS_SEL.get(r)]]
        accel_shift, gyro_shift = self._offset_counts(accel_lsb_per_g)
        offset, lsb, shift = np.empty(_SAMPLE.width), np.empty(_SAMPLE.width), np.zeros(_SAMPLE.width)
        offset[_ACCEL_COLUMNS], lsb[_ACCEL_COLUMNS] = accel.offset, accel_lsb_per_g
        offset[_GYRO_COLUMNS], lsb[_GYRO_COLUMNS] = gyro.offset, gyro_lsb_per_dps
        offset[_TEMP_COLUMN], lsb[_TEMP_COLUMN] = -regs.TEMPERATURE_OFFSET_C, regs.TEMPERATURE_LSB_PER_C
        for columns, part_shift in ((_ACCEL_COLUMNS, accel_shift), (_GYRO_COLUMNS, gyro_shift)):
            if part_shift is not None:
                shift[columns] = part_shift
        shift += self_test.output_shift(self.profile, r)  # the self-test bits' response, where they are set
        bandwidths_hz = (regs.accel_bandwidth_hz(_A_DLPF_CFG.get(r), _ACCEL_FCHOICE_B.get(r)),
                         regs.gyro_bandwidth_hz(_DLPF_CFG.get(r), _GYRO_FCHOICE_B.get(r)))
        tempcos = tuple(m.offset_tempco if np.any(m.offset_tempco) else None for m in (accel, gyro))
        scale_tempco = getattr(accel, "scale_tempco", None)
        return _FrameModel(accel.gain.T, gyro.gain.T, offset, lsb, shift if shift.any() else None, bandwidths_hz,
                           tempcos, scale_tempco if scale_tempco is not None and np.any(scale_tempco) else None)

    def _sample_frames(self, times: np.ndarray, index: int) -> np.ndarray:
        """Big-endian int16 frames (n, 7): accel x,y,z, temperature, gyro x,y,z; each column
        round(S · (gain · x + offset + drift + noise) + shift), clipped to int16 (the temperature with no gain,
        shift, drift or noise). The columns are worked out together, each with the arithmetic it would have
        alone; ``index`` numbers the first sample since power-up, for the noise."""
        force_g, rate_dps, temp_c = self.world.imu_truth(times)
        model = self._frame_model()
        counts = np.empty((len(times), _SAMPLE.width))  # as floats, in the frame's columns
        # the accel's and the gyro's columns as views, added to in place (``counts[:, columns] += x`` would also
        # assign the view back onto itself, a copy as costly as the sum on a drain's few samples)
        parts = (counts[:, _ACCEL_COLUMNS], counts[:, _GYRO_COLUMNS])
        parts[0][...] = force_g @ model.accel_gain_t
        if model.accel_scale_tempco is not None:  # the sensitivity's drift: gain · (1 + s·ΔT), per axis
            np.multiply(parts[0], 1.0 + (temp_c - TEMPCO_REFERENCE_C)[:, None] * model.accel_scale_tempco,
                        out=parts[0])
        counts[:, _TEMP_COLUMN] = temp_c
        parts[1][...] = rate_dps @ model.gyro_gain_t
        counts += model.offset
        noises = self._noise.streams(self.profile.accel, self.profile.gyro)
        clock = (self._noise_base, self._tick_origin_s, self._tick_period_s)  # sample k's time, for the noise
        for part, noise, bandwidth_hz, tempco in zip(parts, noises, model.bandwidths_hz, model.tempcos, strict=True):
            for error in (noise.samples(index, len(times), clock, bandwidth_hz),
                          None if tempco is None else offset_drift(tempco, temp_c)):
                if error is not None:
                    part += error
        counts *= model.lsb
        if model.shift is not None:
            counts += model.shift
        np.rint(counts, out=counts)
        np.maximum(counts, _INT16.min, out=counts)
        np.minimum(counts, _INT16.max, out=counts)
        return counts.astype(_SAMPLE.dtype)  # whole numbers within int16: exact

    def _offset_counts(self, accel_lsb_per_g: float) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The output shifts (counts, x y z) the offset registers ask for at the configured full scales
        (None for no shift)."""
        r = self.registers
        steps = np.array([word.get(r)[0] >> regs.ACCEL_OFFSET_RESERVED_BITS for word in _ACCEL_OFFSET])
        accel = (steps - np.array(self._accel_trim)) * regs.ACCEL_OFFSET_G_PER_STEP * accel_lsb_per_g
        gyro = (np.array(_GYRO_OFFSET.get(r)) * regs.GYRO_OFFSET_LSB_PER_STEP_AT_FS_SEL_0
                / 2 ** _GYRO_FS_SEL.get(r))
        return (accel if accel.any() else None), (gyro if gyro.any() else None)


class _FrameModel(NamedTuple):
    """The unit's error model at the configured full scales and filters, per frame column where it differs
    by column (accel x, y, z, temperature, gyro x, y, z)."""

    accel_gain_t: np.ndarray  # gain.T: the sensor response, transposed for the (n, 3) truth on the left
    gyro_gain_t: np.ndarray
    offset: np.ndarray  # per column, in the truth's units (g, °C, °/s): the temperature's is −21 °C
    lsb: np.ndarray  # counts per unit
    shift: np.ndarray | None  # counts, from the offset registers; None for no shift
    bandwidths_hz: tuple[float, float]  # the accelerometer's and the gyro's filter bandwidth
    tempcos: tuple  # their offset tempcos (3, 3), c1..c3 per axis, or None for none
    accel_scale_tempco: np.ndarray | None = None  # the accelerometer's sensitivity drift (fraction/°C), or None
