"""Shared helpers: an emulated six-position run in a temporary folder."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bench.operator import AutoOperator
from bench.runner import RunSetup, execute
from fixtures import DEFAULT_PROFILE, PROFILES_DIR
from fixtures.emulated_bench import build_emulated_bench
from fixtures.profile import load_profile, parse_profile
from fixtures.six_position_jig import OperatorScript
from procedures.six_position import SixPositionCalibration

DATA = Path(__file__).parent / "data"


def load_vector(name: str) -> dict:
    return json.loads((DATA / name).read_text())


def emulated_run(out: Path, profile=DEFAULT_PROFILE, seed: int = 7, script: OperatorScript | None = None,
                 operator=None, capture_seconds: float = 1.0, limit_overrides=()):
    prof = load_profile(profile) if isinstance(profile, (str, Path)) else profile
    bench = build_emulated_bench(prof, seed=seed, script=script)
    setup = RunSetup(procedure=SixPositionCalibration(capture_seconds=capture_seconds), out_root=out,
                     serial=prof.serial or "TEST", station="emulated", clock=bench.clock,
                     operator=operator or AutoOperator(), bus=bench.bus, bus_name="emulated", fixture=bench.jig,
                     emulated=True, limit_overrides=list(limit_overrides))
    return execute(setup), bench


@pytest.fixture
def out(tmp_path: Path) -> Path:
    return tmp_path / "runs"


__all__ = ["DATA", "PROFILES_DIR", "emulated_run", "load_vector", "parse_profile"]


def emulated_sun_run(out: Path, profile=DEFAULT_PROFILE, seed: int = 7, calibrate_faces: bool = False,
                     responsivities=None, operator=None, bench_hook=None):
    from procedures.sun_vector import FaceSpec, SunVectorTest

    prof = load_profile(profile) if isinstance(profile, (str, Path)) else profile
    bench = build_emulated_bench(prof, seed=seed)
    if bench_hook is not None:
        bench_hook(bench)
    faces = [FaceSpec(f.face, f.normal_body, f.mux_channel) for f in prof.faces]
    procedure = SunVectorTest(faces, bench.panel.lamps, prof.mux_address, responsivities, calibrate_faces)
    setup = RunSetup(procedure=procedure, out_root=out, serial=prof.serial or "TEST", station="emulated",
                     clock=bench.clock, operator=operator or AutoOperator(), bus=bench.bus, bus_name="emulated",
                     fixture=bench.panel, emulated=True)
    return execute(setup), bench
