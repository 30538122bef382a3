"""Register-level emulated AK8963, behind the emulated MPU-9250's I2C bypass.

Measurements are made on the virtual clock (continuous 8 or 100 Hz, or one
after a single-measurement request) from the world's field through the
unit's error model (see ``fixtures/profile.py``): in the accelerometer frame

    m = soft_iron · B_body + hard_iron + tempco · (T_die − 25 °C) + noise,      B_body = A(q) · B_lab

(T_die the world's die temperature: the AK8963 is a die in the MPU-9250's package)

then put on the chip's own axes (HX = m_y, HY = m_x, HZ = −m_z) and divided
by the resolution and the fuse-ROM sensitivity adjustment, so that the
datasheet's correction gives m back. A measurement is held while the host
is part-way through reading the data, until it reads ST2.
"""

from __future__ import annotations

import math
import struct
from typing import Protocol

import numpy as np

from drivers import ak8963_registers as regs
from drivers.emulated import self_test as self_test_model
from drivers.emulated.register_device import ADDRESS_SPACE, RegisterDevice
from drivers.emulated.tempco import offset_drift
from drivers.registers import BYTE_MASK, Field

OVERFLOW_UT = 4912.0
NOISE_BLOCK = 256  # measurements whose noise is drawn at once (2.56 s at 100 Hz)

# -- every register, field and value used below, bound when the module is imported: a misspelt
# name fails the import, not the rare path (a soft reset, a self-test) that uses it -------------
_ST1, _ST2, _CNTL1 = regs.MAP.ST1, regs.MAP.ST2, regs.MAP.CNTL1
_WIA_ADDRESS, _ST1_ADDRESS = regs.MAP.WIA.address, _ST1.address
_ST2_ADDRESS, _CNTL1_ADDRESS = _ST2.address, _CNTL1.address
_ASA = (regs.MAP.ASAX.address, regs.MAP.ASAY.address, regs.MAP.ASAZ.address)  # the fuse ROM's adjustment, x, y, z
_DATA_AREA_LAST = regs.MAP.ASTC.address  # a read past it wraps to WIA (datasheet §7.2: 00H..0CH, then 00H)
_H = regs.MAP.H  # HX, HY, HZ, little-endian int16 on the chip's own axes
_H_ADDRESSES = _H.addresses

_DRDY, _DOR = _ST1.DRDY, _ST1.DOR
_BITM, _HOFL = _ST2.BITM, _ST2.HOFL
_MODE, _OUTPUT_16_BIT = _CNTL1.MODE, _CNTL1.BIT
_MODE_AT, _BIT_AT = _MODE.register_address, _OUTPUT_16_BIT.register_address  # (both CNTL1)
_SRST = regs.MAP.CNTL2.SRST
_SELF = regs.MAP.ASTC.SELF  # the internal magnetic source for the self-test

_ST1_CLEAR = _ST1.compose()  # DRDY and DOR down
_ST1_READY, _ST1_OVERRUN = _ST1.compose(DRDY=1), _ST1.compose(DRDY=1, DOR=1)  # a new measurement; one overrun
_ST2_16_BIT = (_BITM.encode(0), _BITM.encode(1))  # ST2's BITM for 14-bit and 16-bit output
_HOFL_SET = _HOFL.encode(1)
_H_BYTES = slice(_H.addresses.start, _H.addresses.stop)
_H_PACK = struct.Struct(("<" if _H.byteorder == "little" else ">") + ("h" if _H.signed else "H") * _H.count)


def _counts(hx: float, hy: float, hz: float, constants: tuple) -> tuple[tuple[int, int, int], bool]:
    """The chip's counts of a field on its own axes (µT), and whether it overflows (HOFL): divided by the
    resolution and the sensitivity adjustment, rounded half to even as the chip's counts are modelled, then
    clipped to the output's range (written out per axis, no per-sample generators)."""
    scale, limit, (ax, ay, az) = constants
    overflow = abs(hx) > OVERFLOW_UT or abs(hy) > OVERFLOW_UT or abs(hz) > OVERFLOW_UT
    raw = (max(-limit, min(limit, round(hx / scale / ax))), max(-limit, min(limit, round(hy / scale / ay))),
           max(-limit, min(limit, round(hz / scale / az))))
    return raw, overflow


