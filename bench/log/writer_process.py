"""The run log's MCAP writer in a process of its own, beside the bench's: the second core encodes and writes.

A streaming capture spends about half of its CPU time on its log (the JSON of every bus transaction and
sample, the MCAP records, the compression), work that need not hold up the next transaction. With a
separate writer the run process only queues each message's time and its raw fields (an encoder, and the
plain values it encodes: numbers, text, bytes) and ships the queue, pickled, down a pipe about twice a
second; the writer process (:mod:`bench.log.writer_child`) turns them into the same JSON with the same
encoders (handed over through :mod:`bench.log.later`), and into the same MCAP records with the same
:class:`~bench.log.mcap_writer.McapWriter`: every message is the one an inline writer writes, byte for byte
(the chunks' boundaries follow the wall clock, as they do inline).

Why it is safe to lean on:

- The run process opens the file (so a folder that cannot take it fails as before) and hands the writer
  its descriptor. A writer that cannot start leaves the log to the run process (:class:`WriterUnavailable`).
- The writer runs in a session of its own with the stop signals ignored: Ctrl-C, SIGTERM and SIGHUP reach
  the run process, which finishes the log as it always does. If the run process dies (a crash, SIGKILL),
  the writer reads the end of its pipe and finishes the file with everything shipped to it; a writer someone
  had stopped (SIGSTOP) is continued when the run process dies (Linux: SIGCONT is its parent-death signal).
- A full disk or an I/O error in the writer comes back as the same OSError (its errno and words) at the
  run process's next shipment, flush or question, and becomes the same one sentence; a writer that dies,
  or stops answering for :attr:`RemoteWriter.patience_s` (then it is killed), is one sentence too.
- A message the writer cannot encode, or fields that cannot be shipped, are a bug (:class:`WriterBug`,
  with the writer's traceback): the file is finished with every other message before it.
- A flush (once a second of wall time) is asked of the writer, and the next flush waits for the writer to
  have done it: the file on the disk is never more than about two seconds behind the run. The close waits
  until the file is finished.

Wire format, both ways: frames of a 4-byte little-endian length and a pickle. Requests ``(op, *args)``;
replies ``("ok", value)``, ``("flushed",)``, ``("error", errno, words)`` or ``("bug", words, traceback)``.
"""

from __future__ import annotations

import errno
import os
import pickle
import select
import signal
import struct
import subprocess
import sys
import tempfile
from typing import Any, BinaryIO

try:
    import fcntl
except ImportError:  # not a POSIX system: pipes keep their size
    fcntl = None

_LENGTH = struct.Struct("<I")
WRITER = "the run log's writer process"  # how the sentences name it
MAX_FRAME_BYTES = 1 << 28  # no frame is longer (a shipment is some 80 kB): a longer length is not a frame


def usable_cores() -> int:
    """The cores this process may run on (its affinity, where the system has one)."""
    affinity = getattr(os, "sched_getaffinity", None)
    return len(affinity(0)) if affinity is not None else os.cpu_count() or 1


PIPE_BYTES = 1 << 20  # the pipe to the writer: several shipments (60-80 kB each), so neither waits on the other


def _widen(fd: int) -> None:
    """Make the pipe of descriptor ``fd`` hold PIPE_BYTES where the system lets it (Linux: up to its pipe-max-size);
    a 64 kB pipe holds less than one shipment, and the run process would wait for the writer at every one."""
    set_size = getattr(fcntl, "F_SETPIPE_SZ", None) if fcntl is not None else None
    if set_size is None:
        return
    try:
        fcntl.fcntl(fd, set_size, PIPE_BYTES)
    except OSError:  # above the system's limit: as large as it allows is still its default
        pass


def frame(message: tuple) -> bytes:
    """A message as it goes down either pipe: its pickle's length (4 bytes, little-endian), then the pickle."""
    data = pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)
    return _LENGTH.pack(len(data)) + data


def read_frame(read) -> tuple | None:
    """The next message from ``read(n)`` (n bytes, or fewer at the stream's end), or None at the end (also a
    frame cut short: the other side is gone)."""
    head = read(_LENGTH.size)
    if len(head) < _LENGTH.size:
        return None
    (length,) = _LENGTH.unpack(head)
    if length > MAX_FRAME_BYTES:  # not a frame: something else wrote into the pipe
        raise OSError(errno.EPROTO, f"{WRITER} sent {length} bytes' worth of a frame, which is no frame")
    data = read(length)
    return pickle.loads(data) if len(data) == length else None


class WriterBug(RuntimeError):
    """A message the writer process cannot encode, or fields that cannot be shipped to it: a bench software
    bug, not the disk. The writer's traceback, when it had one, is a note of this exception (traceback.txt
    holds it)."""


class WriterGone(OSError):
    """The writer process died, or stopped answering: the disk is not to blame, and what it wrote stays for
    ``bench log recover``."""


def _signal_name(signum: int) -> str:
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


class WriterUnavailable(OSError):
    """The writer process could not be started, or did not answer its first question: nothing is written
    yet, and the run process can write the log itself."""


