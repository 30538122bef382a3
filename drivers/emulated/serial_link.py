"""An in-process serial link to an emulated byte-level device, with pyserial's read/write surface.

Used by tests (and the in-process emulated station) to run a serial
transport against its emulated far end without a pseudo-terminal. Fault
injection: a fraction of the device's reply bytes can be dropped or
corrupted, reproducibly from a seed.
"""

from __future__ import annotations

import random


class EmulatedSerialLink:
    def __init__(self, device, drop_rate: float = 0.0, corrupt_rate: float = 0.0, seed: int = 0):
        self.device = device
        self.drop_rate = drop_rate
        self.corrupt_rate = corrupt_rate
        self._rng = random.Random(seed)
        self._out = bytearray()
        self.is_open = True
        self.faults = 0

    def write(self, data: bytes) -> int:
        if not self.is_open:
            raise OSError("the emulated serial link is closed")
        for byte in self.device.feed(bytes(data)):
            r = self._rng.random()
            if r < self.drop_rate:
                self.faults += 1
                continue
            if r < self.drop_rate + self.corrupt_rate:
                self.faults += 1
                byte ^= 0x5A
            self._out.append(byte)
        return len(data)

    @property
    def in_waiting(self) -> int:
        return len(self._out)

    def read(self, n: int = 1) -> bytes:
        data = bytes(self._out[:n])
        del self._out[:n]
        return data

    def reset_input_buffer(self) -> None:
        self._out.clear()

    def close(self) -> None:
        self.is_open = False
