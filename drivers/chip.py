"""What every chip driver shares: its identity once probed, the identity error, the clock it waits on."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol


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
