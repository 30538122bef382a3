"""Declarative register maps, described once and shared by a driver and its emulated twin.

A :class:`RegisterMap` lists each register's address, reset value, access and
named bit fields, and the typed values that span several registers
(:class:`Words`: an int16 triple, a 13-bit count; :class:`Frame`: words read
in one burst; :mod:`drivers.register_values`). Everything is reached by attribute, ``MAP.PWR_MGMT_1.address``,
``MAP.ACCEL_CONFIG.ACCEL_FS_SEL.mask``, ``MAP.ACCEL.decode(data)``, so the
names are Python names, not strings: a name the map does not hold raises an
``AttributeError`` naming the chip and the nearest names, and a map whose own
description is inconsistent (a word on an unmapped address, a self-clearing
field that does not exist) fails when its module is imported. The drivers and twins
bind what they use at the top of their modules (``_USER_CTRL = regs.MAP.USER_CTRL``,
``_FIFO_RESET = _USER_CTRL.compose(FIFO_RST=1)``), so a misspelt name there fails the
import too, not the rare path that uses it.

One place decodes: the driver reads bytes off the bus and hands them to the
map; the twin keeps its registers in a bytearray indexed by address and reads
and changes fields in it through the same objects (:meth:`Field.get`,
:meth:`Field.set`, :meth:`Words.set`). The driver's read-modify-write of a field
is :func:`update`.

The emulator uses the map for reset values and for which bits a write may
change: a write to an unmapped or read-only address is acknowledged and
ignored, and an unmapped address reads 0x00 (see
:mod:`drivers.emulated.register_device`; only an absent device NACKs).
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Iterator, MutableSequence, Sequence
from dataclasses import dataclass, replace
from functools import cached_property

from drivers.i2c import I2CBus, read_register, read_registers, write_register
from drivers.register_values import BYTE_MASK, Frame, Words, check_name

__all__ = ["BYTE_MASK", "Field", "Frame", "Register", "RegisterMap", "Words", "data_block", "read", "read_value",
           "update", "write"]


def _unknown(what: str, kind: str, name: str, known: Iterable[str]) -> AttributeError:
    close = difflib.get_close_matches(name, list(known), n=3)
    hint = f" (did you mean {' or '.join(close)}?)" if close else ""
    return AttributeError(f"{what} has no {kind} {name!r}{hint}")


@dataclass(frozen=True)
class Field:
    """A run of bits inside a register, ``width`` bits starting at bit ``shift``.

    ``register`` and ``address`` are filled in by the :class:`Register` that holds it.
    """

    name: str
    shift: int
    width: int = 1
    register: str = ""
    address: int | None = None

    @cached_property
    def mask(self) -> int:
        return ((1 << self.width) - 1) << self.shift

    @property
    def limit(self) -> int:
        """The largest value the field holds."""
        return (1 << self.width) - 1

    def encode(self, value: int) -> int:
        if not 0 <= int(value) <= self.limit:
            raise ValueError(f"field {self.name} takes 0..{self.limit}, not {value!r}")
        return (int(value) << self.shift) & self.mask

    def decode(self, register_value: int) -> int:
        return (register_value & self.mask) >> self.shift

    def apply(self, register_value: int, value: int) -> int:
        """``register_value`` with this field set to ``value`` and every other bit as it was."""
        return (register_value & ~self.mask & BYTE_MASK) | self.encode(value)

    # -- on a twin's register file (a bytearray indexed by address) -----------------------
    def get(self, image: Sequence[int]) -> int:
        return (image[self.register_address] & self.mask) >> self.shift

    def set(self, image: MutableSequence[int], value: int) -> None:
        """Read-modify-write of the field in ``image``: the register's other bits stay."""
        image[self.register_address] = self.apply(image[self.register_address], value)

    @cached_property
    def register_address(self) -> int:
        """The address of the register holding the field (a field outside any register has none)."""
        if self.address is None:
            raise ValueError(f"field {self.name} belongs to no register")
        return self.address


@dataclass(frozen=True)
class Register:
    """One 8-bit register; its fields are attributes (``reg.CLKSEL``).

    ``access`` is ``"rw"``, ``"r"`` (writes ignored) or ``"w"``. ``self_clearing``
    names fields the chip clears by itself after acting on them (resets).
    """

    name: str
    address: int
    reset: int = 0x00
    access: str = "rw"
    fields: tuple[Field, ...] = ()
    self_clearing: tuple[str, ...] = ()
    doc: str = ""

    def __post_init__(self) -> None:
        check_name(self.name, "register")
        fields = tuple(replace(f, register=self.name, address=self.address) for f in self.fields)
        object.__setattr__(self, "fields", fields)
        taken = 0
        for f in fields:
            check_name(f.name, f"register {self.name}: field")
            if f.mask & taken or f.mask & ~BYTE_MASK or f.name in self.__dict__:
                raise ValueError(f"register {self.name}: field {f.name} overlaps another, repeats a name or "
                                 "leaves the byte")
            taken |= f.mask
            object.__setattr__(self, f.name, f)
        for name in self.self_clearing:
            if not isinstance(self.__dict__.get(name), Field):
                raise ValueError(f"register {self.name}: self-clearing field {name!r} is not one of its fields")

    def __getattr__(self, name: str):
        # Reached only for a name that is neither a dataclass attribute nor a field (or before __init__ ran,
        # when copy and pickle probe an empty instance).
        if name.startswith("_") or "fields" not in self.__dict__:
            raise AttributeError(name)
        raise _unknown(f"register {self.name}", "field", name, (f.name for f in self.fields))

    def field(self, name: str) -> Field:
        """A field by a name known only at run time (an operator's input); code uses the attribute."""
        found = self.__dict__.get(name)
        if not isinstance(found, Field):
            raise _unknown(f"register {self.name}", "field", name, (f.name for f in self.fields))
        return found

    @property
    def clearing_fields(self) -> tuple[Field, ...]:
        return tuple(self.field(name) for name in self.self_clearing)

    @property
    def unnamed_bits(self) -> int:
        """The bits no field names: reserved bits, which the chip reads as 0."""
        taken = 0
        for f in self.fields:
            taken |= f.mask
        return BYTE_MASK & ~taken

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


