"""What each value in a run log may be: the topics' JSON schemas with the ranges the code relies on.

The schemas of :mod:`bench.log.schema` say the types, keys, enums and array
lengths; this table adds what they cannot (an I2C address is 0..127, a time
lies between 2000 and 2100, a gain is one the TCS34725 has, a direction is a
unit vector) and describes the result document the reports read. What a
procedure's own log holds (its result data, the events it reads back, its
options) each procedure declares in its folder (:class:`ProcedureSpecs`, and
its options dataclass); the builders here are the vocabulary for that.
:mod:`bench.log.values` compiles it all.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bench.config.wiring import MAGNETOMETER_PATHS
from bench.log.foxglove import FRAMEWORK_TWINS, Twin
from bench.log.imu_samples import MAX_BATCH_SAMPLES
from bench.log.schema import ALL_TOPICS, EARLIER_TOPICS, FRAMEWORK_TOPICS, OPERATOR_PROMPT, SIMULATION_TOPICS, Topic
from drivers.tcs34725_registers import GAINS

MAX_TEXT = 10_000  # characters of any text (event messages and error sentences are far shorter)
MAX_NAME = 200  # characters of a name: a face, a pose, a step, a measurement, a serial
MAX_NUMBER = 1e15  # magnitude of any number without a tighter range: beyond every physical value logged here
MAX_ITEMS = 1_000_000  # items of a list without a tighter bound
MAX_READ_BYTES = 65_536  # the largest read any transport moves in one transaction
EPOCH_LOW_S, EPOCH_HIGH_S = 946_684_800.0, 4_102_444_800.0  # 2000-01-01 .. 2100-01-01, s since the Unix epoch
MAX_LAMPS = 64
MAX_FACES = 8  # a TCA9548A has 8 channels
MAX_PATH = 4096  # characters of a path in the options
MAX_REPEATS = 16  # words of a repeatable option (--calibration A --calibration B ...)


def number(low: float = -MAX_NUMBER, high: float = MAX_NUMBER, null: bool = False) -> dict[str, Any]:
    return {"type": ["number", "null"] if null else "number", "minimum": low, "maximum": high}


def result_number(low: float = -MAX_NUMBER, high: float = MAX_NUMBER) -> dict[str, Any]:
    """A number in a result's data: null or NaN where the run could not compute it."""
    return {**number(low, high, null=True), "x-nan": True}


def integer(low: int, high: int, null: bool = False) -> dict[str, Any]:
    return {"type": ["integer", "null"] if null else "integer", "minimum": low, "maximum": high}


def text(longest: int = MAX_TEXT, enum=None, null: bool = False) -> dict[str, Any]:
    spec: dict[str, Any] = {"type": ["string", "null"] if null else "string", "maxLength": longest}
    if enum is not None:
        spec["enum"] = list(enum)
    return spec


def vector(n: int, item: dict[str, Any] | None = None, null: bool = False) -> dict[str, Any]:
    return {"type": ["array", "null"] if null else "array", "items": item or number(), "minItems": n, "maxItems": n}


def listing(item: dict[str, Any], longest: int = MAX_ITEMS, shortest: int = 0) -> dict[str, Any]:
    return {"type": "array", "items": item, "minItems": shortest, "maxItems": longest}


def columns3(item: dict[str, Any]) -> dict[str, Any]:
    """A vector column of a batch message: {"x": [...], "y": [...], "z": [...]}, each 1..MAX_BATCH_SAMPLES items."""
    column = listing(item, MAX_BATCH_SAMPLES, 1)
    return obj({"x": column, "y": column, "z": column}, ["x", "y", "z"])


def obj(properties: dict[str, Any], required=(), null: bool = False) -> dict[str, Any]:
    return {"type": ["object", "null"] if null else "object", "properties": properties, "required": list(required)}


def mapping(values: dict[str, Any]) -> dict[str, Any]:
    """An object whose keys are names (faces) and whose values all have one schema."""
    return {"type": "object", "additionalProperties": values}


def _is_unit(v) -> bool:
    return abs(math.sqrt(sum(x * x for x in v)) - 1.0) <= 1e-3


def _is_rotation(m) -> bool:
    a = np.asarray(m, float)
    return bool(np.allclose(a @ a.T, np.eye(3), atol=1e-4)) and abs(float(np.linalg.det(a)) - 1.0) <= 1e-4


