"""An in-process serial link to an emulated byte-level device, with pyserial's read/write surface.

Used by tests (and the in-process emulated station) to run a serial
transport against its emulated far end without a pseudo-terminal. Fault
injection: a fraction of the device's reply bytes can be dropped or
corrupted, reproducibly from a seed (by a
:class:`~drivers.emulated.faults.ReplyGarbler`, as on a pseudo-terminal).
"""

from __future__ import annotations

from drivers.emulated.faults import ReplyGarbler


class EmulatedSerialLink:
    def __init__(self, device, drop_rate: float = 0.0, corrupt_rate: float = 0.0, seed: int = 0):
        self.device = device
        self.garble = ReplyGarbler(drop_rate, corrupt_rate, seed)
        self._out = bytearray()
        self.is_open = True

    def write(self, data: bytes) -> int:
        if not self.is_open:
            raise OSError("the emulated serial link is closed")
        self._out += self.garble(self.device.feed(bytes(data)))
        return len(data)

    @property
    def faults(self) -> int:
        """Reply bytes dropped or corrupted so far."""
        return self.garble.faults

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