class RegisterMap:
    """The registers of one chip, with its multi-byte values, reached by attribute (``MAP.WHO_AM_I``)."""

    def __init__(self, chip: str, registers: Iterable[Register], values: Iterable[Words | Frame] = ()):
        self.chip = chip
        self.registers = tuple(registers)
        self._by_address = {r.address: r for r in self.registers}
        self._names: dict[str, Register | Words | Frame] = {}
        for r in self.registers:
            self._add(r.name, r)
        if len(self._by_address) != len(self.registers):
            raise ValueError(f"{chip} register map repeats an address")
        for v in values:
            self._add(v.name, self._resolve_frame(v) if isinstance(v, Frame) else self._resolve_words(v))

    def _add(self, name: str, item) -> None:
        if name in self._names or name in type(self).__dict__:
            raise ValueError(f"{self.chip} register map repeats the name {name}")
        self._names[name] = item
        setattr(self, name, item)  # a plain attribute: found without a failed lookup first (drivers poll fast)

    def _resolve_words(self, words: Words) -> Words:
        first = self._names.get(words.first)
        if not isinstance(first, Register):
            raise ValueError(f"{self.chip} value {words.name} starts at {words.first!r}, which is no register")
        words = replace(words, address=first.address)
        if any(a not in self._by_address for a in words.addresses):
            raise ValueError(f"{self.chip} value {words.name} runs past the registers the map has")
        return words

    def _resolve_frame(self, frame: Frame) -> Frame:
        words = []
        for part in frame.parts:
            w = self._names.get(part)
            if not isinstance(w, Words):
                raise ValueError(f"{self.chip} frame {frame.name}: {part!r} is no value of the map")
            if words and (w.address != words[-1].addresses.stop or w.dtype != words[0].dtype):
                raise ValueError(f"{self.chip} frame {frame.name}: {part} does not follow on in the same format")
            words.append(w)
        if not words:
            raise ValueError(f"{self.chip} frame {frame.name} has no parts")
        return replace(frame, words=tuple(words))

    def __getattr__(self, name: str):
        # Reached only for a name that is not an attribute of the class or instance: not in the map.
        if name.startswith("_"):
            raise AttributeError(name)
        raise _unknown(f"the {self.chip} register map", "register or value", name, self._names)

    def __getitem__(self, name: str) -> Register:
        """A register by a name known only at run time (an operator's input); code uses the attribute."""
        found = self._names.get(name)
        if not isinstance(found, Register):
            raise KeyError(f"the {self.chip} register map has no register {name!r}")
        return found

    def __iter__(self) -> Iterator[Register]:
        return iter(self.registers)

    def __repr__(self) -> str:
        return f"RegisterMap({self.chip!r}, {len(self.registers)} registers)"

    def at(self, address: int) -> Register | None:
        return self._by_address.get(address)

    def reset_values(self) -> dict[int, int]:
        return {r.address: r.reset for r in self.registers}


def data_block(prefix: str, start: int, names: Iterable[str], access: str = "r") -> tuple[Register, ...]:
    """Consecutive read-only data registers, e.g. ACCEL_XOUT_H, ACCEL_XOUT_L, ..."""
    return tuple(
        Register(f"{prefix}{name}", start + i, access=access) for i, name in enumerate(names)
    )


# -- the driver's side: register-pointer chips on a bus ------------------------------------
def read(bus: I2CBus, device: int, register: Register) -> int:
    return read_register(bus, device, register.address)


def write(bus: I2CBus, device: int, register: Register, value: int) -> None:
    write_register(bus, device, register.address, value)


def read_value(bus: I2CBus, device: int, value: Words) -> tuple[int, ...]:
    """A multi-byte value in one burst from its first register, decoded by the map."""
    return value.decode(read_registers(bus, device, value.addresses.start, value.length))


def update(bus: I2CBus, device: int, field: Field, value: int) -> int:
    """Read-modify-write of one field (one read, one write); the register's other bits stay. The byte written."""
    address = field.register_address
    new = field.apply(read_register(bus, device, address), value)
    write_register(bus, device, address, new)
    return new
