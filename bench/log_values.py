"""Every value read from a run log is checked for type and range before any code uses it.

A log that passes its CRC checks can still hold a value no bench ever wrote
(edited, written by another tool, or by an older bench with a bug). Without
a check such a value surfaces far away as a KeyError or an OverflowError,
which the CLI can only call "a bench software bug". Here each value meets the
type, the keys, the enum and the array length of the topic's JSON schema in
:mod:`bench.log_schema`, plus the range the code relies on (:mod:`bench.log_specs`),
and a bad one ends in one sentence naming the log, the message and the field.

The checks are compiled once into plain Python closures (no jsonschema on
the hot paths): a message costs a few microseconds.
"""

from __future__ import annotations

import base64
import binascii
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bench import log_specs as specs
from bench.logfile import LogError

DAMAGED = "the log is damaged or was not written by adcs-bench"
MAX_DEPTH = 32  # nesting of free-form objects (event fields, prompt context): the bench writes at most 4
MAX_SHOWN = 40  # characters of a bad value quoted in the sentence


class LogValueError(LogError):
    """A value in a log that no bench run could have written (exit 3)."""


class _Bad(Exception):
    """Raised inside the compiled checks; turned into a LogValueError with the sentence at the top."""

    def __init__(self, path: tuple, value: Any, expected: str, missing: bool = False):
        super().__init__(expected)
        self.path, self.value, self.expected, self.missing = path, value, expected, missing


def _field_name(path: tuple) -> str:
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


def sentence(where: str, bad: _Bad) -> str:
    name = _field_name(bad.path)
    if bad.missing:
        return f"{where} lacks {name} (expected {bad.expected}): {DAMAGED}"
    if not bad.path:
        return f"{where} is {show(bad.value)} (expected {bad.expected}): {DAMAGED}"
    return f"{where} has {name} {show(bad.value)} (expected {bad.expected}): {DAMAGED}"


def fail(where: str, path: tuple, value: Any, expected: str):
    """Raise the one sentence for a value found wrong by a check outside the compiled schemas."""
    raise LogValueError(sentence(where, _Bad(path, value, expected)))


def parse_json(data: bytes | str, where: str) -> Any:
    """JSON from a log; text that is no JSON (or nests too deep, or has a 5,000-digit number) is one sentence."""
    try:
        return json.loads(data)
    except (ValueError, RecursionError, UnicodeDecodeError) as exc:
        why = "it nests too deeply" if isinstance(exc, RecursionError) else str(exc).split(":")[0][:80]
        raise LogValueError(f"{where} is not valid JSON ({why}): {DAMAGED}") from None


# --------------------------------------------------------------------------- compiling a schema into a check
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
        count = f"{n}" if n is not None and n == m else f"at most {m}" if m is not None else "some"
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
            raise _Bad(path, value, expected)
        typed = checks.get(type(value))
        if typed is None:
            raise _Bad(path, value, expected)
        typed(value, path)
        if extra is not None and not extra(value):
            raise _Bad(path, value, expected)

    return check


def _number_check(spec, expected: str, integer: bool) -> Check:
    low = spec.get("minimum", -specs.MAX_NUMBER)
    high = spec.get("maximum", specs.MAX_NUMBER)
    enum = set(spec["enum"]) if "enum" in spec else None
    nan_allowed = spec.get("x-nan", False)

    def check(value, path):
        if integer and type(value) is not int:
            raise _Bad(path, value, expected)
        if nan_allowed and value != value:
            return
        if not low <= value <= high or (enum is not None and value not in enum):  # NaN compares false
            raise _Bad(path, value, expected)

    return check


def _string_check(spec, expected: str) -> Check:
    longest = spec.get("maxLength", specs.MAX_TEXT)
    enum = set(spec["enum"]) if "enum" in spec else None
    max_bytes = spec.get("x-maxBytes", specs.MAX_TEXT) if spec.get("contentEncoding") == "base64" else None

    def check(value, path):
        if len(value) > longest or (enum is not None and value not in enum):
            raise _Bad(path, value, expected)
        if max_bytes is not None:
            try:
                decoded = base64.b64decode(value, validate=True)
            except (binascii.Error, ValueError):
                raise _Bad(path, value, expected) from None
            if len(decoded) > max_bytes:
                raise _Bad(path, value, f"base64 text of at most {max_bytes} bytes")

    return check


