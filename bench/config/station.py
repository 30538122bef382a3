"""Station files: how a bench is wired, read from TOML (``--station PATH``).

A station names its I2C transport and port, where the unit's devices sit
(IMU address, multiplexer and channel per face), the light panel
controller's port and lamp table, the lab's magnetic field, limit overrides,
and the procedures' own tables (read by the procedures' readers, which the
command line hands :func:`load_station`). The format is in
``fixtures/stations/README.md``; every key is checked, and an unknown key, a
wrong type or a missing required key is an error naming the key and the file.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from bench.config.chamber import ChamberConfig, read_chamber
from bench.config.light_geometry import check_clearance, read_angular_response, read_distance_m, read_position_m
from bench.config.tomlconfig import Table, load_toml, read_rotation, read_unit_vector
from bench.config.wiring import (
    DEFAULT_IMU_PART,
    DEFAULT_LIGHT_PART,
    DEFAULT_MAGNETOMETER_PART,
    DEFAULT_MAGNETOMETER_PATH,
    FaceWiring,
    UnitWiring,
    magnetometer_path_refusal,
)
from bench.devices.capabilities import Imu, LightSensor, Magnetometer
from bench.devices.parts import part_for
from bench.errors import ConfigError
from drivers.transports import TransportConfigError, TransportSettings, read_transport
from fixtures import DATA_DIR, PROFILES_DIR
from fixtures.profile import Profile, load_profile


@dataclass(frozen=True)
class BusConfig:
    """[bus]: the transport's registered name and the settings that transport read (drivers.transports)."""

    transport: str
    settings: TransportSettings

    @property
    def emulated(self) -> bool:
        return self.settings.emulated

    @property
    def where(self) -> str:
        """The port, channel or profile the transport reaches the unit through."""
        return self.settings.where


@dataclass(frozen=True)
class PanelConfig:
    port: str  # pyserial port or URL, or "emulated"
    body_from_fixture: np.ndarray
    lamp_directions_fixture: tuple[np.ndarray, ...]
    lamp_distances_m: tuple[float, ...] = ()  # from the fixture's centre, per lamp (inf: far); empty: all far


@dataclass(frozen=True)
class Station:
    path: str
    name: str
    operator: str | None
    bus: BusConfig
    unit: UnitWiring
    panel: PanelConfig | None
    limits: dict[str, dict]  # procedure -> {measurement: {unit, low, high}}
    lab_field_uT: np.ndarray | None = None  # [lab] magnetic_field_uT: the surveyed field, fixture frame
    settings: Mapping[str, Any] = field(default_factory=dict)  # a procedure's table name -> what its reader gave
    chamber: ChamberConfig | None = None  # [chamber] (bench.config.chamber); None: the station names none

    @property
    def emulated(self) -> bool:
        return self.bus.emulated

    def emulation_profile(self) -> Profile:
        return load_profile(resolve_profile(self.bus.settings.profile, Path(self.path).parent))


STATIONS_DIR = DATA_DIR / "stations"  # the example station files, installed with the package


def _packaged(value: str | Path, folder: Path, what: str) -> Path:
    """A file the user names: a path that exists, else a packaged file of ``folder`` by its name (``uneven_faces``,
    ``uneven_faces.toml``) or by its path in a checkout (``fixtures/profiles/uneven_faces.toml``, as the README
    writes it), so the same command works from a checkout and from an installed package."""
    path = Path(value)
    if path.exists():
        return path
    in_checkout = path.parent.parts[-2:] == folder.parts[-2:]
    if path.parent == Path(".") or in_checkout:
        for candidate in (folder / path.name, folder / f"{path.name}.toml"):
            if candidate.is_file():
                return candidate
    raise ConfigError(f"the {what} file {path} does not exist, nor is it the name of a packaged {what} "
                      f"({', '.join(packaged_names(folder))}): check the path")


def packaged_names(folder: Path = STATIONS_DIR) -> list[str]:
    """The names the packaged files of ``folder`` go by (the station files by default)."""
    return sorted(p.stem for p in folder.glob("*.toml"))


def station_file(value: str | Path) -> Path:
    """``--station``: a station file's path, or the name of one of the packaged examples (``emulated``)."""
    return _packaged(value, STATIONS_DIR, "station")


