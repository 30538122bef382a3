"""The TCA9548A's register map, shared by the driver and its emulated twin."""

import pytest

from drivers import tca9548a_registers as regs
from drivers.emulated.tca9548a import EmulatedTCA9548A
from drivers.tca9548a import TCA9548A


class Recorder:
    """A bus that logs each transaction and forwards it to one emulated device."""

    def __init__(self, device):
        self.device, self.log = device, []

    def transfer(self, address, write, read_length=0):
        self.log.append((address, bytes(write), read_length))
        return self.device.transaction(bytes(write), read_length, 0.0)

    def close(self):
        pass


def test_the_map_has_one_control_register_whose_bit_n_is_channel_n():
    (control,) = tuple(regs.MAP)
    assert control is regs.MAP.CONTROL and control.reset == 0 and control.unnamed_bits == 0
    assert [regs.channel_bit(n).mask for n in range(regs.CHANNELS)] == [1 << n for n in range(8)]
    assert regs.MAP.CONTROL.B5 is regs.channel_bit(5)
    with pytest.raises(ValueError, match="TCA9548A channels are 0..7, not 8"):
        regs.channel_bit(8)
    assert list(regs.ADDRESSES) == list(range(0x70, 0x78)) and regs.DEFAULT_ADDRESS == 0x70


def test_select_writes_the_channels_bit_as_the_single_byte_and_only_when_it_changes():
    bus = Recorder(EmulatedTCA9548A())
    mux = TCA9548A(bus)
    mux.select(3)
    mux.select(3)
    mux.select(None)
    mux.select(7)
    assert bus.log == [(0x70, b"\x08", 0), (0x70, b"\x00", 0), (0x70, b"\x80", 0)]
    assert mux.read_control() == 0x80 and bus.log[-1] == (0x70, b"", 1)
    with pytest.raises(ValueError, match="not 8"):
        mux.select(8)
    with pytest.raises(ValueError, match="a TCA9548A sits at 0x70..0x77, not 0x78"):
        TCA9548A(bus, 0x78)


def test_the_twin_connects_the_channels_its_control_bits_name():
    twin = EmulatedTCA9548A()
    chips = {n: object() for n in range(8)}
    for n, chip in chips.items():
        twin.attach(n, 0x29, chip)
    assert twin.downstream(0x29) is None  # reset: nothing connected
    twin.transaction(bytes([regs.channel_bit(6).mask]), 0, 0.0)
    assert twin.downstream(0x29) is chips[6] and twin.transaction(b"", 1, 0.0) == b"\x40"
    twin.transaction(bytes([regs.channel_bit(2).mask | regs.channel_bit(6).mask]), 0, 0.0)
    both = twin.downstream(0x29)  # two selected channels share one address: both see the transaction
    assert both.devices == [chips[2], chips[6]]  # (tests/drivers/test_tca9548a_datasheet.py)
    assert twin.downstream(0x30) is None


def test_a_channel_s_transactions_select_it_as_select_does_and_a_wrong_channel_fails_when_first_used():
    plain_bus, fast_bus = Recorder(EmulatedTCA9548A()), Recorder(EmulatedTCA9548A())
    plain, fast = TCA9548A(plain_bus), TCA9548A(fast_bus)
    for channel in (2, 2, 5, 0, 0, 7, 2):
        plain.select(channel)
        plain_bus.transfer(0x70, b"", 1)  # (the mux itself answers: the transaction after the selection)
        fast.channel(channel).transfer(0x70, b"", 1)
    assert fast_bus.log == plain_bus.log and fast.selected == plain.selected
    wrong = fast.channel(9)  # made as before; refused when first used
    with pytest.raises(ValueError, match="TCA9548A channels are 0..7, not 9"):
        wrong.transfer(0x29, b"\x92", 1)


def test_the_device_behind_one_or_several_connected_channels_is_found_as_before():
    mux = EmulatedTCA9548A()
    a, b = object(), object()
    mux.attach(1, 0x29, a)
    mux.attach(4, 0x29, b)
    for control, expected in ((0x00, None), (0x02, a), (0x10, b), (0x01, None)):
        mux.control = control
        assert mux.downstream(0x29) is expected and mux.downstream(0x0C) is None
    mux.control = 0x12  # both: one shared bus behind the switch
    assert mux.downstream(0x29).devices == [a, b]
