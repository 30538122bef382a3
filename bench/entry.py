"""The ``bench`` console script: the signal policy is in force before anything heavy is imported.

Importing rich, numpy and mcap takes about 0.3 s; a Ctrl-C (or SIGTERM,
SIGHUP) then must end the command in one sentence with exit code 4, not a
traceback and 130. So this module imports only the standard library and
:mod:`bench.signals`, blocks the stop signals, and imports the command line
afterwards (the deferred import below is deliberate). Threads started by the
libraries inherit the blocked mask, so a signal is always taken by the main
thread where the command can handle it.

At the very end the stop signals are ignored before the interpreter flushes
and shuts down, so a signal while exiting cannot turn a finished command into
130 or a SIGABRT during finalisation.
"""

from __future__ import annotations

import sys

from bench import signals

EXIT_ABORTED = 4  # bench.errors.EXIT_ABORTED; not imported from there so that nothing else loads first


def main(argv: list[str] | None = None) -> int:
    previous = signals.block()
    signals.install_policy()
    try:
        code = _run(argv)
    finally:
        signals.ignore_stop_signals()
        _flush()
        signals.restore(previous)  # the pending signals are discarded: they are ignored now
    return code


def _run(argv: list[str] | None) -> int:
    try:
        from bench.cli import main as cli_main  # deferred: see the module docstring

        return cli_main(argv)
    except KeyboardInterrupt as exc:  # while the command line was still loading
        _say(f"aborted: {signals.cause_of(exc)} before the command started; nothing was recorded")
        return EXIT_ABORTED


def _say(text: str) -> None:
    try:
        print(text, file=sys.stderr, flush=True)
    except (OSError, ValueError):  # the terminal is gone (SIGHUP) or stderr is closed: nothing to tell
        pass


def _flush() -> None:
    for stream in (sys.stdout, sys.stderr):
        try:
            if stream is not None:
                stream.flush()
        except (OSError, ValueError):
            pass


if __name__ == "__main__":
    sys.exit(main())
