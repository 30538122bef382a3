"""``transport = "emulated"``: the in-process emulator, named in a station file like any transport.

There is no port to open here: the emulated bench (``fixtures.emulated_bench``)
builds the bus together with the emulated world and chips from the profile
this transport names. Registered so that a station's ``[bus]`` is read one way
whatever it names.
"""

from __future__ import annotations

from dataclasses import dataclass

from drivers.transports import ConfigTable, TransportConfigError

DEFAULT_PROFILE = "default.toml"


@dataclass(frozen=True)
class EmulatedSettings:
    profile: str = DEFAULT_PROFILE  # a packaged profile name or a path relative to the station file
    emulated = True

    @property
    def where(self) -> str:
        return self.profile

    def open(self):
        raise TransportConfigError("transport 'emulated' is not a real transport")


class EmulatedTransport:
    """Reads the emulated station's one key, ``profile``."""

    @classmethod
    def from_config(cls, table: ConfigTable) -> EmulatedSettings:
        return EmulatedSettings(table.string("profile", DEFAULT_PROFILE))
