"""A register-pointer I2C device built from a :class:`~drivers.registers.RegisterMap`.

The first byte of a write sets the register pointer, further bytes are
written at it with auto-increment; a read returns bytes from the pointer with
auto-increment. Chips override the hooks for registers with side effects
(self-clearing resets, FIFO pops, clear-on-read status).

Every address is acknowledged: a write to an unmapped or read-only one is
ignored and an unmapped one reads 0x00. The register file ``registers`` is a
bytearray indexed by address, so the map's fields read and change it directly: a
chip binds the field at the top of its module (``_MODE = regs.MAP.CNTL1.MODE``, so a
misspelt name fails the import) and calls ``_MODE.get(self.registers)``,
``_MODE.set(self.registers, 0)``.
"""

from __future__ import annotations

from drivers.registers import BYTE_MASK, Field, RegisterMap

ADDRESS_SPACE = BYTE_MASK + 1  # an 8-bit register pointer


class RegisterDevice:
    def __init__(self, register_map: RegisterMap):
        self.map = register_map
        self.registers = bytearray(ADDRESS_SPACE)
        self.pointer = 0
        self._now = 0.0  # virtual time of the transaction in progress
        self.reset_registers()

    def reset_registers(self) -> None:
        self.registers[:] = bytes(ADDRESS_SPACE)
        for address, value in self.map.reset_values().items():
            self.registers[address] = value

    # -- the I2C side -------------------------------------------------------------
    def transaction(self, write: bytes, read_length: int, now: float) -> bytes:
        self.update(now)
        if write:
            self.pointer = write[0]
            for value in write[1:]:
                self.write_byte(self.pointer, value)
                self.pointer = self.next_pointer(self.pointer)
        return self.read_block(read_length) if read_length else b""

    # -- hooks for chips ----------------------------------------------------------
    def update(self, now: float) -> None:
        """Bring the chip's internal state up to virtual time ``now`` before a transaction."""

    def read_block(self, length: int) -> bytes:
        """Read ``length`` bytes from the pointer on; chips with FIFO-like registers may do it in one go."""
        out = bytearray()
        for _ in range(length):
            out.append(self.read_byte(self.pointer) & BYTE_MASK)
            self.pointer = self.next_pointer(self.pointer)
        return bytes(out)

    def next_pointer(self, address: int) -> int:
        return (address + 1) % ADDRESS_SPACE

    def read_byte(self, address: int) -> int:
        return self.registers[address]

    def write_byte(self, address: int, value: int) -> None:
        register = self.map.at(address)
        if register is None or not register.writable:
            return  # unmapped or read-only: the chip ignores the write
        self.registers[address] = value
        for field in register.clearing_fields:
            if field.decode(value):
                self.on_self_clearing(field)
                field.set(self.registers, 0)

    def on_self_clearing(self, field: Field) -> None:
        """A self-clearing bit was set: perform the action it names (compare ``field`` with the map's)."""