def profile_file(value: str | Path) -> Path:
    """``--profile``: an emulation profile's path, or the name of a packaged profile (``uneven_faces``)."""
    return _packaged(value, PROFILES_DIR, "emulation profile")


def resolve_profile(name: str, base: Path) -> Path:
    """A profile path relative to the station file, or the name of a packaged profile."""
    for candidate in (base / name, Path(name), PROFILES_DIR / name, PROFILES_DIR / f"{name}.toml"):
        if candidate.is_file():
            return candidate
    return base / name  # load_profile names it in its error


def _bus(root: Table) -> BusConfig:
    """[bus]: its ``transport`` names the transport, which reads the rest of the table itself."""
    t = root.table("bus", required=True)
    try:
        name, settings = read_transport(t)
    except TransportConfigError as exc:
        raise ConfigError(f"{t.source}: {exc}") from None
    t.done()
    return BusConfig(name, settings)


def _part(t: Table, name: str, capability: type, default: str) -> str:
    """A part key (``imu_part``, a face's ``part``): a registered part of ``capability`` (bench.devices.parts)."""
    part = t.string(name, default)
    part_for(capability, part, f"{t.source}: key '{t.key(name)}'")
    return part


def _stated_response(f: Table) -> tuple[tuple[float, float], ...] | None:
    """A face's angular response as the station states it: (angle_deg, relative) rows, None for the cosine law."""
    table = read_angular_response(f, "angular_response").table()
    return None if table is None else tuple((a, r) for a, r in table)


def _face(f: Table) -> FaceWiring:
    """One [[unit.face]]: where its sensor answers, and where it sits and how it sees light when stated."""
    return FaceWiring(f.string("face", required=True), read_unit_vector(f, "normal_body"),
                      f.integer("mux_channel", required=True, low=0, high=7),
                      _part(f, "part", LightSensor, DEFAULT_LIGHT_PART), read_position_m(f, "position_body_m"),
                      _stated_response(f))


def _unit(root: Table) -> UnitWiring | None:
    if not root.has("unit"):
        return None
    t = root.table("unit")
    faces = t.each("face", _face)
    if len({f.mux_channel for f in faces}) != len(faces):
        raise ConfigError(f"{t.source}: two [[unit.face]] entries share a mux_channel; each needs its own")
    wiring = UnitWiring(t.integer("imu_address", 0x68, low=0x08, high=0x77),
                        t.integer("mux_address", 0x70, low=0x70, high=0x77), tuple(faces),
                        _part(t, "imu_part", Imu, DEFAULT_IMU_PART),
                        _part(t, "magnetometer_part", Magnetometer, DEFAULT_MAGNETOMETER_PART),
                        offset_from_fixture_centre_m=read_position_m(t, "offset_from_fixture_centre_m"),
                        magnetometer_path=_magnetometer_path(t))
    t.done()
    return wiring


def _magnetometer_path(t: Table) -> str:
    """[unit] magnetometer_path: "bypass" (the default) or "i2c-master"."""
    path = t.string("magnetometer_path", DEFAULT_MAGNETOMETER_PATH)
    refusal = magnetometer_path_refusal(f"{t.source}: key '{t.key('magnetometer_path')}'", path)
    if refusal:
        raise ConfigError(refusal)
    return path


def _panel(root: Table) -> PanelConfig | None:
    if not root.has("light_panel"):
        return None
    t = root.table("light_panel")
    lamps = t.each("lamp", lambda lamp: (read_unit_vector(lamp, "direction_fixture"),
                                         read_distance_m(lamp, "distance_m")))
    panel = PanelConfig(t.string("port", required=True), read_rotation(t, "body_from_fixture"),
                        tuple(d for d, _ in lamps), tuple(r for _, r in lamps))
    t.done()
    return panel


def _lab(root: Table) -> np.ndarray | None:
    """[lab] magnetic_field_uT: the lab's surveyed field (µT, fixture frame), a property of the bench."""
    if not root.has("lab"):
        return None
    lab = root.table("lab")
    surveyed = lab.vector("magnetic_field_uT", 3)
    lab.done()
    return None if surveyed is None else np.array(surveyed, dtype=float)


JIG_TABLE = "jig"  # [jig]: the jig's stated accuracy and whether it moves itself, in Station.settings["jig"]


