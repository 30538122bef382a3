"""The emulated TCS34725 driven with raw bytes, each test from a sentence of the ams TCS3472 datasheet.

Sections cited are those of the TCS3472 datasheet (ams, v1-02, 2016-Feb-08): "I²C Protocol",
"Command Register", "Enable Register", "RGBC Interrupt Threshold Registers", "Persistence
Register", "Status Register" and "RGBC Channel Data Registers". The light is a stand-in whose
illuminance the test sets, so the counts are known: clear = lux · CPL / G″-per-clear.
"""

import pytest

from bench.run.clock import VirtualClock
from drivers import tcs34725_registers as regs
from drivers.emulated.bus import EmulatedI2CBus
from drivers.emulated.tcs34725 import G2_PER_CLEAR, EmulatedTCS34725

ATIME_64_CYCLES = 0xC0  # 153.6 ms, full scale 65535
INTEGRATION_S = regs.integration_ms(ATIME_64_CYCLES) / 1000.0
CLEAR_PER_LUX = regs.counts_per_lux(ATIME_64_CYCLES, 1) / G2_PER_CLEAR  # gain 1, nominal spectrum
ADDRESS = regs.ADDRESS


class ScheduledLight:
    """Illuminance on the face as a step function of time: [(from_s, lux), ...], judged at a window's end."""

    def __init__(self, lux: float):
        self.steps = [(float("-inf"), lux)]

    def set(self, lux: float, at: float) -> None:
        self.steps.append((at, lux))

    def face_illuminance_lux(self, normal_body, t0: float, t1: float) -> float:
        return [lux for start, lux in self.steps if start <= t1][-1]


def bench(lux: float = 1000.0):
    clock = VirtualClock(0.0)
    light = ScheduledLight(lux)
    chip = EmulatedTCS34725(light, [0, 0, 1])
    bus = EmulatedI2CBus(clock)
    bus.attach(ADDRESS, chip)
    return clock, light, chip, bus


def write(bus, *data: int) -> None:
    bus.transfer(ADDRESS, bytes(data))


def read(bus, command: int | None, length: int) -> bytes:
    return bus.transfer(ADDRESS, b"" if command is None else bytes([command]), length)


def start_integrating(clock, bus, enable: int = 0x03) -> float:
    """ATIME 64 cycles, gain 1, PON+AEN (plus what ``enable`` adds); the end of the first cycle (clock time)."""
    write(bus, 0x80 | 0x01, ATIME_64_CYCLES)
    write(bus, 0x80 | 0x0F, 0x00)
    write(bus, 0x80 | 0x00, enable)
    return clock.now() + regs.POWER_ON_WAIT_S + INTEGRATION_S


def status(bus) -> int:
    return read(bus, 0x80 | 0x13, 1)[0]


# -- Command Register: the TYPE field ------------------------------------------------------------
def test_a_repeated_byte_command_steps_through_the_registers_as_the_parts_in_the_field_do():
    # The datasheet's "Byte protocol will repeatedly read the same register with each data access" is not
    # what TCS34725s answer: drivers read blocks after 0x80 (Adafruit_TCS34725 issue #29, Adafruit's
    # CircuitPython driver 3.3.29) and HARDWARE.md has the emulator auto-increment either way.
    clock, light, chip, bus = bench()
    write(bus, 0x80 | 0x04, 0x11, 0x22)  # TYPE 00: AILTL, then AILTH
    assert read(bus, 0x80 | 0x04, 3) == bytes([0x11, 0x22, 0x00])
    assert read(bus, 0x80 | 0x00, 4) == bytes([0x00, 0xFF, 0x00, 0xFF])  # ENABLE, ATIME, (0x02), WTIME


def test_auto_increment_protocol_reads_and_writes_successive_registers():
    # "Block protocol will provide auto-increment function to read successive bytes."
    clock, light, chip, bus = bench()
    write(bus, 0xA0 | 0x04, 0x11, 0x22, 0x33, 0x44)
    assert read(bus, 0xA0 | 0x04, 4) == bytes([0x11, 0x22, 0x33, 0x44])
    assert chip.registers[0x04:0x08] == bytes([0x11, 0x22, 0x33, 0x44])
    assert read(bus, 0xA0 | 0x00, 4) == bytes([0x00, 0xFF, 0x00, 0xFF])  # ENABLE, ATIME, (0x02), WTIME


def test_a_read_without_a_command_continues_where_the_last_command_left_the_pointer():
    # "If a read command is issued, the register address from the previous command will be used."
    clock, light, chip, bus = bench()
    assert read(bus, 0xA0 | 0x12, 1) == bytes([regs.ID_TCS34725])
    assert read(bus, None, 1) == bytes([0x00])  # auto-increment moved on to STATUS (0x13)
    assert read(bus, 0x80 | 0x12, 1) == bytes([regs.ID_TCS34725])
    assert read(bus, None, 2) == bytes([regs.ID_TCS34725, 0x00])  # repeated byte: each access from ID on


