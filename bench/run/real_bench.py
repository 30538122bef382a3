"""A real station's bench: its transport, the manual jig, the light panel and the chamber, opened from a station
file."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from bench.config.station import Station
from bench.devices.bench_fixtures import LabField, station_lab_field
from bench.errors import ConfigError
from bench.run.clock import RealClock
from drivers.transports import TransportConfigError
from drivers.watlow_f4 import WatlowF4Chamber
from fixtures.attitude_fixture import AttitudeFixture, Pose
from fixtures.chamber import ManualChamber, NoChamber
from fixtures.hands import ManualHands
from fixtures.jig import ManualJig
from fixtures.light_panel import LightPanel, LightPanelController, PanelLamp


def open_transport(station: Station):
    """The station's I2C transport, opened (errors are BusDisconnected sentences, or a ConfigError naming the
    station file when the transport refuses a setting only opening it can check)."""
    try:
        return station.bus.settings.open()
    except TransportConfigError as exc:
        raise ConfigError(f"{station.path}: {exc}") from None


class RealBench:
    """What a procedure runs against on a real station. The panel's and the chamber's ports are opened only when
    asked for; ``operator`` is whom a manual chamber asks."""

    def __init__(self, station: Station, clock: RealClock | None = None, operator=None):
        self.station = station
        self.clock = clock or RealClock()
        self.bus = open_transport(station)
        self.jig = ManualJig()
        self.automated_jig = None  # no driver for a real positioner yet (fixtures/stations/README.md)
        self.hands = ManualHands()
        self.operator = operator
        self._panel: LightPanel | None = None
        self._chamber = None

    @property
    def chamber(self):
        """The station's chamber (bench.devices.fixture_capabilities.Chamber), None when it names none; a Watlow
        F4's port is opened on the first call (its errors are drivers.watlow_f4.ChamberError sentences)."""
        cfg = self.station.chamber
        if self._chamber is None and cfg is not None:
            if cfg.transport == "watlow-f4":
                self._chamber = WatlowF4Chamber.open(cfg.port, cfg.address, cfg.baud_rate, cfg.timeout_s)
            else:
                self._chamber = ManualChamber(self.operator) if cfg.transport == "manual" else NoChamber()
        return self._chamber

    @property
    def panel(self) -> LightPanel:
        if self._panel is None:
            cfg = self.station.panel
            if cfg is None:
                raise ConfigError(f"{self.station.path} has no [light_panel] section: the procedure needs the "
                                  "light panel's port and lamp table")
            controller = LightPanelController.open(cfg.port)
            lamps = [PanelLamp(i, np.asarray(d), *cfg.lamp_distances_m[i:i + 1])
                     for i, d in enumerate(cfg.lamp_directions_fixture)]
            self._panel = LightPanel(controller, lamps, cfg.body_from_fixture, self.clock)
        return self._panel

    @property
    def station_settings(self) -> Mapping[str, Any]:
        return self.station.settings

    @property
    def lab_field_uT(self) -> np.ndarray | None:
        return self.station.lab_field_uT

    def lab_field(self) -> LabField | None:
        """Only the station's survey: a real bench has no other way to know the field."""
        return station_lab_field(self.station.lab_field_uT)

    def attitude_fixture(self, poses: tuple[Pose, ...]) -> AttitudeFixture:
        return AttitudeFixture(self.panel)  # the technician sets the unit in each pose by hand

    def close(self) -> None:
        if self._panel is not None:
            self._panel.controller.close()
        if self._chamber is not None:
            self._chamber.close()
        self.bus.close()
