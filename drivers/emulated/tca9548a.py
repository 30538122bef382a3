"""Emulated TCA9548A: a control register that connects downstream channels to the parent bus."""

from __future__ import annotations

from drivers import tca9548a_registers as regs

# bound when the module is imported: a misspelt name fails the import
_NO_CHANNEL = regs.MAP.CONTROL.reset  # the control register after power-up: no channel connected
_CHANNEL_BITS = tuple(regs.channel_bit(n) for n in range(regs.CHANNELS))  # B0..B7, bit n connects channel n


class EmulatedTCA9548A:
    def __init__(self):
        self.control = _NO_CHANNEL
        self.channels: dict[int, dict[int, object]] = {n: {} for n in range(regs.CHANNELS)}

    def attach(self, channel: int, address: int, device) -> None:
        self.channels[channel][address] = device

    def transaction(self, write: bytes, read_length: int, now: float) -> bytes:
        if write:
            self.control = write[-1]  # no register pointer: the last byte written is the one that sticks
        return bytes([self.control]) * read_length

    def downstream(self, address: int):
        """The device at ``address`` on a connected channel, if any (the lowest channel wins a clash)."""
        for n, bit in enumerate(_CHANNEL_BITS):
            if bit.decode(self.control) and address in self.channels[n]:
                return self.channels[n][address]
        return None
