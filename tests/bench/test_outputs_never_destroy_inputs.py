"""bench log commands never write over the log they read, nor through a link planted in a run folder."""

import os
import re
import shutil
from pathlib import Path

import pytest

from bench.cli.app import main
from bench.cli.log_commands import plot_file_name
from bench.errors import EXIT_ERROR, EXIT_USAGE
from tests.conftest import emulated_run, small_tmpfs


@pytest.fixture(scope="module")
def pristine(tmp_path_factory) -> Path:
    result, _ = emulated_run(tmp_path_factory.mktemp("pristine"), seed=5, capture_seconds=0.2)
    return result.run_dir


@pytest.fixture
def run_dir(pristine, tmp_path) -> Path:
    """A copy of the run folder for one test to attack."""
    return Path(shutil.copytree(pristine, tmp_path / pristine.name))


def export(log: Path, out: Path) -> int:
    return main(["log", "export", str(log), "--topic", "/measurement", "-o", str(out)])


@pytest.mark.parametrize("how", ["the log itself", "a symbolic link", "a hard link"])
def test_export_refuses_an_output_that_is_the_log_and_leaves_it_whole(run_dir, tmp_path, capsys, how):
    log = run_dir / "run.mcap"
    before = log.read_bytes()
    out = {"the log itself": log, "a symbolic link": tmp_path / "link.csv", "a hard link": tmp_path / "hard.csv"}[how]
    if how == "a symbolic link":
        out.symlink_to(log)
    elif how == "a hard link":
        os.link(log, out)
    assert export(log, out) == EXIT_USAGE
    err = capsys.readouterr().err
    assert f"-o {out} is the same file as the input {log}" in err and err.count("\n") == 1
    assert log.read_bytes() == before
    assert main(["log", "verify", str(log)]) == 0


def test_plot_refuses_the_log_as_its_output(run_dir, capsys):
    log = run_dir / "run.mcap"
    before = log.read_bytes()
    code = main(["log", "plot", str(log), "--topic", "/measurement", "--field", "value", "-o", str(log)])
    assert code == EXIT_USAGE and "is the same file as the input" in capsys.readouterr().err
    assert log.read_bytes() == before


def test_recover_refuses_a_hard_link_to_the_damaged_log(run_dir, capsys):
    log = run_dir / "run.mcap"
    before = log.read_bytes()
    os.link(log, run_dir / "recovered.mcap")
    assert main(["log", "recover", str(log), "-o", str(run_dir / "recovered.mcap")]) == EXIT_USAGE
    assert "a hard link to it" in capsys.readouterr().err
    assert log.read_bytes() == before


def test_report_never_follows_a_link_planted_in_the_run_folder(run_dir, tmp_path, capsys):
    victim = tmp_path / "victim.txt"
    victim.write_text("someone else's file\n")
    (run_dir / "report.html").unlink()
    (run_dir / "report.html").symlink_to(victim)
    before = {p.name: p.read_bytes() for p in run_dir.iterdir() if not p.is_symlink()}
    assert main(["log", "report", str(run_dir / "run.mcap")]) == EXIT_ERROR
    assert "report.html: it is a symbolic link" in capsys.readouterr().err
    assert victim.read_text() == "someone else's file\n"
    assert {p.name: p.read_bytes() for p in run_dir.iterdir() if not p.is_symlink()} == before  # nothing half-done


def test_report_never_writes_over_the_log_through_a_hard_link(run_dir, capsys):
    log = run_dir / "run.mcap"
    before = log.read_bytes()
    (run_dir / "junit.xml").unlink()
    os.link(log, run_dir / "junit.xml")
    assert main(["log", "report", str(log)]) == EXIT_USAGE
    assert f"the report file {run_dir / 'junit.xml'} is the same file as the input {log}" in capsys.readouterr().err
    assert log.read_bytes() == before


def test_report_rewrites_the_files_of_a_clean_folder_atomically(run_dir, pristine):
    (run_dir / "calibration.h").write_text("/* truncated")
    assert main(["log", "report", str(run_dir / "run.mcap")]) == 0
    assert (run_dir / "calibration.h").read_text() == (pristine / "calibration.h").read_text()
    assert not [p for p in run_dir.iterdir() if p.name.endswith(".tmp")]


def test_the_default_plot_name_cannot_leave_the_log_folder():
    assert plot_file_name("/imu/sample", "accel_g.2") == "imu_sample_accel_g_2.png"
    for topic, field in (("/../../etc", "x"), ("/a", "../../../../tmp/evil"), ("..", ".."), ("/", "/")):
        name = plot_file_name(topic, field)
        assert "/" not in name and not name.startswith(".") and Path(name).name == name


def test_plot_with_an_unknown_image_type_is_a_usage_error(run_dir, tmp_path, capsys):
    code = main(["log", "plot", str(run_dir / "run.mcap"), "--topic", "/measurement", "--field", "value", "-o",
                 str(tmp_path / "plot.nope")])
    assert code == EXIT_USAGE and "cannot write .nope files" in capsys.readouterr().err
    assert not (tmp_path / "plot.nope").exists()


def test_report_onto_a_really_full_disk_says_so_and_leaves_only_whole_files(pristine, tmp_path, capsys):
    """`bench log report -o` onto a 64 KiB tmpfs: the reports need about 85 KiB, so one of them cannot be
    written; every file there is whole (as a report into a roomy folder makes it) or absent."""
    tiny = tmp_path / "tiny"
    with small_tmpfs(tiny, "size=64k"):
        code = main(["log", "report", str(pristine / "run.mcap"), "-o", str(tiny)])
        err = capsys.readouterr().err
        assert code == EXIT_ERROR
        assert re.fullmatch(rf"error: no space left on the device holding {tiny} while writing [a-z.]+: free some "
                            rf"space, then remake the reports with 'bench log report {pristine / 'run.mcap'}'\n", err)
        for p in tiny.iterdir():
            assert p.read_bytes() == (pristine / p.name).read_bytes(), p.name  # whole, never truncated
        assert "report.html" not in {p.name for p in tiny.iterdir()}


def test_report_onto_a_read_only_device_is_one_sentence(pristine, tmp_path, capsys):
    ro = tmp_path / "ro"
    with small_tmpfs(ro, "ro,size=64k"):
        assert main(["log", "report", str(pristine / "run.mcap"), "-o", str(ro)]) == EXIT_ERROR
        assert f"error: the device holding {ro} is read-only, so result.json cannot be written there" in \
            capsys.readouterr().err
        assert main(["log", "report", str(pristine / "run.mcap"), "-o", str(ro / "sub")]) == EXIT_ERROR
        assert capsys.readouterr().err == (f"error: cannot create the folder {ro / 'sub'} for the reports (Read-only "
                                           "file system): give another folder with -o\n")


def test_recover_onto_a_device_or_a_pipe_writes_through_it_and_never_replaces_it(pristine, tmp_path):
    """As root, renaming over /dev/null would break it for the whole system: a node stays the node it was."""
    import stat
    import threading

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    received = []
    reader = threading.Thread(target=lambda: received.append(fifo.read_bytes()))
    reader.start()
    assert main(["log", "recover", str(pristine / "run.mcap"), "-o", str(fifo)]) == 0
    reader.join(30)
    assert stat.S_ISFIFO(fifo.stat().st_mode) and received and received[0].startswith(b"\x89MCAP0")
    assert main(["log", "recover", str(pristine / "run.mcap"), "-o", os.devnull]) == 0
    assert stat.S_ISCHR(os.stat(os.devnull).st_mode)
