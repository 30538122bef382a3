"""Every value read from a run log is checked for type and range before any code uses it.

A log that passes its CRC checks can still hold a value no bench ever wrote
(edited, written by another tool, or by an older bench with a bug). Without
a check such a value surfaces far away as a KeyError or an OverflowError,
which the CLI can only call "a bench software bug". Here each value meets the
type, the keys, the enum and the array length of the topic's JSON schema in
:mod:`bench.log.schema`, plus the range the code relies on (:mod:`bench.log.specs`),
and a bad one ends in one sentence naming the log, the message and the field.

The checks are compiled once into plain Python closures by
:mod:`bench.log.checks` (no jsonschema on the hot paths): a message costs a
few microseconds.
"""

from __future__ import annotations

import base64
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bench.errors import LogError
from bench.log import specs as specs
from bench.log.checks import Bad, Check, compile_spec, field_name, show

DAMAGED = "the log is damaged or was not written by adcs-bench"


class LogValueError(LogError):
    """A value in a log that no bench run could have written (exit 3)."""


def sentence(where: str, bad: Bad) -> str:
    name = field_name(bad.path)
    if bad.missing:
        return f"{where} lacks {name} (expected {bad.expected}): {DAMAGED}"
    if not bad.path:
        return f"{where} is {show(bad.value)} (expected {bad.expected}): {DAMAGED}"
    return f"{where} has {name} {show(bad.value)} (expected {bad.expected}): {DAMAGED}"


def fail(where: str, path: tuple, value: Any, expected: str):
    """Raise the one sentence for a value found wrong by a check outside the compiled schemas."""
    raise LogValueError(sentence(where, Bad(path, value, expected)))


def parse_json(data: bytes | str, where: str) -> Any:
    """JSON from a log; text that is no JSON (or nests too deep, or has a 5,000-digit number) is one sentence."""
    try:
        return json.loads(data)
    except (ValueError, RecursionError, UnicodeDecodeError) as exc:
        why = "it nests too deeply" if isinstance(exc, RecursionError) else str(exc).split(":")[0][:80]
        raise LogValueError(f"{where} is not valid JSON ({why}): {DAMAGED}") from None


# --------------------------------------------------------------------------- compiling a schema into a check
def run_check(check: Check, value: Any, where: str) -> None:
    try:
        check(value, ())
    except Bad as bad:
        raise LogValueError(sentence(where, bad)) from None


# --------------------------------------------------------------------------- the public validators
_TOPIC_CHECKS = {name: compile_spec(spec) for name, spec in specs.TOPIC_SPECS.items()}
_EVENT_CHECKS = {name: compile_spec(spec) for name, spec in specs.EVENT_FIELDS.items()}
_RESULT_CHECK = compile_spec(specs.RESULT_DOCUMENT)
_DATA_CHECKS = {name: compile_spec(spec) for name, spec in specs.RESULT_DATA.items()}
_EARLY_DATA_CHECKS = {name: compile_spec({**spec, "required": []}) for name, spec in specs.RESULT_DATA.items()}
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
    procedure, data = doc["procedure"], doc.get("data") or {}
    started = isinstance(data, dict) and bool(data.get(specs.RESULT_DATA_MAIN.get(procedure, ""), None))
    check = (_DATA_CHECKS if started else _EARLY_DATA_CHECKS).get(procedure)
    if check is not None:
        run_check(check, data, f"{where} (its {procedure} data)")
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
