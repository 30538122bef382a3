"""Emulated TCA9548A: a control register that connects downstream channels to the parent bus."""

from __future__ import annotations

from drivers import tca9548a_registers as regs


class EmulatedTCA9548A:
    def __init__(self):
        self.control = regs.MAP.CONTROL.reset  # no channel connected
        self.channels: dict[int, dict[int, object]] = {n: {} for n in range(regs.CHANNELS)}

    def attach(self, channel: int, address: int, device) -> None:
        self.channels[channel][address] = device

    def transaction(self, write: bytes, read_length: int, now: float) -> bytes:
        if write:
            self.control = write[-1]  # no register pointer: the last byte written is the one that sticks
        return bytes([self.control]) * read_length

    def downstream(self, address: int):
        """The device at ``address`` on a connected channel, if any (the lowest channel wins a clash)."""
        for n in range(regs.CHANNELS):
            if regs.channel_bit(n).decode(self.control) and address in self.channels[n]:
                return self.channels[n][address]
        return None