@dataclass(frozen=True)
class JigSetup:
    """What a station says of its jig: each face square to within ± ``face_accuracy_deg`` (its maker's or its
    inspection's figure), which a calibration on it cannot see and states in its error budget; ``automated``:
    a motorised positioner sets the six positions on command (bench.devices.fixture_capabilities.AutomatedJig)."""

    face_accuracy_deg: float | None = None  # None: not stated
    automated: bool = False


def _jig(root: Table, emulated: bool) -> dict[str, JigSetup]:
    """[jig] face_accuracy_deg and automated, when the station has the table; the jig is a fixture of any
    procedure's. Only the emulator has an automated jig's driver so far: a real station saying so is refused."""
    if not root.has(JIG_TABLE):
        return {}
    t = root.table(JIG_TABLE)
    setup = JigSetup(t.number("face_accuracy_deg", None, low=0.0, high=10.0), bool(t.boolean("automated", False)))
    if setup.automated and not emulated:
        raise ConfigError(f"{t.source}: key '{t.key('automated')}' can be true only with bus.transport = "
                          "\"emulated\": the bench has no driver for a real positioner yet (fixtures/stations/"
                          "README.md says what one must provide)")
    t.done()
    return {JIG_TABLE: setup}


SectionReader = Callable[[Table], Any]  # reads a procedure's own table, checks every key, returns its settings


def _sections(root: Table, readers: Mapping[str, SectionReader] | None) -> dict[str, Any]:
    """The procedures' own tables the station has, each read by its procedure's reader."""
    return {name: read(root.table(name)) for name, read in (readers or {}).items() if root.has(name)}


def _limits(root: Table, procedures: Collection[str] | None) -> dict[str, dict]:
    """Limit overrides per procedure (each table checked against the procedure's measurements when it runs);
    a table for a procedure this bench does not know is a mistake in the file."""
    t = root.table("limits")
    out = {}
    for procedure in list(t.data):
        if procedures is not None and procedure not in procedures:
            raise ConfigError(f"{t.source}: key 'limits.{procedure}' names no procedure (known: "
                              f"{', '.join(procedures)})")
        out[procedure] = t.free_table(procedure)
    t.done()
    return out


def load_station(path: str | Path, procedures: Collection[str] | None = None,
                 sections: Mapping[str, SectionReader] | None = None) -> Station:
    """The station file at ``path``, every key checked; ``procedures``: the names its [limits.*] tables may
    use (the command line passes the registry's: the configuration layer knows no procedure itself; None
    leaves the names to be checked when a procedure runs); ``sections``: the procedures' own tables and their
    readers (``procedures.station_sections()``), whose settings end up in ``Station.settings`` (a table no
    reader claims is an unknown key)."""
    data = load_toml(path, "station")
    root = Table(data, path)
    st = root.table("station", required=True)
    name = st.string("name", required=True)
    operator = st.string("operator")
    st.done()
    bus = _bus(root)
    unit = _unit(root)
    panel = _panel(root)
    lab_field_uT = _lab(root)
    chamber = read_chamber(root, bus.emulated)
    settings = {**_sections(root, sections), **_jig(root, bus.emulated)}
    limits = _limits(root, procedures)
    root.done()
    station = Station(str(path), name, operator, bus, unit or UnitWiring(), panel, limits, lab_field_uT, settings,
                      chamber)
    if bus.emulated and unit is None:
        station = replace(station, unit=station.emulation_profile().wiring())
    elif bus.emulated and (not unit.faces or "magnetometer_path" not in data["unit"]):
        # [unit] names addresses or parts; the faces and the magnetometer path it leaves out stay the profile's
        profile = station.emulation_profile().wiring()
        station = replace(station, unit=replace(unit, faces=unit.faces or profile.faces,
                                                magnetometer_path=data["unit"].get("magnetometer_path",
                                                                                   profile.magnetometer_path)))
    if panel is not None:
        check_clearance(path, [f.position_body_m for f in station.unit.faces],
                        station.unit.offset_from_fixture_centre_m, panel.lamp_distances_m)
    if not bus.emulated and panel is not None and panel.port == "emulated":
        raise ConfigError(f"{path}: key 'light_panel.port' can be \"emulated\" only with bus.transport = "
                          "\"emulated\"")
    return station