class _Pipes:
    """The run process's ends of the two pipes, read and written straight on their descriptors: nothing read
    ahead waits in a buffer where ``select`` cannot see it (an error frame the writer sent unasked), and no
    wait lasts longer than ``patience_s`` (a writer stopped, or stuck on a dead disk, must not hang the run
    with its stop signals blocked: see bench.signals)."""

    def __init__(self, process: subprocess.Popen, patience_s: float):
        self._streams = (process.stdin, process.stdout)
        self._to, self._from = process.stdin.fileno(), process.stdout.fileno()
        os.set_blocking(self._to, False)
        self.patience_s = patience_s

    def _stuck(self) -> OSError:
        return WriterGone(errno.ETIMEDOUT, f"{WRITER} stopped answering for {self.patience_s:g} s (it was killed)")

    def send(self, data: bytes) -> None:
        """One framed message down the pipe (:func:`frame`), within the patience."""
        view = memoryview(data)
        while view:
            try:
                view = view[os.write(self._to, view):]
            except BlockingIOError:  # the pipe is full: the writer is behind
                if not select.select([], [self._to], [], self.patience_s)[1]:
                    raise self._stuck() from None

    def said_something(self) -> bool:
        """Has the writer sent a frame that nobody asked for (it does only to say it failed)?"""
        return bool(select.select([self._from], [], [], 0)[0])

    def receive(self) -> tuple | None:
        """The writer's next frame, or None once its end of the pipe is closed (it is gone)."""
        return read_frame(self._read)

    def _read(self, n: int) -> bytes:
        parts, left = [], n
        while left:
            if not select.select([self._from], [], [], self.patience_s)[0]:
                raise self._stuck()
            part = os.read(self._from, left)
            if not part:
                break
            parts.append(part)
            left -= len(part)
        return b"".join(parts)

    def close(self) -> None:
        self._to = self._from = -1  # no descriptor of theirs used again (its number may be another file's by then)
        for stream in self._streams:
            try:
                stream.close()
            except OSError:
                pass


