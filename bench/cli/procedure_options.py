"""A procedure's command-line options, made from its descriptor's options dataclass.

Each procedure's flags exist only under ``bench run <name>`` (and its alias), so
``argparse`` itself refuses a flag of another procedure; :class:`BenchParser`
turns that refusal, and an unknown procedure name, into the one sentence a
technician needs (exit 2). Every other mistake argparse finds (a value that is
not a number, a missing argument) is one sentence too, naming the command's
help, never the usage block.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Iterable
from typing import Any

from bench.errors import EXIT_USAGE, ConfigError
from bench.run.descriptor import ProcedureDescriptor, option_default, option_fields, unknown_procedure
from bench.text_safety import terminal_safe


class BenchParser(argparse.ArgumentParser):
    """argparse, with the procedures' own sentences for the two mistakes it cannot word well."""

    descriptors: list[ProcedureDescriptor] = []  # set on the top parser by the command line

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        # A value that starts with a minus and a digit is a value, as in the README's
        # `--setpoints -20,0,20,40,60`: argparse (before Python 3.13) takes only a plain negative number for
        # one and reads a list of them as an unknown flag. No option of the bench's is spelt -<digit>.
        self._negative_number_matcher = re.compile(r"^-\.?\d")

    def _check_value(self, action: argparse.Action, value: Any) -> None:
        if isinstance(action, argparse._SubParsersAction) and action.dest == "procedure" and \
                value not in action.choices:
            raise unknown_procedure(value, list(action.choices))
        super()._check_value(action, value)

    def parse_args(self, args=None, namespace=None):  # type: ignore[override]
        parsed, extras = self.parse_known_args(args, namespace)
        if extras:
            foreign = foreign_option(extras, getattr(parsed, "procedure", None), self.descriptors)
            if foreign is not None:
                raise foreign
            procedure = getattr(parsed, "procedure", None)
            command = f"{self.prog} run {procedure}" if procedure else self.prog
            self.refuse(command, f"unrecognized arguments: {' '.join(extras)}")
        return parsed

    def error(self, message: str):  # type: ignore[override]
        """One sentence on stderr and exit 2, instead of argparse's usage block and its own line."""
        self.refuse(self.prog, message)

    def refuse(self, command: str, message: str):
        self.exit(EXIT_USAGE, terminal_safe(f"error: {command}: {message}: see '{command} --help'") + "\n")


def foreign_option(extras: Iterable[str], procedure: str | None,
                   descriptors: list[ProcedureDescriptor]) -> ConfigError | None:
    """The sentence for a flag that belongs to other procedures than the one being run, if that is the mistake."""
    for word in extras:
        flag = word.split("=", 1)[0]
        owners = [d.name for d in descriptors if flag in flags(d) and d.name != procedure]
        if word.startswith("--") and owners:
            plural = "s" if len(owners) > 1 else ""
            listed = " and ".join(owners) if len(owners) < 3 else ", ".join(owners[:-1]) + " and " + owners[-1]
            return ConfigError(f"{flag} belongs to the {listed} procedure{plural}")
    return None


def flags(descriptor: ProcedureDescriptor) -> list[str]:
    return [f.metadata["flag"] for f in option_fields(descriptor.options)]


def add_options(parser: argparse.ArgumentParser, descriptor: ProcedureDescriptor) -> None:
    """One flag per field of the descriptor's options dataclass, its value stored under the field's name."""
    for f in option_fields(descriptor.options):
        meta = f.metadata
        default = option_default(f)
        kwargs: dict[str, Any] = {"dest": f.name, "help": meta["help"]}
        if isinstance(default, bool):
            kwargs["action"] = "store_true"
        elif isinstance(default, tuple):
            kwargs.update(action="append", type=meta["parse"], default=None, metavar=meta["metavar"] or "VALUE")
        else:
            kwargs.update(type=meta["parse"], default=default, metavar=meta["metavar"] or "VALUE")
            kwargs["help"] += f" (default {default:g})" if isinstance(default, float) else ""
        parser.add_argument(meta["flag"], **kwargs)


def options_from_args(descriptor: ProcedureDescriptor, args: argparse.Namespace) -> Any:
    """The descriptor's options dataclass filled in from the parsed command line."""
    values = {}
    for f in option_fields(descriptor.options):
        value = getattr(args, f.name, None)
        if value is not None:
            values[f.name] = tuple(value) if isinstance(value, list) else value
    return descriptor.options(**values)


def changed_flags(descriptor: ProcedureDescriptor, options: Any) -> list[str]:
    """The flags whose values in ``options`` differ from the procedure's defaults (what the user gave)."""
    defaults = descriptor.default_options()
    return [f.metadata["flag"] for f in option_fields(descriptor.options)
            if getattr(options, f.name) != getattr(defaults, f.name)]


def emulation_only_flags(descriptor: ProcedureDescriptor, options: Any) -> list[str]:
    """The emulation-only flags ``options`` sets (refused on a real station)."""
    return [f.metadata["flag"] for f in option_fields(descriptor.options)
            if f.metadata.get("emulation_only") and getattr(options, f.name)]


def emulation_only_names(descriptor: ProcedureDescriptor) -> list[str]:
    return [f.metadata["flag"] for f in option_fields(descriptor.options) if f.metadata.get("emulation_only")]
