"""``bench check``: probe every device a station names, and say what answered where."""

from __future__ import annotations

from dataclasses import dataclass

from rich.console import Console
from rich.text import Text

from bench.cli.tables import print_table
from bench.config.station import Station
from bench.config.wiring import UnitWiring
from bench.devices.parts import PARTS, REACHED_THROUGH_MASTER, Part, reach_magnetometer
from bench.errors import BenchError
from bench.run.real_bench import RealBench
from bench.text_safety import safe_text
from drivers.chip import DeviceIdentityError
from drivers.i2c import I2CError
from drivers.tca9548a import TCA9548A
from fixtures.emulated_bench import build_emulated_bench


@dataclass(frozen=True)
class CheckRow:
    device: str
    where: str
    answer: str
    ok: bool


def _probe(rows: list[CheckRow], device: str, where: str, probe) -> None:
    try:
        answer = probe()
    except (I2CError, DeviceIdentityError, BenchError) as exc:
        rows.append(CheckRow(device, where, str(exc), False))
    else:
        rows.append(CheckRow(device, where, answer, True))


def _identity_answer(part: Part, identity) -> str:
    return f"{identity.part} ({part.identity_register} 0x{identity.who_am_i:02x})" + (
        f"; {identity.warning}" if identity.warning else "")


def _check_unit(rows: list[CheckRow], bus, clock, unit: UnitWiring) -> None:
    """A row for the IMU, the magnetometer, the multiplexer and each face's sensor, by the parts wired there."""
    imu_part, mag_part = PARTS[unit.imu_part], PARTS[unit.magnetometer_part]
    imu = imu_part.driver(bus, clock, unit.imu_address)
    _probe(rows, imu_part.label, f"0x{unit.imu_address:02x}", lambda: _identity_answer(imu_part, imu_part.probe(imu)))
    address = mag_part.driver(bus, clock).address  # where it answers; constructing a driver moves nothing

    def magnetometer_answer() -> str:
        mag = reach_magnetometer(mag_part, imu, bus, clock, unit.magnetometer_path)
        identity = mag_part.probe(mag)
        facts = f", {mag_part.facts(mag)}" if mag_part.facts is not None else ""
        return f"{identity.part} ({mag_part.identity_register} 0x{identity.who_am_i:02x}{facts})"

    if unit.magnetometer_path == "i2c-master":
        via = f" {REACHED_THROUGH_MASTER}"
    else:
        via = f" via the {imu_part.label} bypass" if mag_part.reach is not None else ""
    _probe(rows, mag_part.label, f"0x{address:02x}{via}", magnetometer_answer)
    if not unit.faces:
        return
    mux = TCA9548A(bus, unit.mux_address)
    _probe(rows, "TCA9548A", f"0x{unit.mux_address:02x}", lambda: f"control byte 0x{mux.read_control():02x}")
    for face in unit.faces:
        part = PARTS[face.part]
        channel = mux.channel(face.mux_channel)
        sensor = part.driver(channel, clock, where=f"face {face.name} ({channel.describe()})")
        _probe(rows, f"{part.label} face {face.name}", channel.describe(),
               lambda s=sensor, p=part: _identity_answer(p, p.probe(s)))
    try:
        mux.select(None)
    except I2CError:
        pass


def check_station(station: Station) -> list[CheckRow]:
    rows: list[CheckRow] = []
    transport = station.bus.transport
    where_bus = station.bus.where
    try:
        if station.emulated:
            bench = build_emulated_bench(station.emulation_profile())
        else:
            bench = RealBench(station)
    except (I2CError, BenchError) as exc:
        return [CheckRow("transport", f"{transport} {where_bus}", str(exc), False)]
    rows.append(CheckRow("transport", f"{transport} {where_bus}", "open", True))
    try:
        _check_unit(rows, bench.bus, bench.clock, station.unit)
        if station.panel is not None or station.emulated:
            def panel_answer() -> str:
                panel = bench.panel
                idn, count = panel.controller.identify(), panel.controller.lamp_count()
                if count != len(panel.lamps):
                    raise BenchError(f"{idn} reports {count} lamps but the configuration lists {len(panel.lamps)}")
                return f"{idn}, {count} lamps"

            where = station.panel.port if station.panel else "emulated"
            _probe(rows, "light panel", where, panel_answer)
    finally:
        bench.close()
    return rows


def print_check(console: Console, rows: list[CheckRow]) -> None:
    # station files and devices are outside text: shown as written, never read as markup or escapes
    print_table(console, "Station check", ("device", "where", "answer", "status"),
                [(r.device, r.where, r.answer, Text("ok", "green") if r.ok else Text("NOT OK", "red")) for r in rows],
                whole_words=False)
    bad = [r for r in rows if not r.ok]
    console.print(safe_text(f"{len(rows) - len(bad)} of {len(rows)} answered as expected."
                            + (f" Not answering: {', '.join(r.device for r in bad)}." if bad else ""),
                            style="bold red" if bad else "bold green"), highlight=False)
