"""bench.run.terminal_keys.hung_up: which failed writes mean the technician's terminal is gone (the verdict stands,
nothing more can be shown) and which are a disk's error (said as such)."""

import errno
import os
import pty

from bench.run.terminal_keys import hung_up


def test_eio_on_a_pseudo_terminal_whose_other_side_closed_is_a_hang_up():
    master, slave = pty.openpty()
    os.close(master)
    terminal = open(slave, "wb", buffering=0, closefd=False)  # unbuffered: the write itself fails
    try:
        try:
            terminal.write(b"x\n")
        except OSError as exc:
            failure = exc
        else:
            raise AssertionError("a write to a hung-up terminal succeeded")
        assert failure.errno == errno.EIO and hung_up(failure, terminal)
    finally:
        terminal.close()
        os.close(slave)


def test_a_disk_error_behind_the_stream_is_not_a_hang_up(tmp_path):
    with open(tmp_path / "out.txt", "w") as file:
        assert not hung_up(OSError(errno.EIO, "Input/output error"), file)  # EIO on a file: the disk
    with open(os.devnull, "w") as device:  # a character device, but a full one says ENOSPC
        assert not hung_up(OSError(errno.ENOSPC, "No space left on device"), device)
        assert hung_up(OSError(errno.EIO, "Input/output error"), device)
    assert not hung_up(ValueError("I/O operation on closed file"), None)
