"""A small JSON-schema subset compiled into plain Python checks: the engine under :mod:`bench.log.values`.

Supports what the log's schemas use (type, with null; properties, required,
additionalProperties; enum; items, minItems, maxItems; minimum, maximum;
maxLength; base64 content) plus ``x-check`` (a predicate on a well-typed
value), ``x-nan`` (NaN allowed: a result the run could not compute) and
``x-describe`` (the words for the sentence). A failure raises :class:`Bad`
with the path to the value; nothing is allocated for values that pass.
"""

from __future__ import annotations

import base64
import binascii
import json
from collections.abc import Callable
from typing import Any

from bench.log import specs as specs

MAX_DEPTH = 32  # nesting of free-form objects (event fields, prompt context): the bench writes at most 4
MAX_SHOWN = 40  # characters of a bad value quoted in the sentence


class Bad(Exception):
    """A value that fails its check: where it is (keys and indexes), what it is, what was expected."""

    def __init__(self, path: tuple, value: Any, expected: str, missing: bool = False):
        super().__init__(expected)
        self.path, self.value, self.expected, self.missing = path, value, expected, missing


def field_name(path: tuple) -> str:
    """``fields.poses[1].name``; a key from the log that is not a short printable name is shown quoted."""
    out = ""
    for part in path:
        if isinstance(part, int):
            out += f"[{part}]"
            continue
        if not (part.isprintable() and 0 < len(part) <= MAX_SHOWN and " " not in part):
            part = show(part)
        out += f".{part}" if out else part
    return out


def show(value: Any) -> str:
    """A short, printable rendering of a bad value (control characters escaped, long values cut)."""
    if isinstance(value, bool) or value is None:
        return json.dumps(value)
    if isinstance(value, int) and abs(value) >= 10 ** 18:
        return f"an integer of {len(str(abs(value))) if value.bit_length() < 13000 else 'thousands of'} digits"
    if isinstance(value, float):
        return repr(value)
    try:
        text = json.dumps(value, ensure_ascii=True, allow_nan=True)
    except (ValueError, RecursionError, TypeError):
        text = f"a {type(value).__name__}"
    return text if len(text) <= MAX_SHOWN else text[:MAX_SHOWN - 3] + "..."


Check = Callable[[Any, tuple], None]


def describe(spec: dict[str, Any]) -> str:
    """What a value of this schema looks like, in words, for the sentence."""
    if "x-describe" in spec:
        return spec["x-describe"]
    types = spec.get("type", [])
    types = [types] if isinstance(types, str) else list(types)
    words = [_describe_one(spec, t) for t in types if t != "null"] or ["a value"]
    if "null" in types:
        words.append("null")
    return " or ".join(words)


def _describe_one(spec: dict[str, Any], kind: str) -> str:
    if "enum" in spec:
        return "one of " + ", ".join(json.dumps(v) for v in spec["enum"])
    if kind in ("integer", "number"):
        low, high = spec.get("minimum"), spec.get("maximum")
        noun = "an integer" if kind == "integer" else "a finite number"
        if low is not None and high is not None and (low, high) != (-specs.MAX_NUMBER, specs.MAX_NUMBER):
            return f"{noun} {low:g}..{high:g}"
        return noun
    if kind == "string":
        if spec.get("contentEncoding") == "base64":
            return "base64 text"
        return f"text of at most {spec.get('maxLength', specs.MAX_TEXT)} characters"
    if kind == "array":
        n, m = spec.get("minItems"), spec.get("maxItems")
        item = describe(spec.get("items", {})).removeprefix("a ").removeprefix("an ")
        count = (f"{n}" if n is not None and n == m else f"{n} to {m}" if n and m is not None
                 else f"at most {m}" if m is not None else "some")
        return f"a list of {count} ({item})"
    if kind == "boolean":
        return "true or false"
    return "a JSON object"


