"""Outputs are whole or absent, never written over an input, never through a planted symbolic link."""

import errno
import os
import subprocess
import sys
from pathlib import Path

import pytest

from bench.errors import EXIT_ERROR, EXIT_USAGE, ConfigError
from bench.safe_files import (
    OutputError,
    atomic_output,
    refuse_overwriting_inputs,
    same_file,
    write_bytes_atomic,
    write_text_atomic,
)
from tests.conftest import small_tmpfs

LOG_BYTES = b"\x89MCAP0\r\n" + bytes(range(256)) * 40


@pytest.fixture
def log(tmp_path) -> Path:
    path = tmp_path / "run.mcap"
    path.write_bytes(LOG_BYTES)
    return path


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def test_same_file_sees_the_same_path_a_hard_link_and_a_symbolic_link(log, tmp_path):
    os.link(log, tmp_path / "hard.mcap")
    os.symlink(log, tmp_path / "soft.mcap")
    (tmp_path / "other.mcap").write_bytes(LOG_BYTES)
    assert same_file(log, log) and same_file(tmp_path / "hard.mcap", log) and same_file(tmp_path / "soft.mcap", log)
    assert not same_file(tmp_path / "other.mcap", log)  # equal contents, another file
    assert not same_file(tmp_path / "missing", log)


@pytest.mark.parametrize("make, how", [(os.link, "a hard link to it"), (os.symlink, "through a symbolic link")])
def test_an_output_that_is_a_link_to_the_input_is_refused_and_the_input_is_intact(log, tmp_path, make, how):
    out = tmp_path / "out.csv"
    make(log, out)
    with pytest.raises(ConfigError) as caught:
        with atomic_output(out, inputs=[log], text=True, follow_symlink=True) as fh:
            fh.write("topic,value\n")
    assert caught.value.exit_code == EXIT_USAGE
    assert str(caught.value) == f"-o {out} is the same file as the input {log} ({how}): give another path"
    assert log.read_bytes() == LOG_BYTES and leftovers(tmp_path) == []


def test_the_input_itself_as_output_is_refused(log):
    with pytest.raises(ConfigError, match=r"\(the same path\): give another path"):
        write_text_atomic(log, "", inputs=[log])
    with pytest.raises(ConfigError, match="the recovered log"):
        refuse_overwriting_inputs(log, [log], label="the recovered log")
    assert log.read_bytes() == LOG_BYTES


