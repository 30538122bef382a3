"""Fault injection on the emulated I2C bus: NACKs at random, a unit that stops answering.

Wraps an :class:`~drivers.emulated.bus.EmulatedI2CBus` and is one itself, so
it can stand wherever the emulated bus stands (behind a Bus Pirate, a CAN
bridge node, or in-process).
"""

from __future__ import annotations

import random

from drivers.i2c import I2CNack


class FaultyBus:
    def __init__(self, bus, nack_rate: float = 0.0, stop_after_s: float | None = None, seed: int = 0):
        self.bus = bus
        self.nack_rate = nack_rate
        self.stop_at: float | None = None if stop_after_s is None else bus.clock.now() + stop_after_s
        self._rng = random.Random(seed)
        self.injected = 0

    @property
    def clock(self):
        return self.bus.clock

    @property
    def max_read_bytes(self) -> int:
        return self.bus.max_read_bytes

    def stop_answering(self) -> None:
        self.stop_at = self.bus.clock.now()

    def _silent(self) -> bool:
        return self.stop_at is not None and self.bus.clock.now() >= self.stop_at

    def find(self, address: int):
        return None if self._silent() else self.bus.find(address)

    def transfer(self, address: int, write: bytes, read_length: int = 0) -> bytes:
        if self._silent():
            raise I2CNack(f"no device acknowledged address 0x{address:02x} (the emulated unit stopped answering)",
                          address)
        if self.nack_rate and self._rng.random() < self.nack_rate:
            self.injected += 1
            raise I2CNack(f"device 0x{address:02x} did not acknowledge (injected fault)", address)
        return self.bus.transfer(address, write, read_length)

    def close(self) -> None:
        self.bus.close()