def _is_invertible(m) -> bool:
    return abs(float(np.linalg.det(np.asarray(m, float)))) >= 1e-6


TIME = {**number(EPOCH_LOW_S, EPOCH_HIGH_S), "x-describe": "a time from 2000 to 2100 (s since the Unix epoch)"}
BOOL = {"type": "boolean"}
NAME = text(MAX_NAME)
UNIT_VECTOR = {**vector(3, number(-1.001, 1.001)), "x-check": _is_unit,
               "x-describe": "a unit vector of 3 numbers"}
MATRIX3 = vector(3, vector(3))
ROTATION = {**MATRIX3, "x-check": _is_rotation, "x-describe": "a 3×3 rotation matrix"}
INVERTIBLE = {**MATRIX3, "x-check": _is_invertible, "x-describe": "an invertible 3×3 matrix"}
COUNT16 = integer(-32768, 32767)
COUNTS16 = vector(3, COUNT16)
FIELD_UT = vector(3, number(-1e4, 1e4))  # µT: the AK8963 reads ±4912 µT
QUATERNION = vector(4, number(-1.001, 1.001))
OUTCOMES = ["PASS", "FAIL", "ERROR", "ABORTED"]

# Per topic: the ranges added to the log_schema property of the same name.
RANGES: dict[str, dict[str, dict[str, Any]]] = {
    "/bus/transaction": {"seq": integer(0, 2 ** 53), "time": TIME, "end": TIME, "bus": text(1000),
                         "address": integer(0, 127),
                         "write": {"maxLength": 4 * MAX_READ_BYTES, "x-maxBytes": MAX_READ_BYTES},
                         "read_length": integer(0, MAX_READ_BYTES),
                         "read": {"maxLength": 4 * MAX_READ_BYTES, "x-maxBytes": MAX_READ_BYTES}},
    "/imu/sample": {"sample_time": TIME, "accel_counts": COUNTS16, "gyro_counts": COUNTS16,
                    "temperature_counts": integer(-32768, 32767), "accel_g": vector(3, number(-64, 64)),
                    "gyro_dps": vector(3, number(-1e4, 1e4)), "temperature_c": number(-300, 300),
                    "position": NAME, "phase": NAME},
    "/imu/samples": {"sample_time": listing(TIME, MAX_BATCH_SAMPLES, 1), "accel_counts": columns3(COUNT16),
                     "gyro_counts": columns3(COUNT16), "temperature_counts": listing(COUNT16, MAX_BATCH_SAMPLES, 1),
                     "accel_g": columns3(number(-64, 64)), "gyro_dps": columns3(number(-1e4, 1e4)),
                     "temperature_c": listing(number(-300, 300), MAX_BATCH_SAMPLES, 1), "position": NAME,
                     "phase": NAME},
    "/fixture/state": {"time": TIME, "fixture": NAME, "requested": NAME, "attempt": integer(0, 10 ** 6),
                       "placed": text(MAX_NAME, null=True), "body_from_lab_quaternion": vector(4, null=True)},
    "/procedure/event": {"time": TIME, "step": NAME, "event": NAME, "level": NAME},
    "/operator/prompt": {"time": TIME, "kind": NAME},
    "/measurement": {"time": TIME, "name": NAME, "unit": NAME, "step": NAME},
    "/light/reading": {"time": TIME, "face": NAME, "mux_channel": integer(0, 7),
                       "lamp": integer(0, MAX_LAMPS - 1, null=True), "clear": integer(0, 65535),
                       "red": integer(0, 65535), "green": integer(0, 65535), "blue": integer(0, 65535),
                       "atime": integer(0, 255), "gain": {"enum": list(GAINS)},
                       "integration_ms": number(0, 1000), "lux": number(-1e7, 1e7),
                       "cct_k": number(-1e9, 1e9, null=True)},
    "/light/estimate": {"time": TIME, "lamp": integer(0, MAX_LAMPS - 1)},
    "/mag/sample": {"sample_time": TIME, "field_uT": FIELD_UT, "raw_counts": COUNTS16},
    "/attitude/estimate": {"time": TIME, "pose": NAME, "lamp": integer(0, MAX_LAMPS - 1)},
    "/imu/calibrated": {"sample_time": TIME, "accel_g": vector(3, number(-1e3, 1e3)),
                        "gyro_dps": vector(3, number(-1e5, 1e5)), "temperature_c": number(-300, 300)},
    "/mag/calibrated": {"sample_time": TIME, "field_uT": vector(3, number(-1e6, 1e6)),
                        "temperature_c": number(-300, 300)},
}


