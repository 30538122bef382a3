"""Declarative register maps, described once and shared by a driver and its emulated twin.

A :class:`RegisterMap` lists each register's address, reset value, access and
named bit fields. The driver uses it to compose and decode register values by
field name; the emulator uses it for reset values, for which addresses exist
(anything else NACKs) and for which bits a write may change.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field


@dataclass(frozen=True)
class Field:
    """A run of bits inside a register, ``width`` bits starting at bit ``shift``."""

    name: str
    shift: int
    width: int = 1

    @property
    def mask(self) -> int:
        return ((1 << self.width) - 1) << self.shift

    def encode(self, value: int) -> int:
        limit = (1 << self.width) - 1
        if not 0 <= int(value) <= limit:
            raise ValueError(f"field {self.name} takes 0..{limit}, not {value!r}")
        return (int(value) << self.shift) & self.mask

    def decode(self, register_value: int) -> int:
        return (register_value & self.mask) >> self.shift


@dataclass(frozen=True)
class Register:
    """One 8-bit register.

    ``access`` is ``"rw"``, ``"r"`` (writes ignored) or ``"w"``. ``self_clearing``
    lists fields the chip clears by itself after acting on them (resets).
    """

    name: str
    address: int
    reset: int = 0x00
    access: str = "rw"
    fields: tuple[Field, ...] = ()
    self_clearing: tuple[str, ...] = ()
    doc: str = ""

    def field(self, name: str) -> Field:
        for f in self.fields:
            if f.name == name:
                return f
        raise KeyError(f"register {self.name} has no field {name}")

    def compose(self, **values: int) -> int:
        """The register value with the named fields set and every other bit zero."""
        out = 0
        for name, value in values.items():
            out |= self.field(name).encode(value)
        return out

    def decode(self, value: int) -> dict[str, int]:
        return {f.name: f.decode(value) for f in self.fields}

    @property
    def writable(self) -> bool:
        return "w" in self.access

    @property
    def readable(self) -> bool:
        return "r" in self.access


@dataclass(frozen=True)
class RegisterMap:
    """The registers of one chip, looked up by name or by address."""

    chip: str
    registers: tuple[Register, ...]
    _by_name: dict[str, Register] = field(init=False, repr=False, compare=False)
    _by_address: dict[int, Register] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        by_name = {r.name: r for r in self.registers}
        by_address = {r.address: r for r in self.registers}
        if len(by_name) != len(self.registers) or len(by_address) != len(self.registers):
            raise ValueError(f"{self.chip} register map repeats a name or an address")
        object.__setattr__(self, "_by_name", by_name)
        object.__setattr__(self, "_by_address", by_address)

    def __getitem__(self, name: str) -> Register:
        return self._by_name[name]

    def __iter__(self):
        return iter(self.registers)

    def at(self, address: int) -> Register | None:
        return self._by_address.get(address)

    def reset_values(self) -> dict[int, int]:
        return {r.address: r.reset for r in self.registers}


def data_block(prefix: str, start: int, names: Iterable[str], access: str = "r") -> tuple[Register, ...]:
    """Consecutive read-only data registers, e.g. ACCEL_XOUT_H, ACCEL_XOUT_L, ..."""
    return tuple(
        Register(f"{prefix}{name}", start + i, access=access) for i, name in enumerate(names)
    )
