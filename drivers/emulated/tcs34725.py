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
"""

from __future__ import annotations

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

_PON, _AEN, _WEN = _ENABLE.PON, _ENABLE.AEN, _ENABLE.WEN
_WLONG, _AGAIN, _AVALID = regs.MAP.CONFIG.WLONG, regs.MAP.CONTROL.AGAIN, regs.MAP.STATUS.AVALID

SPECTRUM_FRACTIONS = np.array([1.0, 0.36, 0.34, 0.26])  # clear, red, green, blue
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
        super().__init__(regs.MAP)
        self.registers[_ID_ADDRESS] = chip_id

    def transaction(self, write: bytes, read_length: int, now: float) -> bytes:
        self.update(now)
        space = regs.REGISTER_SPACE
        if write:
            command = write[0]
            if command & regs.COMMAND:
                self.pointer = regs.COMMAND_ADDRESS.decode(command)
            for value in write[1:]:
                self.write_byte(self.pointer, value, now)
                self.pointer = (self.pointer + 1) % space
        out = bytes(self.registers[(self.pointer + i) % space] for i in range(read_length))
        self.pointer = (self.pointer + read_length) % space  # auto-increment whether or not it was asked for
        return out

    def _running(self, enable_value: int) -> bool:
        return bool(_PON.decode(enable_value) and _AEN.decode(enable_value))

    def write_byte(self, address: int, value: int, now: float = 0.0) -> None:
        was_running = self._running(self.registers[_ENABLE_ADDRESS])
        super().write_byte(address, value)
        if address == _ENABLE_ADDRESS:
            running = self._running(value)
            if running and not was_running:
                self._cycle_start, self._cycles_done = now, 0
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
        end = first_end + (done - 1) * period
        self._latch(end - integration_s, end, atime)
        self._cycles_done = done

    def _latch(self, t0: float, t1: float, atime: int) -> None:
        gain = regs.GAINS[_AGAIN.get(self.registers)]
        lux = self.light.face_illuminance_lux(self.normal_body, t0, t1)
        signal = self.responsivity * lux * regs.counts_per_lux(atime, gain) / G2_PER_CLEAR
        counts = signal * SPECTRUM_FRACTIONS + self.dark_counts
        if self.noise_counts > 0:
            counts = counts + self.rng.normal(0.0, self.noise_counts, 4)
        counts = np.clip(np.round(counts), 0, regs.full_scale_counts(atime)).astype(int)
        _RGBC.set(self.registers, counts)
        _AVALID.set(self.registers, 1)