def _block_counts(base: list[float], noise: float, normals: list[list[float]],
                  constants: tuple) -> list[tuple[tuple[int, int, int], bool]] | None:
    """:func:`_counts` of ``base + noise · z`` on the chip's axes for each row z of ``normals``, at once: numpy
    makes the same floats with the same operations (the product, then the sum; the negation; the two
    divisions in that order), rounds half to even as round() does, and the clip of a rounded float is the clip
    of the integer. None when a value is not finite (round() refuses those: the one-by-one path says so)."""
    scale, limit, adjustment = constants
    m = np.array(base) + noise * np.array(normals)
    h = np.stack([m[:, 1], m[:, 0], -m[:, 2]], axis=1)  # the chip's axes
    q = h / scale / np.array(adjustment)
    if not np.isfinite(q).all():
        return None
    raw = np.clip(np.rint(q), -limit, limit).astype(np.int64).tolist()
    overflow = (np.abs(h) > OVERFLOW_UT).any(axis=1).tolist()
    return [(tuple(r), o) for r, o in zip(raw, overflow, strict=True)]


class FieldTruth(Protocol):
    def field_body_uT(self, t: float) -> np.ndarray: ...

    # optional: steady_field_key(t), a key equal wherever field_body_uT gives the same field, None where it may not

    def die_temperature_c(self, t_s: float) -> float: ...  # asked only of a unit whose offset has a tempco