def _array_check(spec, expected: str) -> Check:
    low, high = spec.get("minItems", 0), spec.get("maxItems", specs.MAX_ITEMS)
    item = compile_spec(spec["items"]) if "items" in spec else _free_check

    def check(value, path):
        if not low <= len(value) <= high:
            raise _Bad(path, value, expected)
        for i, v in enumerate(value):
            try:
                item(v, ())
            except _Bad as bad:  # the path is built only on the way out of a failure: no tuples on success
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
                raise _Bad((*path, key), None, what, missing=True)
        if free:
            _free_check(value, path)
            return
        for key, v in value.items():
            known = properties.get(key)
            if known is None and values is not None:
                if len(key) > specs.MAX_NAME:
                    raise _Bad(path, key, f"keys of at most {specs.MAX_NAME} characters")
                known = values
            if known is None:
                continue
            try:
                known(v, ())
            except _Bad as bad:  # the path is built only on the way out of a failure
                bad.path = (*path, key, *bad.path)
                raise

    return check


def _free_check(value: Any, path: tuple) -> None:
    """A free-form value (event fields, prompt context): bounded nesting, text and numbers JSON can hold."""
    stack = [(value, path, 0)]
    while stack:
        v, p, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise _Bad(p, v, f"at most {MAX_DEPTH} levels of nesting")
        if isinstance(v, dict):
            stack.extend((x, (*p, k), depth + 1) for k, x in v.items())
        elif isinstance(v, list):
            stack.extend((x, (*p, i), depth + 1) for i, x in enumerate(v))
        elif isinstance(v, str) and len(v) > specs.MAX_TEXT:
            raise _Bad(p, v, f"text of at most {specs.MAX_TEXT} characters")
        elif type(v) is int and abs(v) > specs.MAX_NUMBER:
            raise _Bad(p, v, "a number of sane size")


def run_check(check: Check, value: Any, where: str) -> None:
    try:
        check(value, ())
    except _Bad as bad:
        raise LogValueError(sentence(where, bad)) from None


# --------------------------------------------------------------------------- the public validators
_TOPIC_CHECKS = {name: compile_spec(spec) for name, spec in specs.TOPIC_SPECS.items()}
_EVENT_CHECKS = {name: compile_spec(spec) for name, spec in specs.EVENT_FIELDS.items()}
_RESULT_CHECK = compile_spec(specs.RESULT_DOCUMENT)
_DATA_CHECKS = {name: compile_spec(spec) for name, spec in specs.RESULT_DATA.items()}
_MEASUREMENTS = compile_spec({"type": "array", "items": specs.RESULT_MEASUREMENT})
_RUN_CHECK = compile_spec(specs.RUN_METADATA)
_OPTIONS_CHECK = compile_spec(specs.RUN_OPTIONS)
_WIRING_CHECK = compile_spec(specs.RUN_WIRING)
_FREE_OBJECT = compile_spec({"type": "object"})


def validate_message(topic: str, message: Any, where: str, max_read_bytes: int = specs.MAX_READ_BYTES) -> dict:
    """``message`` of ``topic`` as the code may use it; otherwise LogValueError with the sentence.

    /procedure/event fields are checked too for the events replay and re-analysis read, and /result as the
    whole result document. Topics the bench does not know are only held to be bounded JSON objects.
    """
    run_check(_TOPIC_CHECKS.get(topic, _FREE_OBJECT), message, where)
    if topic == "/bus/transaction":
        _transaction(message, where, max_read_bytes)
    elif topic == "/procedure/event":
        fields = _EVENT_CHECKS.get(message["event"])
        if fields is not None:
            run_check(fields, message.get("fields", {}), f"{where} ({message['event']} event fields)")
    elif topic == "/result":
        validate_result_document(message, where)
    return message


def fields_validator(topic: str, keys: tuple[str, ...]) -> Callable[[Any, str], dict]:
    """A check of only ``keys`` of a topic's messages (all required), for a reader that uses no other field."""
    spec = specs.TOPIC_SPECS[topic]
    check = compile_spec({"type": "object", "properties": {k: spec["properties"][k] for k in keys},
                          "required": list(keys)})

    def validate(message: Any, where: str) -> dict:
        run_check(check, message, where)
        return message

    return validate


