"""Host-side I2C transports by name, the python-can way: ``[bus] transport = "NAME"`` in a station file.

:data:`TRANSPORTS` maps each name to the module and class that implement it.
A module is imported only when a station names its transport
(:func:`transport_class`, through importlib), so commands that never open a
bus (``bench log ...``) never import pyserial or python-can, and a transport
whose package is missing is one sentence, not an ImportError.

Adding a transport (an FT232H through pyftdi, say) is one module here and one
line in :data:`TRANSPORTS`. The module's class is an
:class:`~drivers.i2c.I2CBus` with a classmethod ``from_config(table)`` that
reads its own station keys from the ``[bus]`` table and returns its settings
(a :class:`TransportSettings`: a frozen dataclass that can ``open()`` the
transport later, when a run or ``bench check`` needs the bus).

How the drivers read a station file while staying below the bench in the
dependency order (drivers never import ``bench``): ``from_config`` takes the
table through the small, duck-typed :class:`ConfigTable` protocol, the
reading methods that ``bench.config.tomlconfig.Table`` has. Those methods
raise the bench's own one-sentence errors for a missing key, a wrong type or
a value out of range, unchanged. A check only the transport knows (a Bus
Pirate speed, a python-can option given twice, an option python-can refuses
when the bus is opened) raises :class:`TransportConfigError`, a sentence
naming the key but not the file; the bench puts the station file's path in
front of it and raises it as its ConfigError. The bench, not the transport,
then rejects the keys nobody asked for (``Table.done``), so a typo in a
transport's key is still an unknown key.
"""

from __future__ import annotations

import importlib
from typing import Any, Protocol

from drivers.i2c import I2CBus

# name -> (module, class); the order is the order the error for an unknown name lists them in
TRANSPORTS: dict[str, tuple[str, str]] = {
    "emulated": ("drivers.transports.emulated", "EmulatedTransport"),
    "linux-i2c": ("drivers.transports.linux_i2c", "LinuxI2CBus"),
    "buspirate": ("drivers.transports.buspirate", "BusPirateI2C"),
    "can": ("drivers.transports.can_bridge", "CanBridgeI2C"),
}


class TransportConfigError(ValueError):
    """A station setting a transport refuses: one sentence naming the key, to be prefixed with the file."""


class ConfigTable(Protocol):
    """What a transport may call on its ``[bus]`` table (``bench.config.tomlconfig.Table`` is one).

    Each reader marks its key as used and raises the bench's error for a
    missing required key, a wrong type or a value outside ``low..high``.
    """

    prefix: str  # the table's own dotted name ("bus")

    def key(self, name: str) -> str: ...  # the dotted name of a key, for sentences ("bus.port")

    def has(self, name: str) -> bool: ...

    def string(self, name: str, default: str | None = None, required: bool = False) -> str | None: ...

    def integer(self, name: str, default: int | None = None, required: bool = False,
                low: int | None = None, high: int | None = None) -> int | None: ...

    def number(self, name: str, default: float | None = None, required: bool = False,
               low: float | None = None, high: float | None = None) -> float | None: ...

    def boolean(self, name: str, default: bool | None = None, required: bool = False) -> bool | None: ...

    def free_table(self, name: str) -> dict[str, Any]: ...


class TransportSettings(Protocol):
    """What ``from_config`` returns: a transport's settings, read and checked, not yet opened."""

    emulated: bool  # True only for the in-process emulator, whose bus the emulated bench builds

    @property
    def where(self) -> str:
        """The port, channel or profile, for names in logs and in ``bench check``."""

    def open(self) -> I2CBus:
        """The transport, opened (BusDisconnected sentences; TransportConfigError for refused settings)."""


def transport_class(name: str) -> type:
    """The class registered as ``name``, its module imported now."""
    try:
        module_name, class_name = TRANSPORTS[name]
    except KeyError:
        raise TransportConfigError(f"transport {name!r} is not one of {', '.join(TRANSPORTS)}") from None
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise TransportConfigError(f"the {name!r} transport needs a package that is not installed here "
                                   f"({exc}): install it, or choose another transport") from None
    return getattr(module, class_name)


def read_transport(table: ConfigTable) -> tuple[str, TransportSettings]:
    """The ``[bus]`` table's transport name (its ``transport`` key) and the settings that transport read."""
    name = table.string("transport", required=True)
    if name not in TRANSPORTS:
        raise TransportConfigError(f"key '{table.key('transport')}' must be one of {', '.join(TRANSPORTS)}, "
                                   f"not {name!r}")
    return name, transport_class(name).from_config(table)