class EmulatedAK8963(RegisterDevice):
    def __init__(self, world: FieldTruth, model, rng: np.random.Generator):
        self.world = world
        self.model = model  # fixtures.profile.MagnetometerProfile
        self.rng = rng
        self._next_at: float | None = None  # when the next measurement completes
        self._reading = False  # the host has read data registers but not yet ST2
        self._held: tuple[tuple[int, ...], int] | None = None  # (H, ST2) measured while the host was reading
        self._constants_cache: tuple | None = None  # (output bits, ASA, their constants): see _constants
        self._base_cache: tuple | None = None  # (model, field, soft_iron · B_body + hard_iron, tempco?)
        self._normals: list[list[float]] = []  # standard normal draws for the next measurements' noise
        self._normals_at = 0
        self._steady: tuple | None = None  # the base of the last measurement worked out one by one (_measured)
        self._counts_block: tuple | None = None  # (normals, base, constants, noise, first row, counts): _measured
        super().__init__(regs.MAP)
        self.registers[_WIA_ADDRESS] = model.wia

    def _mode(self) -> int:
        return (self.registers[_MODE_AT] & _MODE.mask) >> _MODE.shift  # _MODE.get, at every measurement

    def _bits(self) -> int:
        return 16 if self.registers[_BIT_AT] & _OUTPUT_16_BIT.mask else 14

    def write_byte(self, address: int, value: int) -> None:
        super().write_byte(address, value)
        if address == _CNTL1_ADDRESS:
            mode = self._mode()
            now = self._now
            if mode in regs.CONTINUOUS_RATE_HZ:
                self._next_at = now + 1.0 / regs.CONTINUOUS_RATE_HZ[mode]
            elif mode in (regs.MODE_SINGLE, regs.MODE_SELF_TEST):
                self._next_at = now + regs.MEASUREMENT_TIME_S
            else:
                self._next_at = None

    def on_self_clearing(self, field: Field) -> None:
        if field == _SRST:
            self.reset_registers()
            self.registers[_WIA_ADDRESS] = self.model.wia
            self._next_at, self._reading, self._held = None, False, None

    def next_pointer(self, address: int) -> int:
        """The datasheet's auto-increment (§7.2): the data area 00H..0CH and the fuse ROM 10H..12H each wrap
        to their first address."""
        if address == _DATA_AREA_LAST:
            return _WIA_ADDRESS
        if address == _ASA[-1]:
            return _ASA[0]
        return super().next_pointer(address)

    def transaction(self, write: bytes, read_length: int, now: float) -> bytes:
        """A poll (the pointer set, then a read that stays within the data area: one run of §7.2's
        auto-increment) goes straight to that run, as RegisterDevice.transaction's read_block would take it
        (update, the pointer, the run, the pointer after it); anything else goes through it."""
        self._now = now
        if len(write) == 1 and 0 < read_length and write[0] + read_length <= _DATA_AREA_LAST + 1:
            self.update(now)
            start = self.pointer = write[0]
            data = self.read_run(start, read_length)
            self.pointer = self.next_pointer(start + read_length - 1)
            return data
        return super().transaction(write, read_length, now)

    def quiet_state(self) -> tuple[tuple, float]:
        """For the MPU-9250's I2C master (:class:`~drivers.emulated.mpu9250_i2c_master.QuietDevice`): all the
        state that changes (the registers, the pointer, a read under way and the data held meanwhile, the
        next measurement's time; not ``_now``, which every transaction sets before it is used), and when the
        next measurement completes."""
        state = (bytes(self.registers), self.pointer, self._reading, self._held, self._next_at)
        return state, math.inf if self._next_at is None else self._next_at

    def update(self, now: float) -> None:
        self._now = now
        if self._next_at is None or now < self._next_at:  # no measurement due (most transactions): nothing to do
            return
        mode = self._mode()
        while self._next_at is not None and now >= self._next_at:
            self._measure(self._next_at, self_test=mode == regs.MODE_SELF_TEST and bool(_SELF.get(self.registers)))
            if mode in regs.CONTINUOUS_RATE_HZ:
                self._next_at += 1.0 / regs.CONTINUOUS_RATE_HZ[mode]
                if now - self._next_at > 1.0:  # long idle: skip ahead, the data overran anyway
                    self._next_at = now
            else:  # single and self-test measurements fall back to power-down
                self._next_at = None
                _MODE.set(self.registers, regs.MODE_POWER_DOWN)

    def _measure(self, t: float, self_test: bool) -> None:
        bits = self._bits()
        constants = self._constants(bits)
        if self_test:
            hx, hy, hz = self_test_model.magnetometer_field_uT(self.model, self.rng)  # the internal source's field
            raw, overflow = _counts(hx, hy, hz, constants)
        else:
            raw, overflow = self._measured(t, constants)
        st2 = _ST2_16_BIT[bits == 16] | (_HOFL_SET if overflow else 0)
        if self._reading:
            self._held = (raw, st2)
            return
        self._latch(raw, st2)

    def _measured(self, t: float, constants: tuple) -> tuple[tuple[int, int, int], bool]:
        """The counts (and HOFL) of the measurement at ``t``: the one place the true field becomes the chip's
        measurement, m (:meth:`_base`, :meth:`_field_from`) put on the chip's axes (HX = m_y, HY = m_x,
        HZ = −m_z) and counted (:func:`_counts`). While the field, the model and the output stay as they were
        (a unit at rest: every measurement of a recording), they are the counts of the current block of noise
        draws, worked out for the rest of the block at once (:func:`_block_counts`: the same operations on the
        same numbers, in numpy), once the field has been the same at two measurements in a row; else they are
        worked out one by one."""
        cached = self._base(t)
        noise = self.model.noise_uT
        if cached[3] or not noise > 0:  # a drifting offset (a die temperature each time) or no noise: one by one
            mx, my, mz = self._field_from(cached, t)
            return _counts(my, mx, -mz, constants)
        row = self._next_normals_row()
        block = self._counts_block
        current = (block is not None and block[0] is self._normals and block[1] is cached and block[2] is constants
                   and block[3] == noise)
        if not current:
            if self._steady is cached:  # the same field as at the last measurement: the rest of the block at once
                block = self._counts_block = (self._normals, cached, constants, noise, row,
                                              _block_counts(cached[2], noise, self._normals[row:], constants))
                current = True
            self._steady = cached
        if current and block[5] is not None:  # (None: a value that is not finite, left to the one-by-one path)
            return block[5][row - block[4]]
        mx, my, mz = [a + noise * z for a, z in zip(cached[2], self._normals[row], strict=True)]
        return _counts(my, mx, -mz, constants)

    def _base(self, t: float) -> tuple:
        """(model, the field's key, soft_iron · B_body + hard_iron as floats, whether the offset drifts) at ``t``:
        worked out once per field and model (the world's field is the same for every measurement while the unit
        rests; a model is replaced, not changed, as the MPU-9250's are), in numpy as ever."""
        model = self.model
        steady = getattr(self.world, "steady_field_key", None)
        key = None if steady is None else steady(t)  # a world's key for its field at t, when it gives one
        cached = self._base_cache
        if key is not None and cached is not None and cached[0] is model and cached[1] == key:
            return cached  # (the usual case at rest: the field itself neither made nor compared)
        field = self.world.field_body_uT(t)
        if key is None:
            key = field.tobytes()  # (never equal to a world's key: that is a tuple)
        if cached is None or cached[0] is not model or cached[1] != key:
            drifts = offset_drift(model.offset_tempco_uT_per_c, 0.0) is not None  # no tempco: no question asked
            cached = self._base_cache = (model, key, (model.soft_iron @ field + model.hard_iron_uT).tolist(), drifts)
        return cached

    def _field_from(self, cached: tuple, t: float) -> list[float]:
        """m (accelerometer frame, µT) from its :meth:`_base`: the drift and the noise added in plain floats, the
        same operations on the same numbers as the arrays did."""
        model = self.model
        m = cached[2]
        if cached[3]:
            drift = offset_drift(model.offset_tempco_uT_per_c, self.world.die_temperature_c(t)).tolist()
            m = [a + b for a, b in zip(m, drift, strict=True)]
        if model.noise_uT > 0:
            noise, row = model.noise_uT, self._next_normals_row()  # (the row first: it may draw a new block)
            m = [a + noise * z for a, z in zip(m, self._normals[row], strict=True)]
        return m

    def _next_normals_row(self) -> int:
        """The row of ``_normals`` holding the next measurement's three standard normal draws from ``rng``, drawn
        NOISE_BLOCK measurements at a time: the generator makes the same numbers in the same order either way,
        so each measurement's noise (noise_uT times them, as rng.normal(0, noise_uT, 3) makes it) is what
        drawing one at a time gave."""
        if self._normals_at >= len(self._normals):
            self._normals, self._normals_at = self.rng.standard_normal((NOISE_BLOCK, 3)).tolist(), 0
        self._normals_at += 1
        return self._normals_at - 1

    def _constants(self, bits: int) -> tuple[float, int, tuple[float, ...]]:
        """(µT per LSB, the largest count, the fuse ROM's sensitivity adjustment per axis, which the measurement is
        divided by) at ``bits`` output, worked out once per output width and ASA (a measurement every 10 ms uses
        them). The ASA is compared as the model holds it: a tuple equal to the last one's is the same ASA (any
        other sequence is worked out again each time)."""
        asa = self.model.asa
        cached = self._constants_cache
        if cached is None or cached[0] != bits or cached[1] != asa:
            key = tuple(asa)
            cached = self._constants_cache = (bits, key, (regs.UT_PER_LSB[bits], regs.MAX_COUNTS[bits],
                                                          tuple(regs.adjustment(a) for a in key)))
        return cached[2]

    def _latch(self, raw: tuple[int, ...], st2: int) -> None:
        drdy = self.registers[_ST1_ADDRESS] & _DRDY.mask
        self.registers[_H_BYTES] = _H_PACK.pack(*raw)  # the map's HX, HY, HZ words (raw is within their range)
        self.registers[_ST2_ADDRESS] = st2
        self.registers[_ST1_ADDRESS] = _ST1_OVERRUN if drdy else _ST1_READY

    def read_byte(self, address: int) -> int:
        if address in _ASA:  # only in fuse-ROM mode
            return self._fuse_rom()[_ASA.index(address)]
        value = self.registers[address]
        if address in _H_ADDRESSES:
            self._data_read()
        elif address == _ST2_ADDRESS:
            self._st2_read()
        return value

    def run_length(self, address: int, most: int) -> int:
        """The runs of §7.2's auto-increment: to ASTC in the data area, to ASAZ from there on, then to 0xFF."""
        if address <= _DATA_AREA_LAST:
            return min(most, _DATA_AREA_LAST + 1 - address)
        if address <= _ASA[-1]:
            return min(most, _ASA[-1] + 1 - address)
        return min(most, ADDRESS_SPACE - address)

    def read_run(self, start: int, count: int) -> bytes:
        """A burst as one slice, with the bytes and side effects of reading it byte by byte: the run's
        addresses rise, so each byte is read before any effect of a later one (a data register's clears ST1,
        which lies before them; ST2's latch of held data changes only registers at or before ST2)."""
        stop = start + count
        data = self.registers[start:stop]
        if start <= _ASA[-1] and stop > _ASA[0]:
            for address, value in zip(_ASA, self._fuse_rom(), strict=True):
                if start <= address < stop:
                    data[address - start] = value & BYTE_MASK
        if start < _H_ADDRESSES.stop and stop > _H_ADDRESSES.start:
            self._data_read()
        if start <= _ST2_ADDRESS < stop:
            self._st2_read()
        return bytes(data)

    def _fuse_rom(self) -> tuple[int, int, int]:
        """What ASAX..ASAZ read: the fuse ROM in fuse-ROM mode, else 0."""
        return tuple(self.model.asa) if self._mode() == regs.MODE_FUSE_ROM else (0, 0, 0)

    def _data_read(self) -> None:
        """Reading any data register clears DRDY and DOR; the data stays held until ST2 is read."""
        self._reading = True
        self.registers[_ST1_ADDRESS] = _ST1_CLEAR

    def _st2_read(self) -> None:
        """Reading ST2 ends the read: DRDY and DOR cleared, a measurement held meanwhile latched."""
        self._reading = False
        self.registers[_ST1_ADDRESS] = _ST1_CLEAR
        if self._held is not None:
            held, self._held = self._held, None
            self._latch(*held)


class BypassGate:
    """Connects the AK8963 to the host bus when the MPU-9250's bypass is on (BYPASS_EN, I2C master off)."""

    def __init__(self, mpu, ak: EmulatedAK8963, address: int = regs.ADDRESS):
        self.mpu, self.ak, self.address = mpu, ak, address

    def downstream(self, address: int):
        return self.ak if address == self.address and self.mpu.bypass_enabled else None
