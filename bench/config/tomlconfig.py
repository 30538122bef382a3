"""Strict reading of the bench's TOML files (profiles, limits, stations).

A typo in a key must not be silently ignored, so every table is read through
a :class:`Table` that checks types, names the file and the dotted key in its
errors, and complains about keys nobody asked for. The frames' vectors and
rotations every file holds are read here too, checked once.
"""

from __future__ import annotations

import difflib
import math
import re
import stat
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from bench.errors import ConfigError

IDENTITY_3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
T = TypeVar("T")
MAX_CONFIG_BYTES = 1024 * 1024  # 1 MiB: a profile, station, limit or calibration file is a few kilobytes


def read_config_file(path: str | Path, what: str) -> bytes:
    """The bytes of a configuration file, refusing what is not one.

    ``/dev/zero`` or a huge file must not be read until memory runs out, and a
    FIFO or a terminal would block the command forever: only a regular file
    of at most :data:`MAX_CONFIG_BYTES` is read (at most one byte more than
    that, to tell).
    """
    path = Path(path)
    try:
        mode = path.stat().st_mode
        if stat.S_ISDIR(mode):
            raise IsADirectoryError
        if not stat.S_ISREG(mode):
            raise ConfigError(f"the {what} path {path} is not a regular file (a device, a pipe or a socket): "
                              "name a file")
        with path.open("rb") as fh:
            data = fh.read(MAX_CONFIG_BYTES + 1)
    except FileNotFoundError:
        raise ConfigError(f"the {what} file {path} does not exist: check the path") from None
    except IsADirectoryError:
        raise ConfigError(f"the {what} path {path} is a folder, not a file: name the file") from None
    except PermissionError:
        raise ConfigError(f"the {what} file {path} cannot be read (permission denied)") from None
    except OSError as exc:
        raise ConfigError(f"the {what} file {path} cannot be read ({exc.strerror or exc}): check the path and "
                          "the device") from None
    if len(data) > MAX_CONFIG_BYTES:
        raise ConfigError(f"the {what} file {path} is larger than {MAX_CONFIG_BYTES // (1024 * 1024)} MiB, far "
                          "more than any configuration file: check the path")
    return data


def load_toml(path: str | Path, what: str) -> dict[str, Any]:
    path = Path(path)
    data = read_config_file(path, what)
    try:
        return tomllib.loads(data.decode("utf-8"))
    except UnicodeDecodeError:
        raise ConfigError(f"the {what} file {path} is not UTF-8 text: save it as UTF-8 TOML") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"the {what} file {path} is not valid TOML ({exc}): "
                          f"{_unquoted_heading_fix(data, exc) or 'fix the syntax'}") from None
    except RecursionError:  # tomllib recurses into nested arrays and tables
        raise ConfigError(f"the {what} file {path} nests arrays or tables too deeply to read: no bench "
                          "configuration needs more than a few levels") from None


_ERROR_LINE = re.compile(r"at line (\d+)")
_BARE_HEADING = re.compile(r"^\[\s*([^\[\]\"']+?)\s*\]\s*(#.*)?$")


def _unquoted_heading_fix(data: bytes, exc: tomllib.TOMLDecodeError) -> str | None:
    """For a heading such as ``[light.lamp_error_deg.*]`` that TOML cannot read unquoted: the quoted form."""
    found = _ERROR_LINE.search(str(exc))
    lines = data.decode("utf-8", "replace").splitlines()
    if found is None or not 1 <= int(found.group(1)) <= len(lines):
        return None
    heading = _BARE_HEADING.match(lines[int(found.group(1)) - 1].strip())
    if heading is None:
        return None
    return (f"a name with characters other than letters, digits, '-' and '_' must be quoted, as "
            f"[\"{heading.group(1)}\"]")


def _is_number(value: Any) -> bool:
    """A finite TOML number (a bool is not one, though Python counts it as an int)."""
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value)


def _is_list(value: Any, length: int) -> bool:
    return isinstance(value, list) and len(value) == length


def _is_numbers(value: Any, length: int) -> bool:
    """A list of ``length`` finite numbers (a vector, a matrix's row)."""
    return _is_list(value, length) and all(_is_number(v) for v in value)


