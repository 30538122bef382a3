"""Frozen dataclasses made at the rate of a sensor's samples, quickly.

A frozen dataclass's generated ``__init__`` stores each field through ``object.__setattr__`` (it has to: its own
``__setattr__`` refuses), which costs about 0.15 µs a field: 1.9 µs for a FIFO drain's batch of 12 fields, where
stores straight into the instance's dictionary cost 0.7. A recording makes a drain's three, a magnetometer
reading and a face's two some 200 times a simulated second. :func:`frozen_dataclass` is
``dataclass(frozen=True)`` with an ``__init__`` that stores the fields straight into the instance's
``__dict__``: the same signature (the fields in order, their defaults), the same instance, still frozen to
every later assignment (``dataclasses.FrozenInstanceError``), equal, hashed and replaced
(``dataclasses.replace``) as before.
"""

from __future__ import annotations

import dataclasses
from typing import TypeVar

T = TypeVar("T")


def frozen_dataclass(cls: type[T]) -> type[T]:
    """``@dataclass(frozen=True)`` whose ``__init__`` fills the instance's dictionary directly (module docstring).
    Fields with a ``default_factory`` or ``init=False``, and a ``__post_init__``, are refused: none is needed by a
    reading, and the plain decorator handles them."""
    cls = dataclasses.dataclass(frozen=True)(cls)
    fields = dataclasses.fields(cls)
    if hasattr(cls, "__post_init__") or any(not f.init or f.default_factory is not dataclasses.MISSING
                                            for f in fields):
        raise TypeError(f"{cls.__name__}: frozen_dataclass() takes plain fields only (use dataclass(frozen=True))")
    defaults = {f"_default_{f.name}": f.default for f in fields if f.default is not dataclasses.MISSING}
    parameters = ", ".join(f.name if f.default is dataclasses.MISSING else f"{f.name}=_default_{f.name}"
                           for f in fields)
    stores = "".join(f"\n    fields[{f.name!r}] = {f.name}" for f in fields)
    source = f"def __init__(self, {parameters}):\n    fields = self.__dict__{stores}\n"
    namespace: dict = {}
    exec(source, dict(defaults), namespace)  # as dataclasses makes its own __init__: from the fields, once
    init = namespace["__init__"]
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    init.__module__ = cls.__module__
    init.__annotations__ = {**{f.name: f.type for f in fields}, "return": None}  # as the decorator's own
    cls.__init__ = init
    return cls
