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
_CONNECTS = tuple(regs.channel_bit(n).encode(1) for n in range(CHANNELS))  # the control value of each channel alone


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
        value = _NO_CHANNEL if channel is None else _connects(channel)
        if value is None:
            value = regs.channel_bit(channel).encode(1)  # (no channel of the chip: raises, saying so)
        if self.selected != value:
            self.write_control(value)

    def channel(self, channel: int) -> MuxChannel:
        return MuxChannel(self, channel)


def _connects(channel) -> int | None:
    """The control value that connects ``channel`` alone; None when it is no channel of the chip (then
    ``regs.channel_bit`` says what is wrong, when the channel is first selected, as ever)."""
    return _CONNECTS[channel] if type(channel) is int and 0 <= channel < CHANNELS else None


class MuxChannel:
    def __init__(self, mux: TCA9548A, channel: int):
        self.mux = mux
        self.number = channel
        self._connects = _connects(channel)

    @property
    def max_read_bytes(self) -> int:
        return max_read_bytes(self.mux.bus)

    def describe(self) -> str:
        return f"mux 0x{self.mux.address:02x} channel {self.number}"

    def transfer(self, address: int, write: bytes, read_length: int = 0) -> bytes:
        """Select the channel (``mux.select``, written out: a face's every transaction comes this way), then
        the transaction on the bus before the multiplexer."""
        mux = self.mux
        connects = self._connects
        if connects is None:
            mux.select(self.number)  # no channel of the chip: select says so
        elif mux.selected != connects:
            mux.write_control(connects)
        return mux.bus.transfer(address, write, read_length)

    def close(self) -> None:
        pass
