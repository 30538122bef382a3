"""``bench check``: probe every device a station names, and say what answered where."""

from __future__ import annotations

from dataclasses import dataclass

from rich.console import Console
from rich.table import Table

from bench.config.station import Station
from bench.errors import BenchError
from bench.text_safety import safe_text
from drivers.ak8963 import AK8963
from drivers.chip import DeviceIdentityError
from drivers.i2c import I2CError
from drivers.mpu9250 import MPU9250
from drivers.tca9548a import TCA9548A
from drivers.tcs34725 import TCS34725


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


def check_station(station: Station) -> list[CheckRow]:
    rows: list[CheckRow] = []
    transport = station.bus.transport
    where_bus = station.bus.where
    try:
        if station.emulated:
            from fixtures.emulated_bench import build_emulated_bench

            bench = build_emulated_bench(station.emulation_profile())
        else:
            from bench.run.real_bench import RealBench

            bench = RealBench(station)
    except (I2CError, BenchError) as exc:
        return [CheckRow("transport", f"{transport} {where_bus}", str(exc), False)]
    rows.append(CheckRow("transport", f"{transport} {where_bus}", "open", True))
    try:
        bus, clock, unit = bench.bus, bench.clock, station.unit
        imu = MPU9250(bus, clock, unit.imu_address)

        def imu_answer() -> str:
            identity = imu.probe()
            return f"{identity.part} (WHO_AM_I 0x{identity.who_am_i:02x})" + (
                f"; {identity.warning}" if identity.warning else "")

        _probe(rows, "MPU-9250", f"0x{unit.imu_address:02x}", imu_answer)

        def magnetometer_answer() -> str:
            imu.enable_bypass()
            mag = AK8963(bus, clock)
            identity = mag.probe()
            asa = mag.read_sensitivity_adjustment()
            return f"{identity.part} (WIA 0x{identity.who_am_i:02x}, ASA {asa[0]} {asa[1]} {asa[2]})"

        _probe(rows, "AK8963", "0x0c via the MPU-9250 bypass", magnetometer_answer)
        if unit.faces:
            mux = TCA9548A(bus, unit.mux_address)
            _probe(rows, "TCA9548A", f"0x{unit.mux_address:02x}", lambda: f"control byte 0x{mux.read_control():02x}")
            for face in unit.faces:
                channel = mux.channel(face.mux_channel)
                sensor = TCS34725(channel, clock, where=f"face {face.name} ({channel.describe()})")
                def sensor_answer(s=sensor) -> str:
                    identity = s.probe()
                    return f"{identity.part} (ID 0x{identity.who_am_i:02x})"

                _probe(rows, f"TCS34725 face {face.name}", channel.describe(), sensor_answer)
            try:
                mux.select(None)
            except I2CError:
                pass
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
        close = getattr(bench, "close", None)
        if close is not None:
            close()
    return rows


def print_check(console: Console, rows: list[CheckRow]) -> None:
    table = Table(title="Station check", title_justify="left")
    for column in ("device", "where", "answer", "status"):
        table.add_column(column)
    for r in rows:
        # station files and devices are outside text: shown as written, never read as markup or escapes
        table.add_row(safe_text(r.device), safe_text(r.where), safe_text(r.answer),
                      "[green]ok[/green]" if r.ok else "[red]NOT OK[/red]")
    console.print(table)
    bad = [r for r in rows if not r.ok]
    console.print(safe_text(f"{len(rows) - len(bad)} of {len(rows)} answered as expected."
                            + (f" Not answering: {', '.join(r.device for r in bad)}." if bad else ""),
                            style="bold red" if bad else "bold green"), highlight=False)
