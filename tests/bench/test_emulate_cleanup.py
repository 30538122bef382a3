"""``bench emulate`` leaves the process as it found it: its SIGTERM handler and gc.freeze() are undone however
the serving ends, and the station file it writes is one the bench reads back."""

from __future__ import annotations

import gc
import io
import os
import signal

import pytest

import bench.cli.emulate as emulate
from bench.config.station import load_station
from fixtures import DEFAULT_PROFILE
from fixtures.profile import load_profile


def commands(text: str):
    """A selectable stdin holding ``text``."""
    read, write = os.pipe()
    os.write(write, text.encode())
    os.close(write)
    return os.fdopen(read, "r")


def own_handler(signum, frame):  # stands for whatever handler the caller had
    raise AssertionError("not to be called")


@pytest.fixture
def caller_handler():
    before = signal.signal(signal.SIGTERM, own_handler)
    gc.unfreeze()
    yield
    signal.signal(signal.SIGTERM, before)


def run(tmp_path, stdin, serve=("buspirate", "light-panel")):
    out = io.StringIO()
    station = tmp_path / "station.toml"
    code = emulate.run_emulator(load_profile(DEFAULT_PROFILE), list(serve), 1, station, 0.0, 0.0, 0.0, None,
                                out=out, stdin=stdin)
    return code, out.getvalue(), station


def test_quitting_restores_the_callers_sigterm_handler_and_unfreezes_the_heap(tmp_path, caller_handler):
    with commands("status\nquit\n") as stdin:
        code, out, station = run(tmp_path, stdin)
    assert code == 0 and "ready" in out and "ok quit" in out
    assert signal.getsignal(signal.SIGTERM) is own_handler and gc.get_freeze_count() == 0
    written = load_station(station)  # the station file it wrote reads back, naming what it served
    assert written.bus.transport == "buspirate" and written.bus.where.startswith("/dev/")
    assert written.panel is not None and not written.emulated


def test_a_failure_while_serving_still_restores_both(tmp_path, caller_handler, monkeypatch):
    seen = {}

    class BrokenConsole:
        quit = False

        def __init__(self, *args):
            pass

        def execute(self, line):
            seen["handler"] = signal.getsignal(signal.SIGTERM)
            seen["frozen"] = gc.get_freeze_count()
            raise RuntimeError("console broke")

    monkeypatch.setattr(emulate, "EmulatorConsole", BrokenConsole)
    with commands("status\n") as stdin, pytest.raises(RuntimeError, match="console broke"):
        run(tmp_path, stdin, serve=("slcan",))
    assert seen["handler"] is not own_handler and seen["frozen"] > 0  # while serving: its own handler, frozen
    assert signal.getsignal(signal.SIGTERM) is own_handler and gc.get_freeze_count() == 0


def test_a_sigterm_while_serving_ends_it_and_gives_the_handler_back(tmp_path, caller_handler, monkeypatch):
    real_console = emulate.EmulatorConsole

    class SignallingConsole(real_console):
        def execute(self, line):
            os.kill(os.getpid(), signal.SIGTERM)  # handled by the emulator's own handler: it stops serving
            return super().execute(line)

    monkeypatch.setattr(emulate, "EmulatorConsole", SignallingConsole)
    with commands("status\n") as stdin:
        code, out, _ = run(tmp_path, stdin, serve=("light-panel",))
    assert code == 0 and "ready" in out
    assert signal.getsignal(signal.SIGTERM) is own_handler and gc.get_freeze_count() == 0