def compile_spec(spec: dict[str, Any]) -> Check:
    types = spec.get("type", [])
    types = {types} if isinstance(types, str) else set(types)
    expected = describe(spec)
    checks: dict[type, Check] = {}
    if "boolean" in types:
        checks[bool] = lambda value, path: None
    if "integer" in types or "number" in types:
        checks[int] = _number_check(spec, expected, integer="number" not in types)
    if "number" in types:
        checks[float] = _number_check(spec, expected, integer=False)
    if "string" in types:
        checks[str] = _string_check(spec, expected)
    if "array" in types:
        checks[list] = _array_check(spec, expected)
    if "object" in types:
        checks[dict] = _object_check(spec, expected)
    nullable = "null" in types
    extra = spec.get("x-check")

    def check(value: Any, path: tuple) -> None:
        if value is None:
            if nullable:
                return
            raise Bad(path, value, expected)
        typed = checks.get(type(value))
        if typed is None:
            raise Bad(path, value, expected)
        typed(value, path)
        if extra is not None and not extra(value):
            raise Bad(path, value, expected)

    return check


def _number_check(spec, expected: str, integer: bool) -> Check:
    low = spec.get("minimum", -specs.MAX_NUMBER)
    high = spec.get("maximum", specs.MAX_NUMBER)
    enum = set(spec["enum"]) if "enum" in spec else None
    nan_allowed = spec.get("x-nan", False)

    def check(value, path):
        if integer and type(value) is not int:
            raise Bad(path, value, expected)
        if nan_allowed and value != value:
            return
        if not low <= value <= high or (enum is not None and value not in enum):  # NaN compares false
            raise Bad(path, value, expected)

    return check


def _string_check(spec, expected: str) -> Check:
    longest = spec.get("maxLength", specs.MAX_TEXT)
    enum = set(spec["enum"]) if "enum" in spec else None
    max_bytes = spec.get("x-maxBytes", specs.MAX_TEXT) if spec.get("contentEncoding") == "base64" else None

    def check(value, path):
        if len(value) > longest or (enum is not None and value not in enum):
            raise Bad(path, value, expected)
        if max_bytes is not None:
            try:
                decoded = base64.b64decode(value, validate=True)
            except (binascii.Error, ValueError):
                raise Bad(path, value, expected) from None
            if len(decoded) > max_bytes:
                raise Bad(path, value, f"base64 text of at most {max_bytes} bytes")

    return check


def _array_check(spec, expected: str) -> Check:
    low, high = spec.get("minItems", 0), spec.get("maxItems", specs.MAX_ITEMS)
    item = compile_spec(spec["items"]) if "items" in spec else _free_check

    def check(value, path):
        if not low <= len(value) <= high:
            raise Bad(path, value, expected)
        for i, v in enumerate(value):
            try:
                item(v, ())
            except Bad as bad:  # the path is built only on the way out of a failure: no tuples on success
                bad.path = (*path, i, *bad.path)
                raise

    return check


def _object_check(spec, expected: str) -> Check:
    properties = {k: compile_spec(v) for k, v in spec.get("properties", {}).items()}
    required = [(k, describe(spec["properties"].get(k, {}))) for k in spec.get("required", [])]
    values = compile_spec(spec["additionalProperties"]) if isinstance(spec.get("additionalProperties"), dict) \
        else None
    free = not properties and values is None

    def check(value, path):
        for key, what in required:
            if key not in value:
                raise Bad((*path, key), None, what, missing=True)
        if free:
            _free_check(value, path)
            return
        for key, v in value.items():
            known = properties.get(key)
            if known is None and values is not None:
                if len(key) > specs.MAX_NAME:
                    raise Bad(path, key, f"keys of at most {specs.MAX_NAME} characters")
                known = values
            if known is None:
                continue
            try:
                known(v, ())
            except Bad as bad:  # the path is built only on the way out of a failure
                bad.path = (*path, key, *bad.path)
                raise

    return check


def _free_check(value: Any, path: tuple) -> None:
    """A free-form value (event fields, prompt context): bounded nesting, text and numbers JSON can hold."""
    stack = [(value, path, 0)]
    while stack:
        v, p, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise Bad(p, v, f"at most {MAX_DEPTH} levels of nesting")
        if isinstance(v, dict):
            stack.extend((x, (*p, k), depth + 1) for k, x in v.items())
        elif isinstance(v, list):
            stack.extend((x, (*p, i), depth + 1) for i, x in enumerate(v))
        elif isinstance(v, str) and len(v) > specs.MAX_TEXT:
            raise Bad(p, v, f"text of at most {specs.MAX_TEXT} characters")
        elif type(v) is int and abs(v) > specs.MAX_NUMBER:
            raise Bad(p, v, "a number of sane size")
