"""Assembling a run on the emulated bench: one place for the CLI, the tests and the benchmarks."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from bench.errors import ConfigError
from bench.operator import AutoOperator
from bench.runner import RunSetup


@dataclass(frozen=True)
class ProcedureOptions:
    """Procedure options from the command line; each procedure reads the ones it has."""

    capture_seconds: float = 2.0  # six-position
    calibrate_faces: bool = False  # sun-vector
    calibration: Path | None = None  # sun-vector: a calibration.json with "faces"


def emulated_setup(procedure_name: str, profile, out_root: Path, *, seed: int | None = None, operator=None,
                   script=None, serial: str | None = None, options: ProcedureOptions | None = None,
                   limit_overrides=(), ask_serial=None):
    """(RunSetup, EmulatedBench) for ``procedure_name`` on a fresh emulated bench built from ``profile``.

    The bench is returned too so that tests can reach into the emulated world.
    """
    from fixtures.emulated_bench import build_emulated_bench
    from procedures import REGISTRY

    if procedure_name not in REGISTRY:
        raise ConfigError(f"unknown procedure '{procedure_name}': choose one of {', '.join(REGISTRY)} "
                          "(see 'bench procedures')")
    operator = operator or AutoOperator()
    bench = build_emulated_bench(profile, seed=seed, script=script)
    _, build = REGISTRY[procedure_name]
    procedure, fixture = build(options or ProcedureOptions(), profile, bench)
    serial = serial or profile.serial or (ask_serial(operator) if ask_serial else "UNKNOWN")
    setup = RunSetup(procedure=procedure, out_root=Path(out_root), serial=serial, station="emulated",
                     clock=bench.clock, operator=operator, bus=bench.bus, bus_name="emulated", fixture=fixture,
                     emulated=True, limit_overrides=list(limit_overrides),
                     metadata={"profile": str(profile.path), "seed": "" if seed is None else str(seed)})
    return setup, bench