def test_bytes_without_the_cmd_bit_are_written_at_the_last_commanded_address():
    # "if the MSB of the command is not set, the device will write a series of bytes at the address
    # stored in the last valid command with a register address."
    clock, light, chip, bus = bench()
    write(bus, 0x80 | 0x01, 0xF6)  # ATIME
    write(bus, 0x40)  # no CMD bit: data, not a command selecting register 0x00
    assert chip.registers[0x01] == 0x40 and chip.registers[0x00] == 0x00
    write(bus, 0xA0 | 0x04, 0x01)
    write(bus, 0x02, 0x03)  # auto-increment still in force: AILTH, AIHTL
    assert chip.registers[0x04:0x07] == bytes([0x01, 0x02, 0x03])


def test_the_special_function_is_no_register_pointer():
    # TYPE 11: "this field either specifies a special function command or selects the specific
    # control-status-data register" — 0xE6 clears the interrupt and selects nothing.
    clock, light, chip, bus = bench()
    assert read(bus, 0x80 | 0x12, 1) == bytes([regs.ID_TCS34725])
    write(bus, regs.CLEAR_INTERRUPT_COMMAND)
    assert regs.CLEAR_INTERRUPT_COMMAND == 0xE6
    assert read(bus, None, 1) == bytes([regs.ID_TCS34725])  # not AILTH's 0x00 (register 0x06)
    write(bus, 0xE6, 0x55)  # a byte after a special function lands nowhere
    assert chip.registers[0x06] == 0x00 and chip.registers[0x12] == regs.ID_TCS34725


# -- RGBC Channel Data Registers ------------------------------------------------------------------
def test_a_data_low_byte_read_latches_its_high_byte_whatever_the_command_type():
    # "when the lower byte register is read, the upper eight bits are stored into a shadow register,
    # which is read by a subsequent read to the upper byte": 0x80|CDATAL, two bytes, is the clear word.
    clock, light, chip, bus = bench(lux=1000.0)
    first_end = start_integrating(clock, bus)
    clock.advance(first_end - clock.now())
    clear = round(1000.0 * CLEAR_PER_LUX)
    assert clear > 0xFF  # the high byte matters
    assert int.from_bytes(read(bus, 0x80 | 0x14, 2), "little") == clear
    c, r, g, b = regs.MAP.RGBC.decode(read(bus, 0xA0 | 0x14, 8))
    assert (c, r, g, b) == (clear, round(1000.0 * CLEAR_PER_LUX * 0.36), round(1000.0 * CLEAR_PER_LUX * 0.34),
                            round(1000.0 * CLEAR_PER_LUX * 0.26))
    # 0x80|CDATAL and eight bytes, as Adafruit's color_raw reads them: the four channels, as after 0xA0.
    assert regs.MAP.RGBC.decode(read(bus, 0x80 | 0x14, 8)) == (c, r, g, b)


def test_the_high_byte_read_later_is_the_one_latched_with_the_low_byte():
    # "The upper register will read the correct value even if additional ADC integration cycles end
    # between the reading of the lower and upper registers."
    clock, light, chip, bus = bench(lux=1000.0)
    first_end = start_integrating(clock, bus)
    clock.advance(first_end - clock.now())
    low = read(bus, 0xA0 | 0x14, 1)[0]
    light.set(5000.0, clock.now())
    clock.advance(INTEGRATION_S)  # a new cycle with five times the light ends
    high = read(bus, 0xA0 | 0x15, 1)[0]
    assert low | high << 8 == round(1000.0 * CLEAR_PER_LUX)
    assert regs.MAP.RGBC.decode(read(bus, 0xA0 | 0x14, 8))[0] == round(5000.0 * CLEAR_PER_LUX)


# -- Persistence Register, Status Register, Enable Register: the interrupt -----------------------------
def test_apers_zero_sets_aint_on_every_cycle_and_only_aien_drives_the_pin():
    # APERS 0000: "Every RGBC cycle generates an interrupt"; the datasheet's "Interrupts" section: "While the
    # interrupt function is always enabled and its status is available in the status register (0x13), the
    # output of the interrupt state can be enabled using the RGBC interrupt enable (AIEN) field in the enable
    # register (0x00)": AINT is kept in STATUS whatever AIEN says, and AIEN lets it out on the INT pin.
    clock, light, chip, bus = bench()
    first_end = start_integrating(clock, bus)
    assert status(bus) == 0x00
    clock.advance(first_end - clock.now())
    assert status(bus) == 0x11  # AINT (bit 4) and AVALID (bit 0)
    assert not chip.interrupt_asserted
    write(bus, 0x80 | 0x00, 0x13)  # AIEN with PON and AEN
    assert chip.interrupt_asserted


