"""The I2C bus interface every transport implements, and its typed errors.

A bus knows nothing about chips: it moves bytes to and from a 7-bit address.
One call is one combined transaction (write, repeated start, read), which is
what register reads need and what every bridge the bench uses can express.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable


class I2CError(Exception):
    """A transaction that did not complete. Carries the 7-bit address involved."""

    def __init__(self, message: str, address: int | None = None):
        super().__init__(message)
        self.address = address


class I2CNack(I2CError):
    """The addressed device (or a data byte) was not acknowledged."""


class I2CTimeout(I2CError):
    """The transport did not answer in time; the device may or may not have seen the request."""


class BusDisconnected(I2CError):
    """The transport itself is gone (adapter unplugged, port closed)."""


class LinkFaultError(I2CError):
    """The link between the host and the bus (a serial bridge, its cable) lost or corrupted bytes.

    Distinct from a NACK or a wrong chip: the device may be perfectly good, so a
    run that sees this ends as an ERROR naming the link, never as a FAIL of the unit.
    Its message is one sentence naming the link and what to do.
    """


DEFAULT_LINK_NAME = "the I2C link"
LINK_ADVICE = "check the cable and the USB port, lower the bus speed, then run again"


def link_name(bus) -> str:
    """How to name the link ``bus`` travels over in a sentence ("the Bus Pirate link on /dev/ttyUSB0").

    Transports say it in a ``link_name`` attribute; wrappers (recording, retrying,
    a multiplexer channel) pass their inner bus's on.
    """
    for _ in range(8):  # wrappers nest a few deep at most
        name = getattr(bus, "link_name", None)
        if isinstance(name, str):
            return name
        inner = getattr(bus, "inner", None) or getattr(getattr(bus, "mux", None), "bus", None)
        if inner is None:
            return DEFAULT_LINK_NAME
        bus = inner
    return DEFAULT_LINK_NAME


def link_fault(bus, what: str, address: int | None = None) -> LinkFaultError:
    """The error for corruption seen on ``bus``: '<the link> <what>: <advice>'."""
    return LinkFaultError(f"{link_name(bus)} {what}: {LINK_ADVICE}", address)


@runtime_checkable
class I2CBus(Protocol):
    """A host-side I2C bus.

    ``transfer`` writes ``write`` to ``address`` and then, if ``read_length``
    is non-zero, reads that many bytes back in the same transaction (repeated
    start). It returns the bytes read (empty when nothing was read) or raises
    an :class:`I2CError` subclass.

    A transport may also say how many bytes one read can carry in a
    ``max_read_bytes`` attribute (drivers split longer reads; default
    :data:`DEFAULT_MAX_READ_BYTES`, see :func:`max_read_bytes`). A bus that
    retries failed transactions offers ``transfer_without_retry`` for reads
    that are not idempotent (popping a FIFO; see :func:`transfer_without_retry`).
    """

    def transfer(self, address: int, write: bytes, read_length: int = 0) -> bytes: ...

    def close(self) -> None: ...


DEFAULT_MAX_READ_BYTES = 252  # bytes: 18 IMU FIFO frames of 14, what any bridge carries in one read


def max_read_bytes(bus) -> int:
    """The longest read ``bus`` carries in one transaction: what it says, or :data:`DEFAULT_MAX_READ_BYTES`."""
    return getattr(bus, "max_read_bytes", DEFAULT_MAX_READ_BYTES)


def transfer_without_retry(bus):
    """``bus``'s transfer for a read that must not be repeated behind the caller's back (popping a FIFO):
    its ``transfer_without_retry`` when it has one (it retries otherwise), else its plain ``transfer``."""
    return getattr(bus, "transfer_without_retry", bus.transfer)


class BusWrapper:
    """The base of a bus in front of another (recording, retrying, fault injection).

    A wrapper changes what happens around a transaction, never what the bus
    underneath can do: its ``max_read_bytes`` is the inner bus's, its
    ``transfer_without_retry`` reaches the inner bus's own no-retry path, and
    :func:`link_name` finds the link through ``inner``. Subclasses override
    ``transfer`` (and ``transfer_without_retry`` when they add retries).
    """

    def __init__(self, inner):
        self.inner = inner

    @property
    def max_read_bytes(self) -> int:
        return max_read_bytes(self.inner)

    def transfer(self, address: int, write: bytes, read_length: int = 0) -> bytes:
        return self.inner.transfer(address, write, read_length)

    def transfer_without_retry(self, address: int, write: bytes, read_length: int = 0) -> bytes:
        return transfer_without_retry(self.inner)(address, write, read_length)

    def close(self) -> None:
        self.inner.close()


def check_address(address: int) -> None:
    """Reject anything that is not a 7-bit address; a bug upstream, not a bus fault."""
    if not 0 <= address <= 0x7F:
        raise ValueError(f"I2C address {address!r} is not a 7-bit address")


def read_registers(bus: I2CBus, address: int, register: int, length: int) -> bytes:
    """Read ``length`` bytes starting at ``register`` (the usual register-pointer protocol)."""
    data = bus.transfer(address, bytes([register]), length)
    if len(data) != length:
        raise I2CError(
            f"device 0x{address:02x} returned {len(data)} bytes for a {length}-byte read",
            address,
        )
    return data


def read_register(bus: I2CBus, address: int, register: int) -> int:
    return read_registers(bus, address, register, 1)[0]


def write_register(bus: I2CBus, address: int, register: int, value: int) -> None:
    bus.transfer(address, bytes([register, value & 0xFF]))
