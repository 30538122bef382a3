"""A disk that fills during a run: an ERROR named as such, never a bug, never a truncated or lying file.

Whatever moment the disk fills, the run log is finished or recoverable, no
output is left half written (a calibration file is whole or absent), no
traceback.txt is written (a full disk is not a bug), and a result.json that
is there says what the exit code says. Tested by injection everywhere, and on
real small file systems where mounting is allowed.
"""

from __future__ import annotations

import errno
import io
import json
import os
import pathlib
import subprocess
import sys
from pathlib import Path

import pytest

from bench.cli.app import main
from bench.log.runlog import RunLog
from bench.log.schema import PROCEDURE_EVENT
from bench.run.clock import VirtualClock
from bench.safe_files import OutputError, output_error
from tests.conftest import small_tmpfs

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "COLUMNS": "200", "PYTHONPATH": str(ROOT)}
RUN = ["run", "six-position", "--emulate", "--auto", "--seed", "1", "--quiet"]


class DiskFillsAfter(io.FileIO):
    """A file on a disk with ``budget`` bytes free: the write that needs more gets what fits, then ENOSPC."""

    def __init__(self, path, budget: int):
        super().__init__(path, "w")
        self.left = budget

    def write(self, data) -> int:
        if self.left <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        written = super().write(memoryview(data)[:self.left])
        self.left -= written
        return written


@pytest.fixture
def log_disk_budget(monkeypatch):
    """Make every run.mcap opened for writing sit on a disk with this many bytes free."""
    budget = {"bytes": 0}
    real_open = pathlib.Path.open

    def open_(self, mode="r", *args, **kwargs):
        if self.name == "run.mcap" and mode == "wb":
            return io.BufferedWriter(DiskFillsAfter(self, budget["bytes"]))
        return real_open(self, mode, *args, **kwargs)

    monkeypatch.setattr(pathlib.Path, "open", open_)
    return budget


def only_run(out: Path) -> Path:
    (folder,) = [p for p in out.iterdir() if p.is_dir()]
    return folder


def assert_no_half_files(folder: Path) -> None:
    names = sorted(p.name for p in folder.iterdir())
    assert "traceback.txt" not in names
    assert not [n for n in names if n.startswith(".")], names  # no temporary file left behind
    for name in names:
        if name != "run.mcap":
            assert (folder / name).stat().st_size > 0, name
    if "calibration.h" in names:
        assert (folder / "calibration.h").read_text().rstrip().endswith("#endif /* ADCS_BENCH_CALIBRATION_H */")
    if "calibration.json" in names:
        json.loads((folder / "calibration.json").read_text())


def test_a_log_on_a_disk_that_fills_stops_with_a_sentence_and_stays_recoverable(tmp_path, log_disk_budget):
    log_disk_budget["bytes"] = 2_000
    clock = VirtualClock(0.0)
    log = RunLog(tmp_path / "run.mcap", clock, {"procedure": "p"})
    with pytest.raises(OutputError) as info:
        for _ in range(10_000):
            clock.sleep(0.01)
            log.write(PROCEDURE_EVENT, {"time": clock.now(), "step": "s", "event": "e", "message": "m" * 50})
    assert "no space left on the device holding" in str(info.value) and "run.mcap" in str(info.value)
    assert "bench log recover" in str(info.value)
    assert log.failure is info.value
    log.write(PROCEDURE_EVENT, {"time": 1.0, "step": "s", "event": "e", "message": "after"})  # ignored, no raise
    log.close({"outcome": "ERROR"})
    assert main(["log", "recover", str(tmp_path / "run.mcap"), "-o", str(tmp_path / "saved.mcap")]) == 0


def test_a_disk_that_fills_during_the_run_ends_it_as_an_error_named_as_such(tmp_path, log_disk_budget, capsys):
    log_disk_budget["bytes"] = 300_000  # a few seconds of the run
    code = main(RUN + ["--capture-seconds", "1", "--out", str(tmp_path / "runs")])
    out = capsys.readouterr()
    assert code == 3
    assert "no space left on the device holding" in out.out + out.err and "internal error" not in out.out + out.err
    folder = only_run(tmp_path / "runs")
    assert_no_half_files(folder)
    result = json.loads((folder / "result.json").read_text())  # only the log's disk was full here
    assert result["outcome"] == "ERROR" and "no space left" in result["error"] and "run.mcap" in result["error"]
    assert main(["log", "recover", str(folder / "run.mcap"), "-o", str(tmp_path / "saved.mcap")]) == 0