def test_the_clear_channel_interrupt_clear_command_clears_aint_until_the_next_cycle():
    # "The Clear channel interrupt clear special function clears any pending interrupt and is self-clearing."
    clock, light, chip, bus = bench()
    first_end = start_integrating(clock, bus, enable=0x13)
    clock.advance(first_end - clock.now())
    assert status(bus) & 0x10 and chip.interrupt_asserted
    assert status(bus) & 0x10  # reading STATUS does not clear it
    write(bus, 0xE6)
    assert status(bus) == 0x01 and not chip.interrupt_asserted
    clock.advance(INTEGRATION_S)
    assert status(bus) == 0x11 and chip.interrupt_asserted  # APERS 0: the next cycle sets it again


def set_thresholds(bus, low: int, high: int, apers: int) -> None:
    write(bus, 0xA0 | 0x04, low & 0xFF, low >> 8, high & 0xFF, high >> 8)
    write(bus, 0x80 | 0x0C, apers)


def test_a_clear_count_inside_the_thresholds_raises_no_interrupt_and_one_outside_does():
    # AILT/AIHT: an interrupt when the clear data is less than AILT or greater than AIHT;
    # APERS 0001: "1 clear channel value outside of threshold range".
    clock, light, chip, bus = bench(lux=1000.0)
    clear = round(1000.0 * CLEAR_PER_LUX)
    set_thresholds(bus, clear, clear, apers=1)  # equal to either threshold is inside the range
    first_end = start_integrating(clock, bus, enable=0x13)
    clock.advance(first_end + 3 * INTEGRATION_S - clock.now())
    assert status(bus) == 0x01 and not chip.interrupt_asserted
    light.set(1001.0, clock.now())  # one count above AIHT
    clock.advance(INTEGRATION_S)
    assert status(bus) == 0x11 and chip.interrupt_asserted
    light.set(999.0, clock.now())
    write(bus, 0xE6)
    clock.advance(INTEGRATION_S)
    assert status(bus) == 0x11  # below AILT


def test_persistence_needs_that_many_consecutive_cycles_out_of_range():
    # APERS 0100: "5 consecutive clear channel values out of range"; a value inside resets the count.
    clock, light, chip, bus = bench(lux=100.0)
    set_thresholds(bus, 1000, 60000, apers=4)
    first_end = start_integrating(clock, bus, enable=0x13)
    for cycle in range(1, 5):  # four cycles below AILT (100 lux is about 181 counts)
        clock.advance(first_end + (cycle - 1) * INTEGRATION_S - clock.now())
        assert status(bus) == 0x01, f"cycle {cycle}"
    light.set(1000.0, clock.now())  # the fifth is inside: the count starts again
    clock.advance(INTEGRATION_S)
    light.set(100.0, clock.now())
    for cycle in range(1, 5):
        clock.advance(INTEGRATION_S)
        assert status(bus) == 0x01, f"cycle {cycle} after the reset"
    clock.advance(INTEGRATION_S)
    assert status(bus) == 0x11 and chip.interrupt_asserted


def test_cycles_between_two_reads_count_for_persistence_and_aint_holds():
    # "Once the persistence filter generates an interrupt, it will continue until a special function
    # interrupt clear command is received": five dark cycles, then light again, then one read.
    clock, light, chip, bus = bench(lux=1000.0)
    set_thresholds(bus, 1000, 60000, apers=4)
    first_end = start_integrating(clock, bus)
    light.set(100.0, first_end + 0.5 * INTEGRATION_S)  # cycles 2..6 dark
    light.set(1000.0, first_end + 5.5 * INTEGRATION_S)  # cycles 7.. lit
    clock.advance(first_end + 10 * INTEGRATION_S - clock.now())
    assert status(bus) == 0x11
    assert regs.MAP.RGBC.decode(read(bus, 0xA0 | 0x14, 8))[0] == round(1000.0 * CLEAR_PER_LUX)
    assert not chip.interrupt_asserted  # AIEN is off


@pytest.mark.parametrize("apers, cycles", list(enumerate(regs.PERSISTENCE_CYCLES)))
def test_every_apers_value_waits_its_number_of_cycles(apers, cycles):
    # Persistence Register: 0 every cycle, 1, 2, 3, then 5, 10, ..., 60 consecutive values out of range.
    clock, light, chip, bus = bench(lux=100.0)
    set_thresholds(bus, 1000, 60000, apers=apers)
    first_end = start_integrating(clock, bus)
    if cycles > 1:
        clock.advance(first_end + (cycles - 2) * INTEGRATION_S - clock.now())
        assert status(bus) == 0x01
    clock.advance(first_end + (max(cycles, 1) - 1) * INTEGRATION_S - clock.now())
    assert status(bus) == 0x11
