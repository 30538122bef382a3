"""Register-level emulated TCS34725 on one face of the unit.

Integration cycles run on the virtual clock: after AEN is set, the first
result is latched 2.4 ms plus one integration time later and AVALID rises;
further cycles follow back to back (plus the wait time when WEN is set).
Clearing AEN clears AVALID, so a driver that restarts the cycle gets a
reading whose whole integration window lies after the restart.

Counts follow the mean illuminance E (lux) on the face over the integration
window, through the DN40 relation for the lamps' nominal spectrum:

    counts = responsivity · E · CPL(ATIME, gain) · fraction_channel / G″_per_clear + dark_counts + noise

clipped to 0..full scale, where CPL = ATIME_ms · gain / 310 and the nominal
spectrum (clear 1, red 0.36, green 0.34, blue 0.26) makes DN40's lux equal E
for a nominal sensor. ``dark_counts`` is a fixed offset per reading and
``noise_counts`` the standard deviation of one reading, on every channel.

The command byte is decoded as the datasheet's "Command Register" and "I²C
Protocol" sections say, read the way the parts in the field answer: within one
transaction the pointer steps over successive data bytes after TYPE 01 (0xA0,
auto-increment) and after TYPE 00 (0x80, "repeated byte") alike, and the
difference is where a later transaction without a command byte starts: at the
register the TYPE 00 command named ("repeatedly read the same register with
each data access"), or where the TYPE 01 block left off. Real TCS34725s answer
a 0x80 block read with successive registers, and drivers written against them
rely on it (Adafruit's CircuitPython driver reads C, R, G, B in one 0x80 burst
since 3.3.29; Adafruit_TCS34725 issue #29 reads them so on an Arduino;
HARDWARE.md: "the emulator should auto-increment either way"). TYPE 11 is a
special function (0xE6 clears the clear-channel interrupt) that leaves the
pointer where it was, TYPE 10 is reserved and selects nothing, and a first byte
without the CMD bit is data. Reading a channel's low byte stores its high byte
in a shadow register, which the next read of the high byte returns (datasheet,
"RGBC Channel Data Registers"), so a word read in two transactions is still one
integration's.

Interrupts ("Interrupt Threshold Registers", "Persistence Register", "Status
Register"): after every RGBC cycle the clear count is compared with AILT and
AIHT; below AILT or above AIHT for APERS's number of consecutive cycles (APERS
0: every cycle) sets STATUS.AINT, which stays set until the 0xE6 command.
AINT is always kept; ENABLE.AIEN only lets it drive the active-low INT pin
(``interrupt_asserted``): "While the interrupt function is always enabled and its status is available in
the status register (0x13), the output of the interrupt state can be enabled using the RGBC interrupt enable
(AIEN) field in the enable register (0x00)" (datasheet, "Interrupts").
"""

from __future__ import annotations

import struct
from typing import Protocol

import numpy as np

from drivers import tcs34725_registers as regs
from drivers.emulated.register_device import RegisterDevice

# -- every register, field and value used below, bound when the module is imported: a misspelt
# name fails the import, not the rare path (a wait time, an integration stopped) that uses it ---
_ENABLE = regs.MAP.ENABLE
_ID_ADDRESS, _ENABLE_ADDRESS = regs.MAP.ID.address, _ENABLE.address
_ATIME_ADDRESS, _WTIME_ADDRESS = regs.MAP.ATIME.address, regs.MAP.WTIME.address
_RGBC = regs.MAP.RGBC  # clear, red, green, blue, little-endian uint16 from CDATAL

_PON, _AEN, _WEN, _AIEN = _ENABLE.PON, _ENABLE.AEN, _ENABLE.WEN, _ENABLE.AIEN
_WLONG, _AGAIN, _AVALID = regs.MAP.CONFIG.WLONG, regs.MAP.CONTROL.AGAIN, regs.MAP.STATUS.AVALID
_AINT, _APERS = regs.MAP.STATUS.AINT, regs.MAP.PERS.APERS
_STATUS_ADDRESS = regs.MAP.STATUS.address
_AILT, _AIHT = regs.MAP.AILT, regs.MAP.AIHT  # clear-channel thresholds, little-endian uint16
_HIGH_OF_LOW = {low: low + 1 for low in regs.DATA_LOW_BYTES}  # a channel's low byte -> its high byte


def _layout(words) -> struct.Struct:
    """The struct of a map's words as the register file holds them (every bit valid: a twin packs its own counts,
    within range, and reads its thresholds back as Words.get would)."""
    if words.valid_bits != 16:
        raise ImportError(f"{words.name} is not a run of whole 16-bit words")
    return struct.Struct(("<" if words.byteorder == "little" else ">") + ("h" if words.signed else "H") * words.count)