def test_a_disk_that_fills_while_the_reports_are_written_withdraws_the_verdict_file(tmp_path, monkeypatch, capsys):
    import bench.reports

    real_write = bench.reports.write_text_atomic

    def write(target, text, **options):
        if Path(target).name == "calibration.h":
            raise output_error(OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)), Path(target))
        return real_write(target, text, **options)

    monkeypatch.setattr(bench.reports, "write_text_atomic", write)
    code = main(RUN + ["--capture-seconds", "1", "--out", str(tmp_path / "runs")])
    err = capsys.readouterr().err
    assert code == 3 and "no space left" in err and "calibration.h" in err
    folder = only_run(tmp_path / "runs")
    assert not (folder / "result.json").exists()  # it said PASS: absent rather than contradicting exit 3
    assert not (folder / "calibration.h").exists()
    assert_no_half_files(folder)
    assert main(["log", "verify", str(folder / "run.mcap")]) == 0  # the log is finished and whole


def test_a_bug_on_a_full_disk_leaves_no_empty_traceback(tmp_path, monkeypatch, capsys):
    import bench.run.runner
    from procedures.six_position.procedure import SixPositionCalibration

    def broken(self, ctx):
        raise RuntimeError("a bench bug")

    def full(target, text, **options):
        raise output_error(OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)), Path(target))

    monkeypatch.setattr(SixPositionCalibration, "connect", broken)
    monkeypatch.setattr(bench.run.runner, "write_text_atomic", full)
    code = main(RUN + ["--capture-seconds", "1", "--out", str(tmp_path / "runs")])
    assert code == 3 and "a bench bug" in capsys.readouterr().out
    assert not (only_run(tmp_path / "runs") / "traceback.txt").exists()


@pytest.mark.parametrize("size", ["1m", "1760k"])  # 1760k: the log (1.70 MB) fits, the reports do not
def test_a_run_on_a_really_full_file_system(tmp_path, size):
    disk = tmp_path / "disk"
    with small_tmpfs(disk, f"size={size}"):
        proc = subprocess.run([sys.executable, "-m", "bench", *RUN, "--out", str(disk / "runs")], cwd=tmp_path,
                              env=ENV, capture_output=True, text=True, timeout=300)
        said = proc.stdout + proc.stderr
        assert proc.returncode == 3, said
        assert "no space left on the device holding" in said
        assert "internal error" not in said and "Traceback" not in said
        folder = only_run(disk / "runs")
        assert_no_half_files(folder)
        if (folder / "result.json").exists():
            assert json.loads((folder / "result.json").read_text())["outcome"] == "ERROR"
        log = str(folder / "run.mcap")
        verified = subprocess.run([sys.executable, "-m", "bench", "log", "verify", log], env=ENV,
                                  capture_output=True, text=True, timeout=120)
        if verified.returncode != 0:  # not finished: then every record that reached the disk can be saved
            saved = subprocess.run([sys.executable, "-m", "bench", "log", "recover", log, "-o",
                                    str(tmp_path / "saved.mcap")], env=ENV, capture_output=True, text=True,
                                   timeout=120)
            assert saved.returncode == 0, saved.stdout + saved.stderr


def test_a_log_that_cannot_even_be_created_says_so_without_promising_a_recovery(tmp_path, monkeypatch):
    real_open = pathlib.Path.open

    def open_(self, mode="r", *args, **kwargs):
        if self.name == "run.mcap" and mode == "wb":  # no free inode: the file cannot be created
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self))
        return real_open(self, mode, *args, **kwargs)

    monkeypatch.setattr(pathlib.Path, "open", open_)
    with pytest.raises(OutputError) as info:
        RunLog(tmp_path / "run.mcap", VirtualClock(0.0), {"procedure": "p"})
    assert "no space left" in str(info.value) and "recover" not in str(info.value)
    assert not (tmp_path / "run.mcap").exists()


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full, a device that is always full")
@pytest.mark.parametrize("stream", ["1", "2"])
def test_a_full_device_behind_stdout_or_stderr_is_named_as_such(tmp_path, stream):
    # a disk error without a file name comes from the standard streams (every file the bench writes is
    # named): it once read "no space left on the device holding . while writing ?"
    proc = subprocess.run(["sh", "-c", f'exec "$0" -m bench "$@" {stream}>/dev/full', sys.executable, *RUN,
                           "--capture-seconds", "1", "--out", "runs"], cwd=tmp_path, env=ENV, capture_output=True,
                          text=True, timeout=300)
    said = proc.stdout + proc.stderr + (only_run(tmp_path / "runs") / "result.json").read_text()
    assert "holding ." not in said and "writing ?" not in said
    if proc.returncode == 3:
        assert "no space left on the device behind standard output or standard error" in said
    else:  # nothing reached the full stream (stderr is written only when something goes wrong)
        assert proc.returncode == 0 and stream == "2"
