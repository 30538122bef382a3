"""Every value read from a run log is checked for type and range before any code uses it.

A log that passes its CRC checks can still hold a value no bench ever wrote
(edited, written by another tool, or by an older bench with a bug). Without
a check such a value surfaces far away as a KeyError or an OverflowError,
which the CLI can only call "a bench software bug". Here each value meets the
type, the keys, the enum and the array length of the topic's JSON schema in
:mod:`bench.log.schema`, plus the range the code relies on (:mod:`bench.log.specs`),
and a bad one ends in one sentence naming the log, the message and the field.
What only one procedure's log holds (its result data, the events it reads
back, its options) is checked against that procedure's own specs, from the
descriptor the caller hands in (``descriptor=``, or ``named_procedure`` on a
lookup the command line passes); without one, the generic parts only.

The checks are compiled once into plain Python closures by
:mod:`bench.log.checks` (no jsonschema on the hot paths): a message costs a
few microseconds.
"""

from __future__ import annotations

import base64
import json
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.devices.capabilities import Imu, LightSensor, Magnetometer
from bench.devices.parts import KINDS, known
from bench.errors import LogError
from bench.log import specs as specs
from bench.log.checks import Bad, Check, compile_spec, field_name, show
from bench.log.imu_samples import BATCH_TOPIC, batch_length, column_lengths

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
_RESULT_CHECK = compile_spec(specs.RESULT_DOCUMENT)
_MEASUREMENTS = compile_spec({"type": "array", "items": specs.RESULT_MEASUREMENT})
_RUN_CHECK = compile_spec(specs.RUN_METADATA)
_OPTIONS_CHECK = compile_spec(specs.RUN_OPTIONS)
_WIRING_CHECK = compile_spec(specs.RUN_WIRING)
_FREE_OBJECT = compile_spec({"type": "object"})

Lookup = Callable[[str], Any]  # a procedure's name -> its descriptor (bench.run.descriptor), None when unknown


@dataclass(frozen=True)
class _Procedure:
    """One procedure's checks, compiled once from its descriptor (its ProcedureSpecs and options dataclass)."""

    options: Check
    events: dict[str, Check]
    data: Check | None
    early_data: Check | None  # the data of a run stopped before its main list had an entry
    main: str


_COMPILED: dict[int, tuple[Any, _Procedure]] = {}  # id(descriptor) -> (descriptor, kept so the id stays its)


def _procedure(descriptor: Any) -> _Procedure:
    cached = _COMPILED.get(id(descriptor))
    if cached is not None and cached[0] is descriptor:
        return cached[1]
    own = descriptor.log_specs() if descriptor.log_specs is not None else specs.ProcedureSpecs()
    data = own.result_data
    compiled = _Procedure(compile_spec(specs.options_spec(descriptor.options)),
                          {name: compile_spec(spec) for name, spec in own.events.items()},
                          None if data is None else compile_spec(data),
                          None if data is None else compile_spec({**data, "required": []}), own.result_main)
    _COMPILED[id(descriptor)] = (descriptor, compiled)
    return compiled


def named_procedure(lookup: Lookup | None, document: Any) -> Any:
    """The descriptor of the procedure a run's metadata or result document names (None: no lookup, no name,
    or a procedure this installation lacks). Safe on an unchecked value: it only reads a text name."""
    name = document.get("procedure") if isinstance(document, dict) else None
    return lookup(name) if lookup is not None and isinstance(name, str) else None


def _own(descriptor: Any, document: dict) -> Any:
    """``descriptor`` if the (checked) document is of its procedure: another's specs are never applied."""
    return descriptor if descriptor is not None and document.get("procedure") == descriptor.name else None


