"""Topics and JSON schemas of the run log, shared by its writer and its readers.

Every channel carries JSON (message encoding ``json``) described by a JSON
schema (schema encoding ``jsonschema``), so Foxglove can plot any field and an
independent reader needs nothing but this table. Binary fields are base64
strings marked ``"contentEncoding": "base64"``. Times inside messages are
seconds since the Unix epoch; MCAP log times are the same instants in ns.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

_NUM = {"type": "number"}
_INT = {"type": "integer"}
_STR = {"type": "string"}
_VEC3 = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
_NULLABLE_NUM = {"type": ["number", "null"]}
_B64 = {"type": "string", "contentEncoding": "base64"}


@dataclass(frozen=True)
class Topic:
    name: str
    schema_name: str
    schema: dict[str, Any]


def _obj(title: str, properties: dict[str, Any], required: list[str]) -> dict[str, Any]:
    return {"type": "object", "title": title, "properties": properties, "required": required}


BUS_TRANSACTION = Topic("/bus/transaction", "adcs_bench.BusTransaction", _obj(
    "One combined I2C transaction as the driver saw it",
    {"seq": _INT, "time": _NUM, "end": _NUM, "bus": _STR, "address": _INT, "write": _B64, "read_length": _INT,
     "read": _B64, "status": {"type": "string", "enum": ["ok", "nack", "timeout", "disconnected", "error"]},
     "error": _STR},
    ["seq", "time", "bus", "address", "write", "read_length", "read", "status"]))

IMU_SAMPLE = Topic("/imu/sample", "adcs_bench.ImuSample", _obj(
    "One MPU-9250 sample in counts and in units (sensor frame)",
    {"sample_time": _NUM, "source": {"type": "string", "enum": ["fifo", "poll"]},
     "accel_counts": _VEC3, "gyro_counts": _VEC3, "temperature_counts": _INT,
     "accel_g": _VEC3, "gyro_dps": _VEC3, "temperature_c": _NUM, "position": _STR, "phase": _STR},
    ["sample_time", "accel_counts", "gyro_counts", "temperature_counts", "accel_g", "gyro_dps",
     "temperature_c"]))

FIXTURE_STATE = Topic("/fixture/state", "adcs_bench.FixtureState", _obj(
    "What the fixture was asked for and, on the emulator, where the unit truly is",
    {"time": _NUM, "fixture": _STR, "requested": _STR, "attempt": _INT, "placed": {"type": ["string", "null"]},
     "body_from_lab_quaternion": {"type": ["array", "null"], "items": _NUM},
     "note": _STR},
    ["time", "fixture", "requested"]))

PROCEDURE_EVENT = Topic("/procedure/event", "adcs_bench.ProcedureEvent", _obj(
    "A step of the procedure starting, ending or reporting something",
    {"time": _NUM, "step": _STR, "event": _STR, "level": _STR, "message": _STR,
     "fields": {"type": "object"}},
    ["time", "step", "event", "message"]))

OPERATOR_PROMPT = Topic("/operator/prompt", "adcs_bench.OperatorPrompt", _obj(
    "A question put to the technician and the answer given",
    {"time": _NUM, "kind": _STR, "text": _STR, "answer": {"type": ["string", "null"]},
     "context": {"type": "object"}},
    ["time", "kind", "text"]))

MEASUREMENT = Topic("/measurement", "adcs_bench.Measurement", _obj(
    "A measurement judged against its limits",
    {"time": _NUM, "name": _STR, "value": _NULLABLE_NUM, "unit": _STR, "low": _NULLABLE_NUM,
     "high": _NULLABLE_NUM, "outcome": {"type": "string", "enum": ["PASS", "FAIL"]},
     "description": _STR, "step": _STR},
    ["time", "name", "value", "unit", "low", "high", "outcome"]))

RESULT = Topic("/result", "adcs_bench.Result", _obj(
    "The run's result: the same document as result.json (without the log's own hash)",
    {"procedure": _STR, "outcome": {"type": "string", "enum": ["PASS", "FAIL", "ERROR", "ABORTED"]},
     "measurements": {"type": "array"}, "data": {"type": "object"}},
    ["procedure", "outcome", "measurements"]))

LIGHT_READING = Topic("/light/reading", "adcs_bench.LightReading", _obj(
    "One TCS34725 reading of one face",
    {"time": _NUM, "face": _STR, "mux_channel": _INT, "phase": {"type": "string", "enum": ["dark", "lamp", "record"]},
     "lamp": {"type": ["integer", "null"]}, "clear": _INT, "red": _INT, "green": _INT, "blue": _INT, "atime": _INT,
     "gain": _INT, "integration_ms": _NUM, "saturated": {"type": "boolean"}, "lux": _NUM,
     "cct_k": _NULLABLE_NUM},
    ["time", "face", "phase", "clear", "red", "green", "blue", "atime", "gain", "saturated"]))

SUN_ESTIMATE = Topic("/light/estimate", "adcs_bench.SunEstimate", _obj(
    "The sun vector estimated under one lamp, against the truth",
    {"time": _NUM, "lamp": _INT, "direction_fixture": _VEC3, "truth_body": _VEC3,
     "estimate_body": {"type": ["array", "null"], "items": _NUM}, "error_deg": _NULLABLE_NUM,
     "faces_used": {"type": "array", "items": _STR}, "dark_pairs": {"type": "array"},
     "signals": {"type": "object"}, "reason": _STR},
    ["time", "lamp", "truth_body", "estimate_body", "error_deg", "faces_used"]))

MAG_SAMPLE = Topic("/mag/sample", "adcs_bench.MagSample", _obj(
    "One AK8963 sample: the field in the accelerometer frame, sensitivity-adjusted, and the raw counts",
    {"sample_time": _NUM, "field_uT": _VEC3, "raw_counts": _VEC3, "overflow": {"type": "boolean"},
     "data_overrun": {"type": "boolean"}},
    ["sample_time", "field_uT", "raw_counts", "overflow"]))

ALL_TOPICS = (BUS_TRANSACTION, IMU_SAMPLE, FIXTURE_STATE, PROCEDURE_EVENT, OPERATOR_PROMPT, MEASUREMENT,
              RESULT, LIGHT_READING, SUN_ESTIMATE, MAG_SAMPLE)

RUN_METADATA = "run"  # MCAP metadata record written at the start (wiring and options as JSON strings)
RESULT_METADATA = "result"  # MCAP metadata record written at the end
