"""TCA9548A I2C multiplexer register map and constants (TI SCPS207).

The chip has one register and no register pointer: the byte a write carries
is the new control register and a read returns it. Bit n (B0..B7) connects
downstream channel n. Shared by :mod:`drivers.tca9548a` and its emulated twin.
"""

from __future__ import annotations

from drivers.registers import Field, Register, RegisterMap

DEFAULT_ADDRESS = 0x70
ADDRESSES = range(0x70, 0x78)  # A2..A1..A0 pick one of 0x70..0x77
CHANNELS = 8

MAP = RegisterMap(
    "TCA9548A",
    (
        Register("CONTROL", 0x00, fields=tuple(Field(f"B{n}", n) for n in range(CHANNELS)),
                 doc="no pointer: the only register, written and read as the transaction's single byte"),
    ),
)


def channel_bit(channel: int) -> Field:
    """The control register's bit that connects ``channel`` (0..7)."""
    if not 0 <= channel < CHANNELS:
        raise ValueError(f"TCA9548A channels are 0..{CHANNELS - 1}, not {channel}")
    return MAP.CONTROL.fields[channel]
