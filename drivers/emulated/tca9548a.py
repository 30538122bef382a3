"""Emulated TCA9548A: a control register that connects downstream channels to the parent bus.

As TI SCPS207 says: the control register "can be written and read via the I2C bus"
(§8.5.4), "if multiple bytes are received by the TCA9548A, it saves the last byte
received", "multiple SCn/SDn channels may be selected at the same time" (a device
on each selected channel then sees the transaction, as on one wired bus: every
one that acknowledges takes a write, and a read is the wired-AND of what they
drive), and the RESET input (§8.4.1) and the power-on reset (§8.4.2) deselect
every channel (``reset``).
"""

from __future__ import annotations

from drivers import tca9548a_registers as regs
from drivers.emulated.bus import DeviceNack

# bound when the module is imported: a misspelt name fails the import
_NO_CHANNEL = regs.MAP.CONTROL.reset  # the control register after power-up or RESET: no channel connected
_CHANNEL_BITS = tuple(regs.channel_bit(n) for n in range(regs.CHANNELS))  # B0..B7, bit n connects channel n


class EmulatedTCA9548A:
    def __init__(self):
        self.control = _NO_CHANNEL
        self.channels: dict[int, dict[int, object]] = {n: {} for n in range(regs.CHANNELS)}
        self._connected_by: dict[int, list] = {}  # control value -> the channels it connects (see _connected)

    def attach(self, channel: int, address: int, device) -> None:
        self.channels[channel][address] = device

    def _connected(self) -> list[dict[int, object]]:
        """The channels' devices that the control register connects, in channel order (worked out once per
        control value, and kept for each: every transaction on the host bus asks, for the devices behind the
        switch, and a recording selects each face's channel in turn)."""
        connected = self._connected_by.get(self.control)
        if connected is None:
            connected = self._connected_by[self.control] = [self.channels[n] for n, bit in enumerate(_CHANNEL_BITS)
                                                            if bit.decode(self.control)]
        return connected

    def reset(self) -> None:
        """RESET pulled low (or power cycled): "resets its registers ... and deselects all channels"."""
        self.control = _NO_CHANNEL

    def transaction(self, write: bytes, read_length: int, now: float) -> bytes:
        if write:
            self.control = write[-1]  # no register pointer: the last byte written is the one that sticks
        return bytes([self.control]) * read_length

    def downstream(self, address: int):
        """The device at ``address`` on the connected channels (several at once share the transaction). Asked
        of every transaction to a device not on the host bus itself (the magnetometer behind the bypass too):
        with one channel connected, the one look-up."""
        connected = self._connected()
        if len(connected) == 1:
            return connected[0].get(address)
        found = [devices[address] for devices in connected if address in devices]
        if len(found) > 1:
            return _SharedAddress(found)
        return found[0] if found else None


class _SharedAddress:
    """Devices at one address on several selected channels: one electrical bus behind the switch."""

    def __init__(self, devices: list):
        self.devices = devices

    def transaction(self, write: bytes, read_length: int, now: float) -> bytes:
        answers = []
        for device in self.devices:
            try:
                answers.append(device.transaction(write, read_length, now))
            except DeviceNack:
                continue  # another device's acknowledge still pulls SDA low
        if not answers:
            raise DeviceNack("no device on the selected channels acknowledged")
        out = bytearray(b"\xff" * read_length)  # open drain: a bit reads 1 only if every device leaves it high
        for answer in answers:
            out = bytearray(a & b for a, b in zip(out, answer, strict=True))
        return bytes(out)