def test_a_symbolic_link_as_target_is_refused_and_its_target_untouched(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("precious\n")
    planted = tmp_path / "report.html"
    planted.symlink_to(victim)
    with pytest.raises(OutputError, match="report.html: it is a symbolic link .*remove the link") as caught:
        write_text_atomic(planted, "<html>")
    assert caught.value.exit_code == EXIT_ERROR
    assert victim.read_text() == "precious\n" and planted.is_symlink() and leftovers(tmp_path) == []


def test_a_symbolic_link_is_followed_only_when_asked(tmp_path):
    real = tmp_path / "data" / "export.csv"
    real.parent.mkdir()
    real.write_text("old\n")
    (tmp_path / "link.csv").symlink_to(real)
    write_text_atomic(tmp_path / "link.csv", "new\n", follow_symlink=True)
    assert real.read_text() == "new\n" and (tmp_path / "link.csv").is_symlink()


def test_the_new_file_replaces_the_old_whole_with_the_usual_permissions(tmp_path):
    target = tmp_path / "result.json"
    target.write_text("old")
    write_text_atomic(target, "new contents\n")
    assert target.read_text() == "new contents\n" and leftovers(tmp_path) == []
    umask = os.umask(0)
    os.umask(umask)
    assert target.stat().st_mode & 0o777 == 0o644 & ~umask
    write_bytes_atomic(tmp_path / "plot.png", b"\x89PNG")
    assert (tmp_path / "plot.png").read_bytes() == b"\x89PNG"


@pytest.mark.parametrize("exc_type", [RuntimeError, KeyboardInterrupt])
def test_an_exception_while_writing_removes_the_temporary_file_and_keeps_the_old(tmp_path, exc_type):
    target = tmp_path / "junit.xml"
    target.write_text("old and whole")
    with pytest.raises(exc_type):
        with atomic_output(target, text=True) as fh:
            fh.write("half of the new")
            fh.flush()
            assert leftovers(tmp_path)  # it was being written beside the target
            raise exc_type()
    assert target.read_text() == "old and whole" and leftovers(tmp_path) == []


def test_no_file_is_created_when_the_first_write_fails(tmp_path):
    with pytest.raises(RuntimeError):
        with atomic_output(tmp_path / "calibration.h", text=True):
            raise RuntimeError("the header could not be made")
    assert list(tmp_path.iterdir()) == []


def _no_space(*args, **kwargs):
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


@pytest.mark.parametrize("where", ["fsync", "write"])
def test_a_full_disk_leaves_the_old_file_and_no_temporary_and_names_folder_and_file(tmp_path, monkeypatch, where):
    target = tmp_path / "calibration.h"
    target.write_text("/* the old, whole header */\n")
    if where == "fsync":
        monkeypatch.setattr(os, "fsync", _no_space)
        context = atomic_output(target, text=True)
    else:
        context = atomic_output(target)
    with pytest.raises(OutputError) as caught:
        with context as fh:
            if where == "write":
                monkeypatch.setattr(fh, "write", _no_space)
            fh.write("x" * 100 if where == "fsync" else b"x" * 100)
    assert str(caught.value) == (f"no space left on the device holding {tmp_path} while writing calibration.h: "
                                 "free some space, then run the command again")
    assert caught.value.exit_code == EXIT_ERROR
    assert target.read_text() == "/* the old, whole header */\n" and leftovers(tmp_path) == []


def test_a_read_only_or_forbidden_folder_is_one_sentence(tmp_path, monkeypatch):
    def denied(*args, **kwargs):
        raise OSError(errno.EACCES, os.strerror(errno.EACCES))

    monkeypatch.setattr(os, "open", denied)
    with pytest.raises(OutputError, match=f"permission denied writing report.md in {tmp_path}: give a folder"):
        write_text_atomic(tmp_path / "report.md", "# report")

    def read_only(*args, **kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(os, "open", read_only)
    with pytest.raises(OutputError, match=f"the device holding {tmp_path} is read-only"):
        write_text_atomic(tmp_path / "report.md", "# report", then="remake it with 'bench log report'")


def test_a_missing_folder_and_a_folder_as_target_are_one_sentence(tmp_path):
    with pytest.raises(OutputError, match="the folder .*nowhere does not exist"):
        write_text_atomic(tmp_path / "nowhere" / "x.csv", "")
    with pytest.raises(ConfigError, match="is a folder: give the path of a file"):
        write_text_atomic(tmp_path, "")


def test_a_character_device_is_written_in_place_when_links_may_be_followed(tmp_path):
    write_text_atomic(Path(os.devnull), "discarded\n", follow_symlink=True)
    assert Path(os.devnull).exists() and not Path(os.devnull).is_file()


FULL_DISK_SCRIPT = r"""
import os, sys
from pathlib import Path
from bench.safe_files import OutputError, write_bytes_atomic
folder = Path(sys.argv[1])
target = folder / "calibration.h"
target.write_bytes(b"old header\n")
fd = os.open(folder / "filler", os.O_WRONLY | os.O_CREAT)  # fill the file system to its last block
try:
    while True:
        os.write(fd, b"\0" * 512)
except OSError:
    os.close(fd)
try:
    write_bytes_atomic(target, b"new header " * 2000)
except OutputError as exc:
    print(exc)
else:
    print("WRITTEN")
"""


def test_a_real_full_file_system_never_leaves_a_truncated_output(tmp_path):
    """A 64 KiB tmpfs filled to the brim: the write fails with the sentence, the old file stays whole."""
    mnt = tmp_path / "tiny"
    with small_tmpfs(mnt, "size=64k"):
        run = subprocess.run([sys.executable, "-c", FULL_DISK_SCRIPT, str(mnt)], capture_output=True, text=True,
                             timeout=60)
        assert run.stdout.strip() == (f"no space left on the device holding {mnt} while writing calibration.h: "
                                      "free some space, then run the command again"), run.stderr
        assert (mnt / "calibration.h").read_bytes() == b"old header\n"
        assert sorted(p.name for p in mnt.iterdir()) == ["calibration.h", "filler"]
