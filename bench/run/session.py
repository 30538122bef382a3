"""Assembling a run: on the emulated bench from a profile, or on a station from its station file.

One place for the CLI, the tests and the benchmarks, so they all run a
procedure the same way.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from bench.config.station import Station, UnitWiring
from bench.errors import ConfigError
from bench.run.operator import AutoOperator
from bench.run.runner import RunSetup


@dataclass(frozen=True)
class ProcedureOptions:
    """Procedure options from the command line; each procedure reads the ones it has."""

    capture_seconds: float = 2.0  # six-position
    calibrate_faces: bool = False  # sun-vector
    calibration: tuple[Path, ...] = ()  # sun-vector, attitude-check: calibration.json files ("faces", "magnetometer")
    calibrate_magnetometer: bool = False  # attitude-check: fit the hard iron and write it to calibration.json
    duration_s: float = 10.0  # record
    rate_hz: float = 1000.0  # record: IMU output rate


def replay_metadata(options: ProcedureOptions | None, wiring: UnitWiring) -> dict[str, str]:
    """What a replay needs to build the same procedure again: the options and the unit's wiring, as JSON."""
    opts = options or ProcedureOptions()
    return {
        "options": json.dumps({"capture_seconds": opts.capture_seconds, "calibrate_faces": opts.calibrate_faces,
                               "calibration": [str(p) for p in opts.calibration] or None,
                               "calibrate_magnetometer": opts.calibrate_magnetometer,
                               "duration_s": opts.duration_s, "rate_hz": opts.rate_hz}),
        "wiring": json.dumps({"imu_address": wiring.imu_address, "mux_address": wiring.mux_address,
                              "faces": [{"face": f.name, "normal_body": list(map(float, f.normal_body)),
                                         "mux_channel": f.mux_channel} for f in wiring.faces]}),
    }


def _build(procedure_name: str, options: ProcedureOptions | None, wiring: UnitWiring, bench):
    from procedures import REGISTRY

    if procedure_name not in REGISTRY:
        raise ConfigError(f"unknown procedure '{procedure_name}': choose one of {', '.join(REGISTRY)} "
                          "(see 'bench procedures')")
    _, build = REGISTRY[procedure_name]
    return build(options or ProcedureOptions(), wiring, bench)


def emulated_setup(procedure_name: str, profile, out_root: Path, *, seed: int | None = None, operator=None,
                   script=None, serial: str | None = None, options: ProcedureOptions | None = None,
                   limit_overrides=(), ask_serial=None, wiring: UnitWiring | None = None, station: str = "emulated",
                   attitude_setup=None):
    """(RunSetup, EmulatedBench) for ``procedure_name`` on a fresh emulated bench built from ``profile``.

    The bench is returned too so that tests can reach into the emulated world.
    """
    from fixtures.emulated_bench import build_emulated_bench

    operator = operator or AutoOperator()
    bench = build_emulated_bench(profile, seed=seed, script=script)
    bench.attitude_setup = attitude_setup
    wiring = wiring or profile.wiring()
    procedure, fixture = _build(procedure_name, options, wiring, bench)
    serial = serial or profile.serial or (ask_serial(operator) if ask_serial else "UNKNOWN")
    setup = RunSetup(procedure=procedure, out_root=Path(out_root), serial=serial, station=station,
                     clock=bench.clock, operator=operator, bus=bench.bus, bus_name="emulated", fixture=fixture,
                     emulated=True, limit_overrides=list(limit_overrides),
                     metadata={"profile": str(profile.path), "seed": "" if seed is None else str(seed),
                               **replay_metadata(options, wiring)})
    return setup, bench


def station_limits(station: Station, procedure_name: str) -> list:
    table = station.limits.get(procedure_name)
    return [(table, f"{station.path} [limits.{procedure_name}]")] if table else []


def station_setup(procedure_name: str, station: Station, out_root: Path, *, operator, serial: str | None = None,
                  options: ProcedureOptions | None = None, limit_overrides=(), ask_serial=None, seed=None,
                  script=None):
    """(RunSetup, bench) for a run on the station a station file describes; close the bench afterwards."""
    limits = station_limits(station, procedure_name) + list(limit_overrides)
    if station.emulated:
        return emulated_setup(procedure_name, station.emulation_profile(), out_root, seed=seed, operator=operator,
                              script=script, serial=serial, options=options, limit_overrides=limits,
                              ask_serial=ask_serial, wiring=station.unit, station=station.name,
                              attitude_setup=station.attitude)
    from bench.run.real_bench import RealBench

    bench = RealBench(station)
    try:
        procedure, fixture = _build(procedure_name, options, station.unit, bench)
        serial = serial or (ask_serial(operator) if ask_serial else "UNKNOWN")
    except BaseException:
        bench.close()
        raise
    bus_name = f"{station.bus.transport}:{station.bus.where}"
    setup = RunSetup(procedure=procedure, out_root=Path(out_root), serial=serial, station=station.name,
                     clock=bench.clock, operator=operator, bus=bench.bus, bus_name=bus_name, fixture=fixture,
                     emulated=False, limit_overrides=limits,
                     metadata={"station_file": station.path, "transport": station.bus.transport,
                               "operator": station.operator or "", **replay_metadata(options, station.unit)})
    return setup, bench
