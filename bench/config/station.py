"""Station files: how a bench is wired, read from TOML (``--station PATH``).

A station names its I2C transport and port, where the unit's devices sit
(IMU address, multiplexer and channel per face), the light panel
controller's port and lamp table, and limit overrides. The format is in
``fixtures/stations/README.md``; every key is checked, and an unknown key, a
wrong type or a missing required key is an error naming the key and the file.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bench.config.tomlconfig import Table, load_toml
from bench.config.wiring import (
    DEFAULT_IMU_PART,
    DEFAULT_LIGHT_PART,
    DEFAULT_MAGNETOMETER_PART,
    FaceWiring,
    UnitWiring,
)
from bench.devices.capabilities import Imu, LightSensor, Magnetometer
from bench.devices.parts import part_for
from bench.errors import ConfigError
from fixtures import PROFILES_DIR
from fixtures.attitude_fixture import POSE_NAME, AttitudeCheckSetup, Pose
from fixtures.profile import Profile, load_profile, read_rotation, read_unit_vector

TRANSPORTS = ("emulated", "linux-i2c", "buspirate", "can")


@dataclass(frozen=True)
class BusConfig:
    transport: str
    port: str = ""  # linux-i2c device, Bus Pirate port or URL
    speed_khz: int = 400
    pullups: bool = True
    power: bool = True
    interface: str = ""  # can: python-can interface name
    channel: str = ""  # can: python-can channel
    bitrate: int = 500_000
    node_id: int = 0x10
    options: dict = field(default_factory=dict)  # can: extra python-can keyword arguments
    profile: str = ""  # emulated: the emulation profile


@dataclass(frozen=True)
class PanelConfig:
    port: str  # pyserial port or URL, or "emulated"
    body_from_fixture: np.ndarray
    lamp_directions_fixture: tuple[np.ndarray, ...]


@dataclass(frozen=True)
class Station:
    path: str
    name: str
    operator: str | None
    bus: BusConfig
    unit: UnitWiring
    panel: PanelConfig | None
    limits: dict[str, dict]  # procedure -> {measurement: {unit, low, high}}
    attitude: AttitudeCheckSetup = AttitudeCheckSetup()

    @property
    def emulated(self) -> bool:
        return self.bus.transport == "emulated"

    def emulation_profile(self) -> Profile:
        return load_profile(resolve_profile(self.bus.profile, Path(self.path).parent))


def resolve_profile(name: str, base: Path) -> Path:
    """A profile path relative to the station file, or the name of a packaged profile."""
    for candidate in (base / name, Path(name), PROFILES_DIR / name, PROFILES_DIR / f"{name}.toml"):
        if candidate.is_file():
            return candidate
    return base / name  # load_profile names it in its error


def _bus(root: Table) -> BusConfig:
    t = root.table("bus", required=True)
    transport = t.string("transport", required=True)
    if transport not in TRANSPORTS:
        raise ConfigError(f"{t.source}: key 'bus.transport' must be one of {', '.join(TRANSPORTS)}, "
                          f"not {transport!r}")
    kwargs: dict = {"transport": transport}
    if transport == "emulated":
        kwargs["profile"] = t.string("profile", "default.toml")
    elif transport in ("linux-i2c", "buspirate"):
        kwargs["port"] = t.string("port", required=True)
        if transport == "buspirate":
            speed = t.integer("speed_khz", 400)
            if speed not in (5, 50, 100, 400):
                raise ConfigError(f"{t.source}: key 'bus.speed_khz' must be 5, 50, 100 or 400, not {speed}")
            kwargs.update(speed_khz=speed, pullups=t.boolean("pullups", True), power=t.boolean("power", True))
    else:
        kwargs.update(interface=t.string("interface", required=True), channel=t.string("channel", required=True),
                      bitrate=t.integer("bitrate", 500_000, low=10_000, high=1_000_000),
                      node_id=t.integer("node_id", 0x10, low=1, high=0x7F))
        kwargs["options"] = _can_options(t)
    t.done()
    return BusConfig(**kwargs)


CAN_NAMED_KEYS = ("interface", "channel", "bitrate", "node_id")  # set in [bus]; python-can takes them once


def _can_options(bus: Table) -> dict:
    """[bus.options]: passed to python-can as they are, except the keys [bus] itself sets (given twice they
    would reach python-can as a duplicate argument), and only plain values."""
    options = bus.free_table("options")
    for name, value in options.items():
        if name in CAN_NAMED_KEYS:
            raise ConfigError(f"{bus.source}: key 'bus.options.{name}' repeats 'bus.{name}': set it once, in [bus]")
        if isinstance(value, (dict, list)) or not isinstance(value, (str, int, float, bool)):
            raise ConfigError(f"{bus.source}: key 'bus.options.{name}' must be a string, number or true/false, "
                              f"not {value!r}")
    return options


def _part(t: Table, name: str, capability: type, default: str) -> str:
    """A part key (``imu_part``, a face's ``part``): a registered part of ``capability`` (bench.devices.parts)."""
    part = t.string(name, default)
    part_for(capability, part, f"{t.source}: key '{t.key(name)}'")
    return part


def _unit(root: Table) -> UnitWiring | None:
    if not root.has("unit"):
        return None
    t = root.table("unit")
    faces = []
    for f in t.tables("face"):
        faces.append(FaceWiring(f.string("face", required=True), read_unit_vector(f, "normal_body"),
                                f.integer("mux_channel", required=True, low=0, high=7),
                                _part(f, "part", LightSensor, DEFAULT_LIGHT_PART)))
        f.done()
    if len({f.mux_channel for f in faces}) != len(faces):
        raise ConfigError(f"{t.source}: two [[unit.face]] entries share a mux_channel; each needs its own")
    wiring = UnitWiring(t.integer("imu_address", 0x68, low=0x08, high=0x77),
                        t.integer("mux_address", 0x70, low=0x70, high=0x77), tuple(faces),
                        _part(t, "imu_part", Imu, DEFAULT_IMU_PART),
                        _part(t, "magnetometer_part", Magnetometer, DEFAULT_MAGNETOMETER_PART))
    t.done()
    return wiring


def _panel(root: Table) -> PanelConfig | None:
    if not root.has("light_panel"):
        return None
    t = root.table("light_panel")
    lamps = []
    for lamp in t.tables("lamp"):
        lamps.append(read_unit_vector(lamp, "direction_fixture"))
        lamp.done()
    panel = PanelConfig(t.string("port", required=True), read_rotation(t, "body_from_fixture"), tuple(lamps))
    t.done()
    return panel


def _attitude(root: Table) -> AttitudeCheckSetup:
    """[lab] magnetic_field_uT and [attitude_check] (lamp, poses): what the attitude check needs to know."""
    field = None
    if root.has("lab"):
        lab = root.table("lab")
        field = lab.vector("magnetic_field_uT", 3)
        lab.done()
    lamp, poses = None, []
    if root.has("attitude_check"):
        t = root.table("attitude_check")
        lamp = t.integer("lamp", None, low=0) if t.has("lamp") else None
        for p in t.tables("pose"):
            name = p.string("name", required=True)
            if not POSE_NAME.match(name):
                raise ConfigError(f"{p.source}: key '{p.key('name')}' = {name!r} must be 1 to 32 letters, digits, "
                                  "'-' or '_' (it becomes part of a measurement name)")
            poses.append(Pose(name, p.string("description", f"in pose {name}"), read_rotation(p, "body_from_fixture")))
            p.done()
        t.done()
        if len({p.name for p in poses}) != len(poses):
            raise ConfigError(f"{t.source}: two [[attitude_check.pose]] entries share a name; each needs its own")
    return AttitudeCheckSetup(None if field is None else np.array(field, dtype=float), lamp, tuple(poses))


def _limits(root: Table) -> dict[str, dict]:
    """Limit overrides per procedure, checked against the procedure's measurements when it runs."""
    from procedures import REGISTRY

    t = root.table("limits")
    out = {}
    for procedure in list(t.data):
        if procedure not in REGISTRY:
            raise ConfigError(f"{t.source}: key 'limits.{procedure}' names no procedure (known: "
                              f"{', '.join(REGISTRY)})")
        out[procedure] = t.free_table(procedure)
    t.done()
    return out


def load_station(path: str | Path) -> Station:
    data = load_toml(path, "station")
    root = Table(data, path)
    st = root.table("station", required=True)
    name = st.string("name", required=True)
    operator = st.string("operator")
    st.done()
    bus = _bus(root)
    unit = _unit(root)
    panel = _panel(root)
    attitude = _attitude(root)
    limits = _limits(root)
    root.done()
    station = Station(str(path), name, operator, bus, unit or UnitWiring(), panel, limits, attitude)
    if bus.transport == "emulated" and unit is None:
        station = Station(str(path), name, operator, bus, UnitWiring.from_profile(station.emulation_profile()),
                          panel, limits, attitude)
    if bus.transport != "emulated" and panel is not None and panel.port == "emulated":
        raise ConfigError(f"{path}: key 'light_panel.port' can be \"emulated\" only with bus.transport = "
                          "\"emulated\"")
    return station
