"""TCS34725 register map and chip constants (ams TCS3472 datasheet, DN40).

Every register access starts with a command byte: 0x80 | address, plus 0x20
for auto-increment. Shared by the driver and the emulated chip.
"""

from __future__ import annotations

from drivers.registers import Field, Register, RegisterMap, Words, data_block

ADDRESS = 0x29
COMMAND = 0x80  # the command byte's CMD bit: the byte selects a register
AUTO_INCREMENT = 0x20  # its TYPE field = 01: successive bytes go to successive registers
COMMAND_ADDRESS = Field("ADDR", 0, 5)  # the register the command byte selects
REGISTER_SPACE = COMMAND_ADDRESS.limit + 1  # addresses the command byte can select; the pointer wraps there
ID_TCS34725 = 0x44  # also TCS34721
ID_TCS34727 = 0x4D  # also TCS34723
KNOWN_IDS = {ID_TCS34725: "TCS34725", ID_TCS34727: "TCS34727"}

CYCLE_MS = 2.4  # one integration cycle
POWER_ON_WAIT_S = 0.0024  # PON to AEN
GAINS = (1, 4, 16, 60)  # CONTROL.AGAIN 0..3
RIPPLE_ATIME_ABOVE = 0xC0  # short integrations: usable limit is 75 % of full scale
DATA_START = 0x14  # CDATAL; clear, red, green, blue, 16-bit little-endian each

MAP = RegisterMap(
    "TCS34725",
    (
        Register("ENABLE", 0x00, fields=(Field("AIEN", 4), Field("WEN", 3), Field("AEN", 1), Field("PON", 0))),
        Register("ATIME", 0x01, reset=0xFF, doc="integration time = (256 − ATIME) × 2.4 ms"),
        Register("WTIME", 0x03, reset=0xFF),
        *data_block("", 0x04, ("AILTL", "AILTH", "AIHTL", "AIHTH"), access="rw"),
        Register("PERS", 0x0C),
        Register("CONFIG", 0x0D, fields=(Field("WLONG", 1),)),
        Register("CONTROL", 0x0F, fields=(Field("AGAIN", 0, 2),)),
        Register("ID", 0x12, reset=ID_TCS34725, access="r"),
        Register("STATUS", 0x13, access="r", fields=(Field("AINT", 4), Field("AVALID", 0))),
        *data_block("", DATA_START, ("CDATAL", "CDATAH", "RDATAL", "RDATAH", "GDATAL", "GDATAH",
                                     "BDATAL", "BDATAH")),
    ),
    (Words("RGBC", "CDATAL", 4, byteorder="little", signed=False),),  # clear, red, green, blue
)


def atime_for_cycles(cycles: int) -> int:
    """The ATIME value for ``cycles`` integration cycles of 2.4 ms (1..256)."""
    return 256 - cycles


def integration_ms(atime: int) -> float:
    return (256 - atime) * CYCLE_MS


def full_scale_counts(atime: int) -> int:
    return min(1024 * (256 - atime), 65535)


def usable_limit_counts(atime: int) -> float:
    """Counts at or above which a reading is saturated (75 % of full scale for short integrations)."""
    fs = full_scale_counts(atime)
    return 0.75 * fs if atime > RIPPLE_ATIME_ABOVE else float(fs)


def counts_per_lux(atime: int, gain: int, glass_attenuation: float = 1.0) -> float:
    """DN40: CPL = (ATIME_ms × gain) / (glass attenuation × 310)."""
    return integration_ms(atime) * gain / (glass_attenuation * 310.0)