def _topic_spec(topic) -> dict[str, Any]:
    spec = copy.deepcopy(topic.schema)
    for key, extra in RANGES.get(topic.name, {}).items():
        spec["properties"][key] = {**spec["properties"][key], **extra}
    return spec


RESULT_MEASUREMENT = obj({"name": NAME, "value": number(null=True), "unit": NAME, "low": number(null=True),
                          "high": number(null=True), "outcome": text(enum=["PASS", "FAIL"]),
                          "description": text(), "step": NAME},
                         ["name", "value", "unit", "low", "high", "outcome"])
RESULT_MEASUREMENT_WITH_STEP = {**RESULT_MEASUREMENT, "required": [*RESULT_MEASUREMENT["required"], "step"]}

STEP = obj({"name": NAME, "title": text(1000), "outcome": text(enum=[*OUTCOMES, "SKIPPED"]),
            "started": number(null=True), "ended": number(null=True), "message": text()},
           ["name", "title", "outcome", "message"])

RESULT_DOCUMENT = obj({
    "schema": NAME, "procedure": NAME, "title": text(1000), "outcome": text(enum=OUTCOMES),
    "dut": obj({"serial": NAME}, ["serial"]), "station": obj({"name": NAME}, ["name"]),
    "software": obj({"name": NAME, "version": NAME}, ["version"]),
    "started": text(64, null=True), "ended": text(64, null=True), "duration_s": number(0, 1e9, null=True),
    "error": text(null=True), "aborted": text(null=True), "warnings": listing(text(), 10_000),
    "steps": listing(STEP, 10_000), "measurements": listing(RESULT_MEASUREMENT_WITH_STEP, 100_000),
    "data": {"type": ["object", "null"]},
    "calibration": obj({"accel": obj({
        "matrix": MATRIX3, "offset": vector(3), "matrix_std_error": MATRIX3, "offset_std_error": vector(3),
        "accel_range_g": integer(2, 16), "model": text(1000), "samples": integer(0, 10 ** 9)},
        ["matrix", "offset", "matrix_std_error", "offset_std_error", "accel_range_g"])}, null=True),
}, ["procedure", "outcome", "measurements", "steps", "dut", "station", "software", "title", "started", "ended",
    "duration_s"])

MAG_CALIBRATION = obj({"hard_iron_uT": FIELD_UT, "soft_iron": INVERTIBLE, "source": text(1000)},
                      ["hard_iron_uT", "soft_iron", "source"], null=True)

_LINEAR_SECTION = obj({"matrix": MATRIX3, "offset": vector(3), "temperature_c": number(-100, 200, null=True)},
                      ["matrix", "offset"], null=True)
# bench.config.unit_correction_files.UnitCalibration.as_dict(): the files a run applied and the unit's correction
UNIT_CALIBRATION = obj({
    "files": listing(obj({"path": text(MAX_PATH), "sha256": text(64)}, ["path", "sha256"]), MAX_REPEATS),
    "sources": mapping(text(MAX_PATH)),
    "correction": obj({
        "accel": _LINEAR_SECTION, "gyro": _LINEAR_SECTION,
        "magnetometer": obj({"matrix": MATRIX3, "hard_iron_uT": FIELD_UT, "temperature_c": number(-100, 200, null=True),
                             "soft_iron": {**INVERTIBLE, "type": ["array", "null"]}}, ["matrix", "hard_iron_uT"],
                            null=True),
        "temperature": obj({"reference_c": number(-100, 200), "gyro_bias_dps": vector(3, vector(4)),
                            "accel_offset_mg_per_c": vector(3), "mag_offset_uT_per_c": vector(3)},
                           ["reference_c", "gyro_bias_dps", "accel_offset_mg_per_c", "mag_offset_uT_per_c"],
                           null=True)})},
    ["files", "sources", "correction"])