def validate_message(topic: str, message: Any, where: str, max_read_bytes: int = specs.MAX_READ_BYTES,
                     descriptor: Any = None) -> dict:
    """``message`` of ``topic`` as the code may use it; otherwise LogValueError with the sentence.

    With ``descriptor`` (the log's procedure), the fields of the /procedure/event events it reads back are
    checked too, and a /result of that procedure down to its data. Topics the bench does not know are only held
    to be bounded JSON objects.
    """
    run_check(_TOPIC_CHECKS.get(topic, _FREE_OBJECT), message, where)
    if topic == "/bus/transaction":
        _transaction(message, where, max_read_bytes)
    elif topic == BATCH_TOPIC and batch_length(message) is None:
        n = len(message["sample_time"])
        column, length = next((c, k) for c, k in column_lengths(message).items() if k != n)
        raise LogValueError(f"{where} has {length} samples in {'.'.join(column)} where sample_time has {n} (element i "
                            f"of every column is sample i): {DAMAGED}")
    elif topic == "/procedure/event":
        validate_event(message, where, descriptor)
    elif topic == "/result":
        validate_result_document(message, where, descriptor)
    return message


def validate_event(event: dict, where: str, descriptor: Any) -> dict:
    """The fields of a (checked) /procedure/event event that ``descriptor``'s procedure reads back."""
    if descriptor is not None:
        fields = _procedure(descriptor).events.get(event["event"])
        if fields is not None:
            run_check(fields, event.get("fields", {}), f"{where} ({event['event']} event fields)")
    return event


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


def validate_result_document(doc: Any, where: str, descriptor: Any = None) -> dict:
    """The /result document (result.json without the log's hash), checked down to what the reports read: with
    the descriptor of its procedure, its data too."""
    run_check(_RESULT_CHECK, doc, where)
    own = _own(descriptor, doc)
    if own is None:
        return doc
    checks, data = _procedure(own), doc.get("data") or {}
    started = (isinstance(data, dict) and bool(data.get(checks.main, None))) if checks.main else True
    check = checks.data if started else checks.early_data
    if check is not None:
        run_check(check, data, f"{where} (its {doc['procedure']} data)")
    return doc


def validate_run_metadata(meta: Any, where: str, descriptor: Any = None) -> dict[str, str]:
    """The ``run`` metadata record: bounded text everywhere, numbers that parse, options and wiring JSON (the
    options as the descriptor of the run's procedure declares them, when given one)."""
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
        run_options(meta, where, _own(descriptor, meta))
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


def run_options(meta: dict[str, str], where: str, descriptor: Any = None) -> dict[str, Any]:
    """The run's procedure options (JSON in the run metadata), checked: against ``descriptor``'s options
    dataclass when given (the procedure's), else only as a bounded JSON object."""
    options = parse_json(meta["options"], f"{where} options")
    run_check(_OPTIONS_CHECK, options, f"{where} options")
    if descriptor is not None:
        run_check(_procedure(descriptor).options, options, f"{where} options")
    return options


def run_wiring(meta: dict[str, str], where: str) -> dict[str, Any]:
    """The unit's wiring (JSON in the run metadata), checked: addresses, channels, unit normals, unique faces."""
    wiring = parse_json(meta["wiring"], f"{where} wiring")
    run_check(_WIRING_CHECK, wiring, f"{where} wiring")
    for key in ("face", "mux_channel"):
        seen = [f[key] for f in wiring["faces"]]
        if len(set(seen)) != len(seen):
            fail(f"{where} wiring", ("faces",), seen, f"each face with its own {key}")
    _registered_part(wiring, ("imu_part",), Imu, where)
    _registered_part(wiring, ("magnetometer_part",), Magnetometer, where)
    for i in range(len(wiring["faces"])):
        _registered_part(wiring, ("faces", i, "part"), LightSensor, where)
    return wiring


def _registered_part(wiring: dict[str, Any], path: tuple, capability: type, where: str) -> None:
    """A part the wiring names (absent in a log older than the parts: the default) is one registered here."""
    value: Any = wiring
    for key in path:
        value = value[key] if isinstance(key, int) else value.get(key)
    if value is not None and value not in known(capability):
        fail(f"{where} wiring", path, value, f"a registered {KINDS[capability]} part ({', '.join(known(capability))})")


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
