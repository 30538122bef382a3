"""TCA9548A I2C multiplexer: one control register, bit n connects downstream channel n.

:class:`MuxChannel` is an :class:`~drivers.i2c.I2CBus` for one downstream
channel: it selects its channel before each transaction (only when another
one is selected), so several TCS34725 at the same address 0x29 each look like
a bus of their own to their driver.
"""

from __future__ import annotations

from drivers import tca9548a_registers as regs
from drivers.i2c import I2CBus, max_read_bytes
from drivers.registers import BYTE_MASK

DEFAULT_ADDRESS = regs.DEFAULT_ADDRESS
CHANNELS = regs.CHANNELS

# the control value used below, bound when the module is imported: a misspelt name fails the import
_NO_CHANNEL = regs.MAP.CONTROL.compose()  # every channel disconnected


class TCA9548A:
    def __init__(self, bus: I2CBus, address: int = DEFAULT_ADDRESS):
        if address not in regs.ADDRESSES:
            raise ValueError(f"a TCA9548A sits at 0x{regs.ADDRESSES[0]:02x}..0x{regs.ADDRESSES[-1]:02x}, "
                             f"not 0x{address:02x}")
        self.bus = bus
        self.address = address
        self.selected: int | None = None  # the control byte last written, None when unknown

    def write_control(self, value: int) -> None:
        """Write the control register: the transaction's one byte (the chip has no register pointer)."""
        self.bus.transfer(self.address, bytes([value & BYTE_MASK]))
        self.selected = value & BYTE_MASK

    def read_control(self) -> int:
        return self.bus.transfer(self.address, b"", 1)[0]

    def select(self, channel: int | None) -> None:
        """Connect one channel (or none with None); skipped when it is already the one connected."""
        value = _NO_CHANNEL if channel is None else regs.channel_bit(channel).encode(1)
        if self.selected != value:
            self.write_control(value)

    def channel(self, channel: int) -> MuxChannel:
        return MuxChannel(self, channel)


class MuxChannel:
    def __init__(self, mux: TCA9548A, channel: int):
        self.mux = mux
        self.number = channel

    @property
    def max_read_bytes(self) -> int:
        return max_read_bytes(self.mux.bus)

    def describe(self) -> str:
        return f"mux 0x{self.mux.address:02x} channel {self.number}"

    def transfer(self, address: int, write: bytes, read_length: int = 0) -> bytes:
        self.mux.select(self.number)
        return self.mux.bus.transfer(address, write, read_length)

    def close(self) -> None:
        pass