class Table:
    """One TOML table being read. Call :meth:`done` when finished to reject unknown keys."""

    def __init__(self, data: dict[str, Any], source: str | Path, prefix: str = ""):
        if not isinstance(data, dict):
            raise ConfigError(f"{source}: '{prefix or 'the file'}' must be a table")
        self.data = data
        self.source = str(source)
        self.prefix = prefix
        self._used: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.prefix}.{name}" if self.prefix else name

    def _fail(self, name: str, problem: str) -> ConfigError:
        return ConfigError(f"{self.source}: key '{self.key(name)}' {problem}")

    def has(self, name: str) -> bool:
        return name in self.data

    def _take(self, name: str, required: bool) -> Any:
        self._used.add(name)
        if name not in self.data:
            if required:
                near = difflib.get_close_matches(name, [k for k in self.data if isinstance(k, str)], n=1, cutoff=0.7)
                hint = f" (is '{self.key(near[0])}' a misspelling of it?)" if near else ""
                raise self._fail(name, f"is required but missing{hint}")
            return None
        return self.data[name]

    def _checked(self, name: str, required: bool, ok: Callable[[Any], bool], what: str) -> Any:
        """The key's value if present (None if absent), refused unless ``ok(value)``: "must be {what}"."""
        value = self._take(name, required)
        if value is not None and not ok(value):
            raise self._fail(name, f"must be {what}, not {value!r}")
        return value

    def table(self, name: str, required: bool = False) -> Table:
        value = self._take(name, required)
        if value is None:
            value = {}
        if not isinstance(value, dict):
            raise self._fail(name, f"must be a table, not {type(value).__name__}")
        return Table(value, self.source, self.key(name))

    def each(self, name: str, read: Callable[[Table], T]) -> list[T]:
        """An array of tables (``[[name]]``), each read by ``read`` and then checked for unknown keys."""
        items = []
        for t in self.tables(name):
            items.append(read(t))
            t.done()
        return items

    def tables(self, name: str) -> list[Table]:
        """An array of tables (``[[name]]``)."""
        value = self._take(name, False) or []
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise self._fail(name, "must be an array of tables ([[...]])")
        return [Table(v, self.source, f"{self.key(name)}[{i}]") for i, v in enumerate(value)]

    def free_table(self, name: str) -> dict[str, Any]:
        """A table whose keys are not known here (checked by whoever uses them), as a plain dict."""
        value = self._take(name, False)
        if value is None:
            return {}
        if not isinstance(value, dict):
            raise self._fail(name, f"must be a table, not {type(value).__name__}")
        return dict(value)

    def boolean(self, name: str, default: bool | None = None, required: bool = False) -> bool | None:
        value = self._checked(name, required, lambda v: isinstance(v, bool), "true or false")
        return default if value is None else value

    def string(self, name: str, default: str | None = None, required: bool = False) -> str | None:
        value = self._checked(name, required, lambda v: isinstance(v, str), "a string")
        return default if value is None else value

    def number(self, name: str, default: float | None = None, required: bool = False,
               low: float | None = None, high: float | None = None) -> float | None:
        value = self._checked(name, required, _is_number, "a finite number")
        if value is None:
            return default
        if low is not None and value < low:
            raise self._fail(name, f"must be at least {low}, not {value!r}")
        if high is not None and value > high:
            raise self._fail(name, f"must be at most {high}, not {value!r}")
        return float(value)

    def integer(self, name: str, default: int | None = None, required: bool = False,
                low: int | None = None, high: int | None = None) -> int | None:
        value = self._checked(name, required, lambda v: isinstance(v, int) and not isinstance(v, bool),
                              "a whole number")
        if value is None:
            return default
        if (low is not None and value < low) or (high is not None and value > high):
            raise self._fail(name, f"must be within {low}..{high}, not {value!r}")
        return value

    def vector(self, name: str, length: int, default: list[float] | None = None) -> list[float] | None:
        value = self._checked(name, False, lambda v: _is_numbers(v, length), f"a list of {length} numbers")
        return default if value is None else [float(v) for v in value]

    def matrix(self, name: str, rows: int, cols: int,
               default: list[list[float]] | None = None) -> list[list[float]] | None:
        value = self._checked(name, False, lambda m: _is_list(m, rows) and all(_is_numbers(r, cols) for r in m),
                              f"a {rows}x{cols} list of lists of numbers")
        return default if value is None else [[float(v) for v in r] for r in value]

    def done(self) -> None:
        unknown = sorted(set(self.data) - self._used)
        if unknown:
            names = ", ".join(f"'{self.key(k)}'" for k in unknown)
            raise ConfigError(f"{self.source}: unknown key {names}: check the spelling against the documentation")


def read_unit_vector(t: Table, name: str) -> np.ndarray:
    """A direction (any non-zero length), returned normalised."""
    v = np.array(t.vector(name, 3) or [0.0, 0.0, 0.0])
    norm = np.linalg.norm(v)
    if norm < 1e-9:
        raise ConfigError(f"{t.source}: key '{t.key(name)}' is required and must be a non-zero vector")
    return v / norm


def read_rotation(t: Table, name: str) -> np.ndarray:
    """A 3×3 rotation matrix (identity when absent), checked orthonormal with determinant +1."""
    m = np.array(t.matrix(name, 3, 3, IDENTITY_3))
    if not np.allclose(m @ m.T, np.eye(3), atol=1e-6) or np.linalg.det(m) < 0:
        raise ConfigError(f"{t.source}: key '{t.key(name)}' must be a rotation matrix (orthonormal, det +1)")
    return m
