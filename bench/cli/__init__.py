"""The ``bench`` command line: the parser and dispatch in :mod:`bench.cli.app`, one module per command family."""

from bench.cli.app import main

__all__ = ["main"]
