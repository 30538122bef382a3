"""Pass/fail limits: defaults in a data file per procedure (``procedures/<name>/limits.toml``), overridable
per station and per run (``--limits``).

File format (TOML), one table per measurement name::

    ["accel.zero_g_offset.x"]
    unit = "mg"        # must match the unit the procedure declares
    low = -60.0        # inclusive; leave out for no lower limit
    high = 60.0

A name ending in ``.*`` gives the limit of every measurement with that prefix
(``["light.lamp_error_deg.*"]`` for each lamp); an exact name beats it.

A default limit file must give every measurement the procedure declares; an
override file may give any subset, and may not name a measurement that the
procedure does not take.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from bench.config.tomlconfig import Table, load_toml
from bench.errors import ConfigError
from bench.run.records import MeasurementSpec


def _read_limits(path: Path, specs: dict[str, MeasurementSpec]) -> dict[str, tuple[float | None, float | None]]:
    return _parse_limits(load_toml(path, "limits"), str(path), specs)


def _parse_limits(data: dict, path: str, specs: dict[str, MeasurementSpec]
                  ) -> dict[str, tuple[float | None, float | None]]:
    root = Table(data, path)
    exact, wildcard = {}, {}
    for name in list(root.data):
        matches = _matching(name, specs)
        if not matches:
            raise ConfigError(_unquoted_heading(path, name, root.data[name], specs) or
                              f"{path}: limit '{name}' names no measurement of this procedure "
                              f"(known: {', '.join(sorted(specs))})")
        t = root.table(name)
        unit = t.string("unit", required=True)
        wanted = specs[matches[0]].unit
        if unit != wanted:
            raise ConfigError(f"{path}: limit '{name}' is given in '{unit}' but the measurement is in "
                              f"'{wanted}': give it in {wanted}")
        low, high = t.number("low"), t.number("high")
        t.done()
        if low is not None and high is not None and low > high:
            raise ConfigError(f"{path}: limit '{name}' has low {low} above high {high}")
        for m in matches:
            (wildcard if name.endswith(".*") else exact)[m] = (low, high)
    root.done()
    return {**wildcard, **exact}


def _leaf_tables(name: str, value: object) -> list[str]:
    """The dotted names of the innermost tables under ``name``: what an unquoted heading was meant to say."""
    if not isinstance(value, dict):
        return []
    if not value or not all(isinstance(v, dict) for v in value.values()):
        return [name]
    return [leaf for key, v in value.items() for leaf in _leaf_tables(f"{name}.{key}", v)]


def _unquoted_heading(path: str, name: str, value: object, specs: dict[str, MeasurementSpec]) -> str | None:
    """The sentence for ``[accel.zero_g_offset.x]`` written without quotes, which TOML reads as three nested
    tables (``accel`` > ``zero_g_offset`` > ``x``): the measurement name must be quoted, shown corrected."""
    meant = [leaf for leaf in _leaf_tables(name, value) if leaf != name and _matching(leaf, specs)]
    if not meant:
        return None
    corrected = ", ".join(f'["{leaf}"]' for leaf in meant)
    unquoted = ", ".join(f"[{leaf}]" for leaf in meant)
    return (f"{path}: the heading {unquoted} is read by TOML as nested tables, not as a measurement name: quote "
            f"the name, as {corrected}")


def _matching(name: str, specs: dict[str, MeasurementSpec]) -> list[str]:
    if name.endswith(".*"):
        return [s for s in specs if s.startswith(name[:-1])]
    return [name] if name in specs else []


def apply_limits(specs: Iterable[MeasurementSpec], defaults_path: Path,
                 overrides: Iterable[Path | tuple[dict, str]] = ()) -> dict[str, MeasurementSpec]:
    """The procedure's measurement specs with their limits filled in from the files.

    ``defaults_path`` is the procedure's default limits file (its descriptor's ``default_limits``, the
    ``limits.toml`` in its folder); ``overrides`` are limit files, or (table, source) pairs such as a station's
    ``[limits.<procedure>]``, applied in order over the defaults.
    """
    by_name = {s.name: s for s in specs}
    path = Path(defaults_path)
    defaults = _read_limits(path, by_name)
    missing = sorted(set(by_name) - set(defaults))
    if missing:
        raise ConfigError(f"{path}: no default limit for {', '.join(missing)}")
    for override in overrides:
        if isinstance(override, tuple):
            defaults.update(_parse_limits(override[0], override[1], by_name))
        else:
            defaults.update(_read_limits(Path(override), by_name))
    return {name: spec.with_limits(*defaults[name]) for name, spec in by_name.items()}