def _transaction(message: dict, where: str, max_read_bytes: int) -> None:
    if message["read_length"] > max_read_bytes:
        fail(where, ("read_length",), message["read_length"], f"an integer 0..{max_read_bytes}, the bus's "
             "largest read")
    got = len(base64.b64decode(message["read"]))
    if got != (message["read_length"] if message["status"] == "ok" else 0) and not (
            message["status"] != "ok" and got <= message["read_length"]):
        fail(where, ("read",), message["read"], f"{message['read_length']} bytes, as read_length says")


def validate_measurements(measurements: Any, where: str) -> list[dict]:
    """A list of measurement dicts (name, value, unit, limits, outcome) as ``result['measurements']`` holds."""
    run_check(_MEASUREMENTS, measurements, where)
    return measurements


def measurements_from_json(text: str, where: str) -> list[dict]:
    """The ``measurements`` entry of the ``result`` metadata, parsed and checked."""
    return validate_measurements(parse_json(text, where), where)


def validate_result_document(doc: Any, where: str) -> dict:
    """The /result document (result.json without the log's hash), checked down to what the reports read."""
    run_check(_RESULT_CHECK, doc, where)
    data = _DATA_CHECKS.get(doc["procedure"])
    if data is not None:
        run_check(data, doc.get("data") or {}, f"{where} (its {doc['procedure']} data)")
    return doc


def validate_run_metadata(meta: Any, where: str) -> dict[str, str]:
    """The ``run`` metadata record: bounded text everywhere, numbers that parse, options and wiring JSON."""
    run_check(_RUN_CHECK, meta, where)
    if "start_time_unix" in meta:
        _metadata_number(meta, "start_time_unix", where, specs.EPOCH_LOW_S, specs.EPOCH_HIGH_S, "a time")
    if "max_read_bytes" in meta:
        _metadata_number(meta, "max_read_bytes", where, 1, specs.MAX_READ_BYTES, "an integer", integer=True)
    if meta.get("kind") == "simulation":
        if "options" in meta:
            run_check(_FREE_OBJECT, parse_json(meta["options"], f"{where} options"), f"{where} options")
        return meta
    if "options" in meta:
        run_options(meta, where)
    if "wiring" in meta:
        run_wiring(meta, where)
    return meta


def _metadata_number(meta, key, where, low, high, noun, integer=False) -> float:
    text = meta[key]
    try:
        value = int(text) if integer else float(text)
    except ValueError:
        value = None
    if value is None or not low <= value <= high:
        fail(where, (key,), text, f"{noun} {low:g}..{high:g}")
    return value


def run_options(meta: dict[str, str], where: str) -> dict[str, Any]:
    """The run's procedure options (JSON in the run metadata), checked."""
    options = parse_json(meta["options"], f"{where} options")
    run_check(_OPTIONS_CHECK, options, f"{where} options")
    return options


def run_wiring(meta: dict[str, str], where: str) -> dict[str, Any]:
    """The unit's wiring (JSON in the run metadata), checked: addresses, channels, unit normals, unique faces."""
    wiring = parse_json(meta["wiring"], f"{where} wiring")
    run_check(_WIRING_CHECK, wiring, f"{where} wiring")
    for key in ("face", "mux_channel"):
        seen = [f[key] for f in wiring["faces"]]
        if len(set(seen)) != len(seen):
            fail(f"{where} wiring", ("faces",), seen, f"each face with its own {key}")
    return wiring


def start_time(meta: dict[str, str], where: str) -> float:
    """The run's start (s since the Unix epoch) from checked run metadata."""
    if "start_time_unix" not in meta:
        raise LogValueError(f"{where} lacks start_time_unix (expected a time): {DAMAGED}")
    return _metadata_number(meta, "start_time_unix", where, specs.EPOCH_LOW_S, specs.EPOCH_HIGH_S, "a time")


PERMISSION_DENIED = "cannot read {path}: permission denied; ask for read access or copy the file"  # as check_file


def check_readable(path: Path) -> None:
    """One sentence for a log the user may not read (instead of a PermissionError deep in a reader)."""
    if not path.exists() or path.is_dir():
        return
    try:
        if not os.access(path, os.R_OK):
            raise PermissionError(path)
        with open(path, "rb"):
            pass
    except PermissionError:
        raise LogError(PERMISSION_DENIED.format(path=path)) from None