class RemoteWriter:
    """The run process's side: what :class:`bench.log.mcap_writer.McapWriter` offers a RunLog (start, schemas,
    channels, batches of messages, metadata, flush, finish), done by the writer process on ``handle``'s file,
    and :meth:`add_encoder` for the messages that are encoded there. A failure of the writer or its disk is an
    OSError; a bug, a :class:`WriterBug`."""

    # the longest the run process waits for the writer to take a shipment or answer (s): far beyond its
    # catching up at a close (a second or two of work) or a busy disk's pause; a disk that stalls for longer
    # gets the writer killed, its file left for ``bench log recover`` (an inline writer would hang with it)
    patience_s = 60.0
    start_patience_s = 15.0  # for its first answer (a Python start-up, a second or two on a loaded machine)

    def __init__(self, handle: BinaryIO, chunk_size: int):
        self._errors = tempfile.TemporaryFile()  # the writer's stderr: its last words, if it dies
        # the file's descriptor for the writer, 3 or above: a bench started with a standard stream closed opened
        # the log on 0, 1 or 2, where the writer's pipes and stderr go
        fd = fcntl.fcntl(handle.fileno(), fcntl.F_DUPFD_CLOEXEC, 3) if fcntl is not None else os.dup(handle.fileno())
        # the run process's own import path, whole and in its order (the installed packages after the standard
        # library, as here), its working folder made explicit; -P keeps the writer's own working folder off it
        path = [os.path.abspath(p) if p else os.getcwd() for p in sys.path]
        boot = (f"import sys; sys.path[:] = {path!r}; from bench.log.writer_child import main; "
                "sys.exit(main(sys.argv[1:]))")
        try:
            self._process = subprocess.Popen(
                [sys.executable, "-P", "-c", boot, str(fd), str(chunk_size)],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._errors, pass_fds=(fd,),
                start_new_session=True)
        except OSError as exc:
            self._errors.close()
            raise WriterUnavailable(exc.errno, f"{WRITER} could not start ({exc.strerror})") from None
        finally:
            os.close(fd)  # the writer has its own (pass_fds), or there is none
        _widen(self._process.stdin.fileno())
        self._pipes = _Pipes(self._process, self.start_patience_s)
        self._encoders = 0
        self._unflushed = 0  # flushes asked whose "flushed" has not come back yet
        self._stuck = False  # a wait ran out of patience: the writer is killed at the close, not waited for
        self._topics: dict[int, str] = {}  # channel -> topic, to name a message that cannot be shipped
        self.cpu_s: float | None = None  # the writer's CPU time, once it has finished
        try:
            self._call("hello")
        except OSError as exc:
            self.close()
            raise WriterUnavailable(exc.errno, exc.strerror or str(exc)) from None
        self._pipes.patience_s = self.patience_s

    def _gone(self) -> OSError:
        """The OSError for a writer that stopped answering: its exit status and last words in it."""
        try:
            code = self._process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            code = None
        self._errors.seek(0)
        lines = self._errors.read().decode(errors="replace").strip().splitlines()
        how = ("closed its pipe" if code is None else f"was killed by {_signal_name(-code)}" if code < 0
               else f"exited with status {code}")
        return WriterGone(errno.EPIPE, f"{WRITER} {how}{' (' + lines[-1][:200] + ')' if lines else ''}")

    def _patiently(self, act, *args):
        """``act(*args)`` on the pipes; the writer gone (a broken pipe) or stuck raises its OSError."""
        try:
            return act(*args)
        except (BrokenPipeError, ValueError):  # ValueError: the pipe was closed on this side already
            raise self._gone() from None
        except OSError as exc:
            if exc.errno == errno.ETIMEDOUT:
                self._stuck = True
            raise

    def _receive(self) -> tuple:
        """The writer's next frame, waited for; its end of the pipe closed (it is gone) raises."""
        got = self._patiently(self._pipes.receive)
        if got is None:
            raise self._gone()
        return got

    def _take(self, reply: tuple) -> tuple | None:
        """A frame from the writer: a flush's acknowledgement counted, a failure raised; an answer returned."""
        kind = reply[0]
        if kind == "flushed":
            self._unflushed -= 1
            return None
        if kind == "error":
            raise OSError(reply[1], reply[2])
        if kind == "bug":
            bug = WriterBug(reply[1])
            bug.add_note(f"the writer process's traceback:\n{reply[2]}")
            raise bug
        return reply

    def _call(self, *message) -> Any:
        """Send a request and wait for its answer (taking the acknowledgements that come before it)."""
        self._post(*message)
        while True:
            answer = self._take(self._receive())
            if answer is not None:
                return answer[1]

    def _post(self, *message, data: bytes | None = None) -> None:
        """Send a request without waiting; what the writer said meanwhile (an acknowledgement, a failure)
        is taken first."""
        while self._pipes.said_something():
            if self._take(self._receive()) is not None:
                raise WriterBug(f"{WRITER} answered what was not asked ({message[:1]})")
        self._patiently(self._pipes.send, frame(message) if data is None else data)

    def start(self, profile: str, library: str) -> None:
        self._post("start", profile, library)

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        return self._call("schema", name, encoding, data)

    def register_channel(self, topic: str, message_encoding: str, schema_id: int) -> int:
        channel = self._call("channel", topic, message_encoding, schema_id)
        self._topics[channel] = topic
        return channel

    def add_encoder(self, encoder) -> int:
        """The number the writer knows ``encoder`` by (it gets a copy, with none of its caches)."""
        self._encoders += 1
        self._post("encoder", self._encoders, encoder)
        return self._encoders

    def add_batches(self, batches: list[tuple], sequences: dict[int, int]) -> None:
        """As McapWriter's; an entry may also be ``(channel, log ns, publish ns, encoder number, args)``, a
        message the writer encodes. The writer numbers each channel's messages itself (``sequences`` unused).
        Fields that cannot be pickled (a bug) are a WriterBug naming the message's topic, after every other
        message has been shipped."""
        try:
            data = frame(("batches", batches))
        except Exception as exc:  # pickle's errors are of many kinds (PicklingError, TypeError, AttributeError)
            shippable = [entry for entry in batches if _pickles(entry)]
            self._post("batches", shippable)
            bad = next((entry for entry in batches if not _pickles(entry)), batches[0])
            raise WriterBug(f"a {self._topics.get(bad[0], 'log')} message's fields cannot go to {WRITER} "
                            f"({type(exc).__name__}: {exc})") from exc
        self._post(data=data)

    def add_metadata(self, name: str, metadata: dict[str, str]) -> None:
        self._post("metadata", name, metadata)

    def cpu_time_s(self) -> float:
        """The writer's CPU time so far (s), once it has written what it was sent."""
        return self._call("cpu")

    def flush(self) -> None:
        """Ask the writer to finish its chunk and flush the file once it has written what came before, after
        waiting for it to have done the flush asked before this one (so the disk is never more than about two
        flushes behind, yet the run process does not wait for the disk)."""
        while self._unflushed:
            self._take(self._receive())
        self._post("flush")
        self._unflushed += 1

    def finish(self) -> None:
        """The file finished by the writer, which then exits (its CPU time kept in ``cpu_s``)."""
        self.cpu_s = self._call("finish")
        self.close()

    def close(self) -> None:
        """Let the writer go: the end of its pipe (it finishes the file unless it has, or has failed); a writer
        that stopped answering is killed (what it wrote stays for ``bench log recover``)."""
        self._pipes.close()
        try:
            if self._stuck:
                raise subprocess.TimeoutExpired(self._process.args, 0)
            self._process.wait(timeout=self.patience_s)
        except subprocess.TimeoutExpired:
            self._process.kill()
            self._process.wait()
        self._errors.close()


def _pickles(entry: tuple) -> bool:
    try:
        pickle.dumps(entry, protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:  # as in add_batches
        return False
    return True