# the per-cycle registers as slices and structs, bound at import (Words.get/set work them out at each call)
_RGBC_BYTES = slice(_RGBC.addresses.start, _RGBC.addresses.start + _RGBC.length)
_RGBC_PACK = _layout(_RGBC)
_AILT_AT, _AILT_UNPACK = _AILT.addresses.start, _layout(_AILT).unpack_from
_AIHT_AT, _AIHT_UNPACK = _AIHT.addresses.start, _layout(_AIHT).unpack_from
NOISE_BLOCK = 256  # RGBC cycles whose noise is drawn at once
MAX_CYCLES_EVALUATED = 4096  # a longer gap between transactions judges the interrupt on its last 4096 cycles

SPECTRUM_FRACTIONS = np.array([1.0, 0.36, 0.34, 0.26])  # clear, red, green, blue
_FRACTIONS = tuple(SPECTRUM_FRACTIONS.tolist())  # the same, as floats for one reading's four channels
G2_PER_CLEAR = 0.136 * 0.36 + 0.34 - 0.444 * 0.26  # DN40's G″ for one clear count of this spectrum


class FaceLight(Protocol):
    def face_illuminance_lux(self, normal_body: np.ndarray, t0: float, t1: float) -> float: ...


class EmulatedTCS34725(RegisterDevice):
    def __init__(self, light: FaceLight, normal_body, responsivity: float = 1.0, dark_counts: float = 0.0,
                 noise_counts: float = 0.0, rng: np.random.Generator | None = None, chip_id: int = regs.ID_TCS34725):
        self.light = light
        self.normal_body = np.asarray(normal_body, dtype=float) / np.linalg.norm(normal_body)
        self.responsivity = responsivity
        self.dark_counts = dark_counts
        self.noise_counts = noise_counts
        self.rng = rng or np.random.default_rng()
        self.chip_id = chip_id
        self._cycle_start: float | None = None  # when the current run of cycles began (AEN set)
        self._cycles_done = 0
        self._out_of_range = 0  # consecutive RGBC cycles with the clear count outside AILT..AIHT
        self._repeat_from: int | None = None  # after a TYPE 00 command: where a command-less access starts
        self._shadow: dict[int, int] = {}  # a channel's high byte, latched when its low byte was read
        self._normals: list[list[float]] = []  # standard normal draws for the next cycles' noise
        self._normals_at = 0
        super().__init__(regs.MAP)
        self.registers[_ID_ADDRESS] = chip_id

    @property
    def interrupt_asserted(self) -> bool:
        """The INT pin (open drain, active low) pulled low: STATUS.AINT with ENABLE.AIEN.

        As of the chip's last :meth:`update` (every bus transaction brings it up to the bus's time;
        call ``update(now)`` to look at the pin between transactions).
        """
        return bool(_AINT.get(self.registers) and _AIEN.get(self.registers))

    def transaction(self, write: bytes, read_length: int, now: float) -> bytes:
        self.update(now)
        data = write
        if write and write[0] & regs.COMMAND:
            data = write[1:] if self._command(write[0]) else b""
        elif self._repeat_from is not None:
            self.pointer = self._repeat_from  # repeated byte: each access starts at the commanded register
        for value in data:  # no CMD bit: the bytes go to the address of the last command (datasheet "I²C Protocol")
            self.write_byte(self.pointer, value, now)
            self.pointer = (self.pointer + 1) % regs.REGISTER_SPACE
        return self._read(read_length)

    def _command(self, command: int) -> bool:
        """Act on a command byte; whether the data bytes after it are written (a register was named)."""
        kind, field = regs.COMMAND_TYPE.decode(command), regs.COMMAND_ADDRESS.decode(command)
        if kind == regs.TYPE_SPECIAL_FUNCTION:
            if field == regs.SF_CLEAR_CHANNEL_INTERRUPT_CLEAR:
                _AINT.set(self.registers, 0)  # "clears any pending interrupt and is self-clearing"
            return False  # the pointer stays: a special function is not a register address
        if kind == regs.TYPE_RESERVED:
            return False  # "Reserved — Do not use": nothing is selected
        self.pointer = field  # TYPE 00 and 01 alike step on from here within the transaction (module text)
        self._repeat_from = field if kind == regs.TYPE_REPEATED_BYTE else None
        return True

    def _read(self, length: int) -> bytes:
        """``length`` reads of one register each from the pointer on (:meth:`_read_register`), as one slice when
        they do not wrap and the first is not a high byte read before (a shadow to return): then within the run
        every high byte whose low byte is in it is read right after it (its shadow is the register, and is used
        up), a low byte whose high byte lies past the end leaves its shadow, and nothing else has an effect."""
        start = self.pointer
        stop = start + length
        shadow = self._shadow
        if stop <= regs.REGISTER_SPACE and start not in shadow:
            registers = self.registers
            for low in regs.DATA_LOW_BYTES:
                if start <= low < stop:
                    if low + 1 < stop:
                        shadow.pop(low + 1, None)
                    else:
                        shadow[low + 1] = registers[low + 1]
            self.pointer = stop % regs.REGISTER_SPACE
            return bytes(registers[start:stop])
        return self._read_byte_by_byte(length)

    def _read_byte_by_byte(self, length: int) -> bytes:
        out = bytearray()
        for _ in range(length):
            out.append(self._read_register(self.pointer))
            self.pointer = (self.pointer + 1) % regs.REGISTER_SPACE
        return bytes(out)

    def _read_register(self, address: int) -> int:
        if address in _HIGH_OF_LOW:
            self._shadow[_HIGH_OF_LOW[address]] = self.registers[_HIGH_OF_LOW[address]]
        elif address in self._shadow:
            return self._shadow.pop(address)
        return self.registers[address]

    def _running(self, enable_value: int) -> bool:
        return bool(_PON.decode(enable_value) and _AEN.decode(enable_value))

    def write_byte(self, address: int, value: int, now: float = 0.0) -> None:
        was_running = self._running(self.registers[_ENABLE_ADDRESS])
        super().write_byte(address, value)
        if address == _ENABLE_ADDRESS:
            running = self._running(value)
            if running and not was_running:
                self._cycle_start, self._cycles_done, self._out_of_range = now, 0, 0
            elif not running:
                self._cycle_start = None
                _AVALID.set(self.registers, 0)  # AVALID cleared with AEN

    def _wait_s(self) -> float:
        if not _WEN.get(self.registers):
            return 0.0
        long = _WLONG.get(self.registers)
        return (256 - self.registers[_WTIME_ADDRESS]) * regs.CYCLE_MS / 1000.0 * (12 if long else 1)

    def update(self, now: float) -> None:
        if self._cycle_start is None:
            return
        atime = self.registers[_ATIME_ADDRESS]
        integration_s = regs.integration_ms(atime) / 1000.0
        first_end = self._cycle_start + regs.POWER_ON_WAIT_S + integration_s
        if now < first_end:
            return
        period = integration_s + self._wait_s()
        done = 1 + int((now - first_end) // period)
        if done == self._cycles_done:
            return
        # Every cycle since the last transaction counts towards the interrupt's persistence; with APERS 0
        # any one cycle sets AINT, so only the last (the one the data registers hold) is worked out then.
        first = done
        if _APERS.get(self.registers):
            first = max(self._cycles_done + 1, done - MAX_CYCLES_EVALUATED + 1)
        for cycle in range(first, done + 1):
            end = first_end + (cycle - 1) * period
            self._latch(end - integration_s, end, atime)
        self._cycles_done = done

    def _latch(self, t0: float, t1: float, atime: int) -> None:
        gain = regs.GAINS[_AGAIN.get(self.registers)]
        lux = self.light.face_illuminance_lux(self.normal_body, t0, t1)
        signal = self.responsivity * lux * regs.counts_per_lux(atime, gain) / G2_PER_CLEAR
        counts = [signal * fraction + self.dark_counts for fraction in _FRACTIONS]
        if self.noise_counts > 0:
            noise = self.noise_counts
            counts = [c + noise * z for c, z in zip(counts, self._standard_normals(), strict=True)]
        # four channels in plain floats (numpy's per-call cost is most of it on four values): rounded half to
        # even as numpy's round is, then clipped to the integration's full scale
        full_scale = regs.full_scale_counts(atime)
        counts = [min(max(round(c), 0), full_scale) for c in counts]
        self.registers[_RGBC_BYTES] = _RGBC_PACK.pack(*counts)  # the map's words (counts within 0..full scale)
        self.registers[_STATUS_ADDRESS] |= _AVALID.mask  # AVALID set, STATUS's other bits as they were
        self._judge_interrupt(counts[0])

    def _standard_normals(self) -> list[float]:
        """The next cycle's four standard normal draws from ``rng``, drawn NOISE_BLOCK cycles at a time: the
        generator makes the same numbers in the same order either way, so each cycle's noise (noise_counts
        times them, as rng.normal(0, noise_counts, 4) makes it) is what drawing one cycle at a time gave."""
        if self._normals_at >= len(self._normals):
            self._normals, self._normals_at = self.rng.standard_normal((NOISE_BLOCK, 4)).tolist(), 0
        self._normals_at += 1
        return self._normals[self._normals_at - 1]

    def _judge_interrupt(self, clear: int) -> None:
        """Datasheet "Interrupt Threshold Registers" and "Persistence Register", after one RGBC cycle."""
        (low,), (high,) = _AILT_UNPACK(self.registers, _AILT_AT), _AIHT_UNPACK(self.registers, _AIHT_AT)
        self._out_of_range = self._out_of_range + 1 if (clear < low or clear > high) else 0
        if self._out_of_range >= regs.PERSISTENCE_CYCLES[_APERS.get(self.registers)]:  # APERS 0: every cycle
            _AINT.set(self.registers, 1)
