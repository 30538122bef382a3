"""What the framework knows of a procedure: one :class:`ProcedureDescriptor`, and nothing else.

A procedure is one folder (``procedures/<name>/``) whose package exports a
``DESCRIPTOR``. The descriptor names the procedure, says in one line what it
does, declares its command-line options as a dataclass (each field carries its
flag, help and default), and gives the entries the framework calls: build a
run, rebuild one from a log for a replay, re-analyse a log, make the report
section, the key results a campaign tabulates, the default limits file. The
runner, replay, re-analysis, reports and campaigns take a descriptor (or a
lookup that returns one) as an argument, so the framework never names a
procedure.

The entries can be given as :func:`lazy` references ("module:attribute"), so
that listing the procedures or building the command line does not import
every procedure's drivers and numerics.
"""

from __future__ import annotations

import dataclasses
import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple

from bench.errors import ConfigError

if TYPE_CHECKING:
    from bench.reports.section import ReportSection


def option(default: Any, flag: str, help: str, *, metavar: str | None = None, parse: Callable | None = None,
           emulation_only: bool = False, bounds: tuple[float, float] | None = None) -> Any:
    """A field of a procedure's options dataclass: its default, its command-line flag and help.

    ``parse`` turns one command-line word (and a value read back from a log) into the field's type; a tuple
    default makes the flag repeatable (each word parsed), a bool default makes it a switch. An
    ``emulation_only`` option is refused on a real station. ``bounds`` (low, high) is the range a number read
    back from a log may have (``bench.log.specs.options_spec``): wider than ``check`` allows a live run, so that
    a log of another version still reads, but what the code can take.
    """
    meta = {"flag": flag, "help": help, "metavar": metavar, "parse": parse, "emulation_only": emulation_only,
            "bounds": bounds}
    if isinstance(default, (list, tuple, dict, set)):
        return field(default_factory=lambda: type(default)(default), metadata=meta)
    return field(default=default, metadata=meta)


def option_fields(options_type: type) -> tuple[dataclasses.Field, ...]:
    """The fields of an options dataclass that carry a command-line flag."""
    return tuple(f for f in dataclasses.fields(options_type) if "flag" in f.metadata)


def option_default(f: dataclasses.Field) -> Any:
    """An option field's default value (a fresh one for a repeatable option)."""
    return f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default


def _plain(value: Any) -> Any:
    """A value as the run metadata's JSON holds it: paths as text, tuples as lists."""
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def options_to_json(options: Any) -> dict[str, Any]:
    """The options as a JSON object, field name by field name (the run metadata's "options")."""
    return {name: _plain(value) for name, value in dataclasses.asdict(options).items()}


def options_from_json(options_type: type, data: dict[str, Any]) -> Any:
    """Options read back from a log by field name; a key an older log lacks (or holds as null) keeps its default,
    and a key this version does not know is left out."""
    values = {}
    for f in dataclasses.fields(options_type):
        if data.get(f.name) is None:
            continue
        value, parse, default = data[f.name], f.metadata.get("parse"), option_default(f)
        if isinstance(default, tuple):
            value = tuple(parse(v) if parse else v for v in value)
        elif parse is not None and not isinstance(default, bool):
            value = parse(value)
        values[f.name] = value
    return options_type(**values)


def lazy(reference: str) -> Callable[..., Any]:
    """A callable that imports ``"package.module:attribute"`` when first called, then calls it.

    So a descriptor can name its entries without importing them: the command line reads every descriptor
    to build its parser, and a procedure's drivers and numerics cost a quarter of a second to import.
    """
    module, _, attribute = reference.partition(":")
    target: list[Callable[..., Any]] = []

    def call(*args: Any, **kwargs: Any) -> Any:
        if not target:
            target.append(getattr(importlib.import_module(module), attribute))
        return target[0](*args, **kwargs)

    call.__qualname__ = call.__name__ = reference
    return call


class StationSection(NamedTuple):
    """A procedure's own table of a station file: its name (``[<table>]``) and its reader, which takes
    the table (``bench.config.tomlconfig.Table``), checks every key (``table.done()``) and returns the
    settings the procedure's builder finds as ``bench.station_settings[table]``."""

    table: str
    read: Callable[[Any], Any]


def _no_check(options: Any) -> None:
    """Options with no range to check."""


@dataclass(frozen=True)
class ProcedureDescriptor:
    """A procedure as the framework sees it.

    ``build(options, wiring, bench) -> (procedure, fixture)`` makes a live run on ``bench`` (anything with
    the fixtures the procedure uses); ``rebuild(recording, options, wiring, clock) -> (procedure, fixture)``
    makes the same run again from a log (``bench.log.replay``), ``wiring`` as the log's JSON;
    ``reanalyse(messages, path) -> {measurement name: value}`` runs the procedure's analysis again on the
    logged messages (None: nothing to re-analyse); ``report_section(result)`` is the procedure's part of
    the reports. ``check(options)`` raises ConfigError with one sentence for an option out of range.
    """

    name: str  # as typed on the command line
    summary: str  # one line for `bench procedures`
    options: type  # a dataclass of option() fields
    build: Callable[..., tuple[Any, Any]]
    default_limits: Path
    rebuild: Callable[..., tuple[Any, Any]] | None = None
    reanalyse: Callable[[dict[str, list[dict[str, Any]]], Path], dict[str, float]] | None = None
    report_section: Callable[[dict[str, Any]], ReportSection | None] | None = None
    key_results: tuple[str, ...] = ()
    check: Callable[[Any], None] = _no_check
    alias: str | None = None  # a top-level command that runs this procedure too ("bench <alias>")
    log_specs: Callable[[], Any] | None = None
    station_section: StationSection | None = None

    def default_options(self) -> Any:
        return self.options()

    def options_json(self, options: Any | None) -> dict[str, Any]:
        return options_to_json(options if options is not None else self.default_options())

    def read_options(self, data: dict[str, Any]) -> Any:
        return options_from_json(self.options, data)

    def section(self, result: dict[str, Any]) -> ReportSection | None:
        return self.report_section(result) if self.report_section is not None else None


# Where a procedure folder keeps each entry (module: attribute), for ProcedureDescriptor.in_folder.
FOLDER_ENTRIES = {"build": "build:build", "check": "build:check", "rebuild": "replay:rebuild",
                  "log_specs": "log_specs:log_specs", "reanalyse": "analysis:reanalyse",
                  "report_section": "report:section"}


def in_folder(package: str, entries: tuple[str, ...], **fields: Any) -> ProcedureDescriptor:
    """The descriptor of the procedure whose folder is ``package``, its entries where the folder keeps them.

    ``entries`` names which of :data:`FOLDER_ENTRIES` the folder has (each imported only when called, see
    :func:`lazy`); its default limits are the folder's ``limits.toml``. The other fields are given as they are.
    """
    unknown = sorted(set(entries) - set(FOLDER_ENTRIES))
    if unknown:
        raise ValueError(f"{package}: no folder convention for the entries {', '.join(unknown)}")
    where = Path(importlib.import_module(package).__file__).resolve().parent
    found = {entry: lazy(f"{package}.{FOLDER_ENTRIES[entry]}") for entry in entries}
    return ProcedureDescriptor(default_limits=where / "limits.toml", **found, **fields)


def unknown_procedure(name: str, known: list[str]) -> ConfigError:
    """The sentence for a procedure name no descriptor has."""
    return ConfigError(f"unknown procedure '{name}': choose one of {', '.join(known)} (see 'bench procedures')")