@dataclass(frozen=True)
class ProcedureSpecs:
    """What one procedure's log holds beyond the framework's topics, as far as its replay, re-analysis and
    report section read it: checked (by :mod:`bench.log.values`) only where the framework is handed the
    procedure's descriptor, whose ``log_specs`` gives this.

    ``result_data`` is the schema of its result document's ``data``; ``result_main`` the list in that data a
    report section is made from (until it has an entry, a run stopped early, the data's other required fields
    are not there yet either, and only their types are checked); ``events`` the fields of the
    /procedure/event events it reads back, by event name. ``topics`` are the topics it writes beyond the
    framework's (:data:`bench.log.schema.FRAMEWORK_TOPICS`): its log registers those alone (None: every
    topic, for a procedure that declares none); ``foxglove`` the Foxglove twins of its topics
    (:mod:`bench.log.foxglove`); ``prompts`` False for a procedure that never asks the technician anything
    once the run has begun (its log then has no /operator/prompt channel).
    """

    result_data: dict[str, Any] | None = None
    result_main: str = ""
    events: Mapping[str, dict[str, Any]] = field(default_factory=dict)
    topics: tuple[Topic, ...] | None = None
    foxglove: tuple[Twin, ...] = ()
    prompts: bool = True


def run_channels(descriptor) -> dict[str, Any]:
    """The ``topics`` and ``twins`` of a :class:`bench.log.runlog.RunLog` for a run of ``descriptor``'s
    procedure: the framework's topics and the procedure's declared ones, the framework's twins and its own."""
    own = descriptor.log_specs() if descriptor.log_specs is not None else ProcedureSpecs()
    declared = {t.name for t in (ALL_TOPICS if own.topics is None else (*FRAMEWORK_TOPICS, *own.topics))}
    if not own.prompts:
        declared.discard(OPERATOR_PROMPT.name)
    return {"topics": tuple(t for t in ALL_TOPICS if t.name in declared),
            "twins": (*FRAMEWORK_TWINS, *own.foxglove)}


def _word(parse) -> dict[str, Any]:
    """One command-line word as the options JSON holds it: a number if parsed as one, else text (a path)."""
    if parse is int:
        return integer(-2 ** 53, 2 ** 53)
    return number() if parse is float else text(MAX_PATH)


def options_spec(options_type: type) -> dict[str, Any]:
    """The options JSON of a run, from the procedure's options dataclass: each field's type from its default,
    a number's range from its ``bounds`` (``bench.run.descriptor.option``), a repeatable flag at most
    MAX_REPEATS words. A key the dataclass lacks is left to the reader (it ignores it)."""
    properties: dict[str, Any] = {}
    for f in dataclasses.fields(options_type):
        default = f.default_factory() if f.default_factory is not dataclasses.MISSING else f.default
        low, high = f.metadata.get("bounds") or (-MAX_NUMBER, MAX_NUMBER)
        if isinstance(default, bool):
            properties[f.name] = BOOL
        elif isinstance(default, int):
            properties[f.name] = integer(int(max(low, -2 ** 53)), int(min(high, 2 ** 53)))
        elif isinstance(default, float):
            properties[f.name] = number(low, high)
        elif isinstance(default, (tuple, list)):
            properties[f.name] = {"type": ["array", "null"], "items": _word(f.metadata.get("parse")),
                                  "maxItems": MAX_REPEATS}
        elif isinstance(default, (str, Path)):
            properties[f.name] = text(MAX_PATH)
    return obj(properties)


RUN_METADATA = mapping(text())
RUN_OPTIONS = {"type": "object"}  # without the procedure's descriptor: a bounded JSON object (options_spec)
RUN_WIRING = obj({"imu_address": integer(0x08, 0x77), "mux_address": integer(0x70, 0x77),
                  "imu_part": NAME, "magnetometer_part": NAME,  # absent in logs before the parts were logged
                  "magnetometer_path": text(enum=MAGNETOMETER_PATHS),  # absent before the I2C master: "bypass"
                  "faces": listing(obj({"face": NAME, "normal_body": UNIT_VECTOR, "mux_channel": integer(0, 7),
                                        "part": NAME}, ["face", "normal_body", "mux_channel"]), MAX_FACES)},
                 ["imu_address", "mux_address", "faces"])

TOPIC_SPECS: dict[str, dict[str, Any]] = {t.name: _topic_spec(t)
                                          for t in (*ALL_TOPICS, *EARLIER_TOPICS, *SIMULATION_TOPICS)}
