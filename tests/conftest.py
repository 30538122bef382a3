"""Shared helpers: emulated runs in a temporary folder, the worked examples in tests/data."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import procedures
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import DEFAULT_PROFILE
from fixtures.profile import load_profile
from procedures.six_position.descriptor import SixPositionOptions
from procedures.sun_vector.descriptor import SunVectorOptions

DATA = Path(__file__).parent / "data"


def load_vector(name: str) -> dict:
    return json.loads((DATA / name).read_text())


def _profile(profile):
    return load_profile(profile) if isinstance(profile, (str, Path)) else profile


def emulated_run(out: Path, profile=DEFAULT_PROFILE, seed: int = 7, script=None, operator=None,
                 capture_seconds: float = 1.0, limit_overrides=()):
    """A six-position run on the emulated bench (1 s captures to keep the suite quick)."""
    setup, bench = emulated_setup(procedures.get("six-position"), _profile(profile), out, seed=seed, operator=operator,
                                  script=script, options=SixPositionOptions(capture_seconds=capture_seconds),
                                  limit_overrides=limit_overrides)
    return execute(setup), bench


def emulated_sun_run(out: Path, profile=DEFAULT_PROFILE, seed: int = 7, calibrate_faces: bool = False,
                     calibration: Path | None = None, operator=None, bench_hook=None):
    """A sun-vector run on the emulated bench; ``bench_hook`` may alter the bench before it starts."""
    setup, bench = emulated_setup(procedures.get("sun-vector"), _profile(profile), out, seed=seed, operator=operator,
                                  options=SunVectorOptions(calibrate_faces=calibrate_faces,
                                                           calibration=() if calibration is None else (calibration,)))
    if bench_hook is not None:
        bench_hook(bench)
    return execute(setup), bench


@pytest.fixture
def out(tmp_path: Path) -> Path:
    return tmp_path / "runs"


@contextlib.contextmanager
def small_tmpfs(where: Path, options: str):
    """A tmpfs mounted at ``where`` (``options`` such as "size=64k" or "ro,size=64k") for the duration: a real
    full or read-only disk. Skips, saying why, where mounting needs a root it does not have."""
    where.mkdir(parents=True, exist_ok=True)
    if sys.platform != "linux" or os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a small tmpfs needs root on Linux with mount(8); the injected disk errors cover the rest")
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(where)], capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"mounting a tmpfs is not permitted here ({done.stderr.strip()})")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)


# Two processes over paced ptys: tens of seconds each, in wall-clock time and mostly waiting on the links. They
# run one after another in one worker (pytest-xdist's loadgroup), first, while the other workers take the
# CPU-bound tests: two of them at once on two cores made four processes racing the links' pace.
REAL_TIME = ("test_over_real_links.py", "test_hands_on_a_served_emulator.py", "test_chamber_over_a_pty.py")
REAL_TIME_GROUP = "real-time"
SHARED_SCOPES = ("module", "class")  # a fixture made once for the tests of a module (a run of minutes, say)


def xdist_group_of(item) -> str | None:
    """The worker group a test belongs to: the real-time one; else its module's, when it uses a fixture of
    module (or class) scope, so that the fixture is made once rather than once in every worker that runs one of
    its tests; else none (any worker)."""
    if item.path.name in REAL_TIME:
        return REAL_TIME_GROUP
    info = getattr(item, "_fixtureinfo", None)
    definitions = info.name2fixturedefs.values() if info is not None else ()
    if any(d.scope in SHARED_SCOPES for defs in definitions for d in defs):
        return item.nodeid.split("::", 1)[0]
    return None


def pytest_collection_modifyitems(config, items):
    """Each test in its worker group (xdist_group_of), and the order of the run: the real-time group first, so
    that it overlaps the CPU-bound tests instead of finishing the run alone, then the other groups (the modules
    whose shared fixtures are runs of their own: long units, better started early than left for the end), then
    the rest, each in its collection order (with --no-loadscope-reorder, pyproject.toml, xdist keeps it)."""
    rank = {}
    for item in items:
        group = xdist_group_of(item)
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))
        rank[item.nodeid] = 0 if group == REAL_TIME_GROUP else 1 if group is not None else 2
    items.sort(key=lambda item: rank[item.nodeid])
