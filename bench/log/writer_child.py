"""The writer process of a run log (:mod:`bench.log.writer_process`): ``python -m bench.log.writer_child FD SIZE``.

It writes the MCAP file open on descriptor FD (chunks of SIZE uncompressed bytes) from the requests the run
process sends down its standard input, answering on its standard output, until the run process says finish
or its pipe ends (it died: the file is finished with everything it shipped). The stop signals are ignored:
they are the run process's to take. On Linux the writer is continued (SIGCONT) when the run process dies, so
that a writer someone had stopped (SIGSTOP) still reads the end of its pipe and finishes the file.
"""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import time
import traceback
from typing import Any, BinaryIO

from bench.log.mcap_writer import McapWriter
from bench.log.writer_process import frame, read_frame

ANSWERED = frozenset({"hello", "schema", "channel", "cpu", "finish"})  # the requests whose answer is waited for


class Serving:
    """The writer's state: the MCAP writer, the encoders it was given, and why it stopped writing, if it did
    (``stopped``: the frame that says so, ``("error", errno, words)`` for the disk, ``("bug", words,
    traceback)`` for a message it could not take, given again as the answer to every later question)."""

    def __init__(self, replies: BinaryIO, handle: BinaryIO, chunk_size: int):
        self.replies = replies
        self.handle = handle
        self.writer = McapWriter(handle, chunk_size=chunk_size)
        self.encoders: dict[int, Any] = {}
        self.sequences: dict[int, int] = {}  # channel -> the next message's sequence number
        self.last_log_ns = 0  # the last log time written: the next is never earlier (as RunLog holds them)
        self.stopped: tuple | None = None
        self.finished = False
        self.orphaned = False  # the run process is gone: nobody to answer

    def serve(self, requests: BinaryIO) -> None:
        """Take requests until the pipe ends (the run process closed the log, or died: what it sent before
        dying is still read and written), then finish the file."""
        while True:
            try:
                request = read_frame(requests.read)
            except Exception as exc:  # a shipment it cannot read (an encoder whose module it cannot import)
                self.bug("could not read what the run process sent", exc)
                continue
            if request is None:  # the end of the pipe: the run process closed the log, or died
                break
            self.take(request)
        self.finish_quietly()

    def say(self, message: tuple) -> None:
        if self.orphaned:
            return
        try:
            self.replies.write(frame(message))
            self.replies.flush()
        except OSError:  # a broken pipe: the run process is gone, and the file is to be finished regardless
            self.orphaned = True

    def take(self, request: tuple) -> None:
        op, *args = request
        if self.stopped is not None:
            if op in ANSWERED or op == "flush":
                self.say(self.stopped)
            return
        try:
            value = self.act(op, args)
        except OSError as exc:
            self.stopped = ("error", exc.errno, exc.strerror or str(exc))
            self.say(self.stopped)  # at once, unasked: the run process learns it at its next shipment
            return
        except Exception as exc:  # a message it cannot encode: a bug
            self.bug("could not encode a message", exc)
            return
        if op in ANSWERED:
            self.say(("ok", value))
        elif op == "flush":
            self.say(("flushed",))

    def act(self, op: str, args: list) -> Any:
        writer = self.writer
        if op == "batches":
            self.add(args[0])
        elif op == "encoder":
            self.encoders[args[0]] = args[1]
        elif op == "schema":
            return writer.register_schema(*args)
        elif op == "channel":
            channel = writer.register_channel(*args)
            self.sequences[channel] = 0
            return channel
        elif op == "start":
            writer.start(*args)
        elif op == "metadata":
            writer.add_metadata(*args)
        elif op == "flush":
            writer.flush()
        elif op == "cpu":
            return time.process_time()
        elif op == "finish":
            writer.finish()
            self.handle.close()
            self.finished = True
            return time.process_time()
        elif op != "hello":
            raise ValueError(f"no request {op!r}")
        return None

    def add(self, entries: list[tuple]) -> None:
        """A shipment's messages, those the writer encodes encoded here; when one cannot be, every message
        before it is written first.

        An entry to encode, ``(channel, log time s, publish time s, encoder, args)``, comes with its times as the
        run process's clock gave them: its ns are made here as RunLog makes them (``round(s * 1e9)``), and every
        entry's log time is held from going below the one before it, in the queue's order, which is the order
        RunLog would have held them in (an entry RunLog made whole, ``(channel, log ns, publish ns, payload)``,
        was held against the entries it made, not against these: it is held again here, against all)."""
        encoded = []
        last = self.last_log_ns
        for entry in entries:
            if len(entry) == 4:
                channel, log_ns, publish_ns, payload = entry
                if type(log_ns) is int:
                    if log_ns < last:
                        entry = (channel, last, publish_ns, payload)
                    else:
                        last = log_ns
                elif log_ns:  # a batch: one log time for all its messages (RunLog.write_encoded, a twin's)
                    if log_ns[0] < last:
                        entry = (channel, [last] * len(log_ns), publish_ns, payload)
                    else:
                        last = log_ns[-1]
                encoded.append(entry)
                continue
            channel, log_s, publish_s, encoder, args = entry
            log_ns = round(log_s * 1e9)
            if log_ns < last:
                log_ns = last
            last = log_ns
            try:
                encoded.append((channel, log_ns, round(publish_s * 1e9), self.encoders[encoder].encode(*args)))
            except Exception:
                self.last_log_ns = last
                self.writer.add_batches(encoded, self.sequences)
                raise
        self.last_log_ns = last
        self.writer.add_batches(encoded, self.sequences)

    def bug(self, what: str, exc: Exception) -> None:
        """Stop writing after a bug, saying so with the traceback, and finish the file with what came before."""
        self.stopped = ("bug", f"the run log's writer {what} ({type(exc).__name__}: {exc})",
                        traceback.format_exc())
        self.say(self.stopped)
        self.finish_quietly()

    def finish_quietly(self) -> None:
        """The file finished (summary, index, footer), unless it is, or its disk failed."""
        if self.finished or (self.stopped is not None and self.stopped[0] == "error"):
            return
        self.finished = True
        try:
            self.writer.finish()
            self.handle.flush()
        except OSError:  # the disk: nothing more to be done
            pass


PR_SET_PDEATHSIG = 1  # prctl(2): the signal this process gets when its parent dies


def continue_when_orphaned() -> bool:
    """Ask Linux for SIGCONT when the run process dies (prctl PR_SET_PDEATHSIG): True when it was set.

    A writer stopped by someone (SIGSTOP; the terminal's Ctrl-Z does not reach it, its session is its own) whose
    run process is then killed would stay stopped for ever, the file unfinished, for it is the end of its pipe,
    which a stopped process never reads, that tells it to finish. Continued, it reads that end and finishes
    the file. SIGCONT does nothing to a writer that runs. If the run process died before this was set, the
    writer is not stopped (it is running this), and reads the end of its pipe anyway. Elsewhere: False."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGCONT), 0, 0, 0) == 0
    except (OSError, AttributeError):  # no C library to ask, or no prctl in it
        return False


def main(argv: list[str]) -> int:
    for signum in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(signum, signal.SIG_IGN)  # the run process takes them, and finishes the log
    continue_when_orphaned()
    fd, chunk_size = int(argv[0]), int(argv[1])
    with os.fdopen(fd, "wb") as handle:
        Serving(sys.stdout.buffer, handle, chunk_size).serve(sys.stdin.buffer)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
