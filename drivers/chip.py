"""What every chip driver shares: its identity once probed, the identity error, the clock it waits on."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from drivers.i2c import link_fault

IDENTITY_REREADS = 4  # identity reads after an unexpected value, before the chip is blamed


class Sleeper(Protocol):
    def sleep(self, seconds: float) -> None: ...


class DeviceIdentityError(Exception):
    """The device at the expected place is not the chip the bench expects."""


@dataclass(frozen=True)
class ChipIdentity:
    part: str
    who_am_i: int  # the identity register's value
    address: int
    warning: str | None = None


def confirm_identity(bus, read: Callable[[], int], first: int, expected, what: str, address: int) -> int:
    """``first``, an identity register's value, once it is known not to be the link's doing.

    An expected value is taken as it is (no extra reads when all is well). An unexpected one is read
    again :data:`IDENTITY_REREADS` times: a chip answers its identity the same way every time, so
    values that differ mean the link corrupted them, a :class:`~drivers.i2c.LinkFaultError` naming it
    ("... corrupted the identity of <what>"). Only a value that repeats is returned, for the caller to
    refuse as a wrong chip.
    """
    if first in expected:
        return first
    values = [first] + [read() for _ in range(IDENTITY_REREADS)]
    if len(set(values)) > 1:
        seen = ", ".join(f"0x{v:02x}" for v in values)
        raise link_fault(bus, f"corrupted the identity of {what} (read {len(values)} times: {seen})", address)
    return first
