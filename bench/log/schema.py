"""Topics and JSON schemas of the run log, shared by its writer and its readers.

Every channel carries JSON (message encoding ``json``) described by a JSON
schema (schema encoding ``jsonschema``), so Foxglove can plot any field and an
independent reader needs nothing but this table. Binary fields are base64
strings marked ``"contentEncoding": "base64"``. Times inside messages are
seconds since the Unix epoch; a message's MCAP publish time is the instant it is
of in ns (a sample's time), its log time when the bench received it (monotonic
per file; logs written before this contract have log time = publish time).
Beside these topics a run writes Foxglove twins in Foxglove's own schemas
(:mod:`bench.log.foxglove`), and registers only the topics its procedure can
write (:data:`FRAMEWORK_TOPICS` and those its ``log_specs`` declares).
"""

from __future__ import annotations

import json
import zlib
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
    "One MPU-9250 sample in counts and in units (sensor frame): the layout of logs written before adcs-bench 0.3, "
    "read, no longer written (see /imu/samples)",
    {"sample_time": _NUM, "source": {"type": "string", "enum": ["fifo", "poll"]},
     "accel_counts": _VEC3, "gyro_counts": _VEC3, "temperature_counts": _INT,
     "accel_g": _VEC3, "gyro_dps": _VEC3, "temperature_c": _NUM, "position": _STR, "phase": _STR},
    ["sample_time", "accel_counts", "gyro_counts", "temperature_counts", "accel_g", "gyro_dps",
     "temperature_c"]))

_NUMS = {"type": "array", "items": _NUM, "minItems": 1}
_INTS = {"type": "array", "items": _INT, "minItems": 1}


def _xyz(column: dict[str, Any]) -> dict[str, Any]:
    return {"type": "object", "properties": {"x": column, "y": column, "z": column}, "required": ["x", "y", "z"]}


IMU_SAMPLES = Topic("/imu/samples", "adcs_bench.ImuSamples", _obj(
    "The MPU-9250 samples of one FIFO drain in counts and in units (sensor frame), as columns: element i of "
    "every array is sample i (Foxglove: plot /imu/samples.accel_g.x[:] against /imu/samples.sample_time[:]); "
    "logs written before adcs-bench 0.3 hold one /imu/sample message per sample instead",
    {"source": {"type": "string", "enum": ["fifo", "poll"]}, "position": _STR, "phase": _STR,
     "sample_time": _NUMS, "accel_counts": _xyz(_INTS), "gyro_counts": _xyz(_INTS), "temperature_counts": _INTS,
     "accel_g": _xyz(_NUMS), "gyro_dps": _xyz(_NUMS), "temperature_c": _NUMS},
    ["source", "position", "phase", "sample_time", "accel_counts", "gyro_counts", "temperature_counts", "accel_g",
     "gyro_dps", "temperature_c"]))

FIXTURE_STATE = Topic("/fixture/state", "adcs_bench.FixtureState", _obj(
    "What the fixture was asked for and, on the emulator, where the unit truly is",
    {"time": _NUM, "fixture": _STR, "requested": _STR, "attempt": _INT, "placed": {"type": ["string", "null"]},
     "body_from_lab_quaternion": {"type": ["array", "null"], "items": _NUM},
     "note": _STR,
     # a thermal chamber's set point and state (issue 14); absent from a jig's placement and from older logs
     "set_point_c": {"type": ["number", "null"]}, "leg": _STR, "setpoint_index": _INT,
     "chamber": {"type": "object"}},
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
    {"sample_time": _NUM, "source": {"type": "string", "enum": ["fifo", "poll"]}, "field_uT": _VEC3,
     "raw_counts": _VEC3, "overflow": {"type": "boolean"}, "data_overrun": {"type": "boolean"}},
    ["sample_time", "field_uT", "raw_counts", "overflow"]))

IMU_CALIBRATED = Topic("/imu/calibrated", "adcs_bench.ImuCalibrated", _obj(
    "One MPU-9250 sample with the unit's calibration applied (sensor frame), beside its raw one in /imu/samples",
    {"sample_time": _NUM, "accel_g": _VEC3, "gyro_dps": _VEC3, "temperature_c": _NUM},
    ["sample_time", "accel_g", "gyro_dps", "temperature_c"]))

MAG_CALIBRATED = Topic("/mag/calibrated", "adcs_bench.MagCalibrated", _obj(
    "One AK8963 sample with the unit's calibration applied (accelerometer frame), beside its raw /mag/sample; "
    "temperature_c is the die temperature the correction used",
    {"sample_time": _NUM, "field_uT": _VEC3, "temperature_c": _NUM},
    ["sample_time", "field_uT", "temperature_c"]))

_QUAT = {"type": "array", "items": {"type": "number"}, "minItems": 4, "maxItems": 4,
         "description": "scalar-first unit quaternion, reference → body (v_body = A(q) v_ref)"}
_NULLABLE_QUAT = {"type": ["array", "null"], "items": {"type": "number"}, "minItems": 4, "maxItems": 4}
_MAT3 = {"type": "array", "items": {"type": "number"}, "minItems": 9, "maxItems": 9,
         "description": "3×3 matrix, row-major"}

ATTITUDE_ESTIMATE = Topic("/attitude/estimate", "adcs_bench.AttitudeEstimate", _obj(
    "The attitude solved from the sun vector and the magnetic field at one pose, against the fixture's truth",
    {"time": _NUM, "pose": _STR, "lamp": _INT, "sun_body": {"type": ["array", "null"], "items": _NUM},
     "sun_fixture": _VEC3, "field_body_uT": {"type": ["array", "null"], "items": _NUM}, "field_fixture_uT": _VEC3,
     "truth_quaternion": _QUAT, "estimate_quaternion": _NULLABLE_QUAT, "error_deg": _NULLABLE_NUM,
     "covariance_rad2": {"type": ["array", "null"], "items": _NUM}, "three_sigma_deg": _NULLABLE_NUM,
     "loss": _NULLABLE_NUM, "method": _STR, "reason": _STR},
    ["time", "pose", "truth_quaternion", "estimate_quaternion", "error_deg"]))

ALL_TOPICS = (BUS_TRANSACTION, IMU_SAMPLES, FIXTURE_STATE, PROCEDURE_EVENT, OPERATOR_PROMPT, MEASUREMENT,
              RESULT, LIGHT_READING, SUN_ESTIMATE, MAG_SAMPLE, ATTITUDE_ESTIMATE, IMU_CALIBRATED, MAG_CALIBRATED)
# What every run writes, whatever its procedure (the bus, the steps' events, the prompts, the verdict); a
# procedure's log_specs declares which of the others it writes, and a run registers only those.
FRAMEWORK_TOPICS = (BUS_TRANSACTION, PROCEDURE_EVENT, OPERATOR_PROMPT, MEASUREMENT, RESULT)
# What older logs hold and the readers still read, but no run writes any more.
EARLIER_TOPICS = (IMU_SAMPLE,)

# ----------------------------------------------------------------- the attitude simulation's own log
# (`bench simulate attitude`): times are the simulation's start plus simulated seconds; "t_s" is the
# simulated time itself. Rates in rad/s, angles in rad unless the field name says deg.

SIM_TRUTH = Topic("/sim/truth", "adcs_bench.SimTruth", _obj(
    "The true state of the simulated rigid body",
    {"t_s": _NUM, "quaternion": _QUAT, "rate_rad_s": _VEC3, "gyro_bias_rad_s": _VEC3},
    ["t_s", "quaternion", "rate_rad_s", "gyro_bias_rad_s"]))

SIM_GYRO = Topic("/sim/gyro", "adcs_bench.SimGyro", _obj(
    "A gyro sample: the mean body rate over the interval ending at t_s, with bias and noise",
    {"t_s": _NUM, "rate_rad_s": _VEC3, "interval_s": _NUM}, ["t_s", "rate_rad_s", "interval_s"]))

SIM_VECTORS = Topic("/sim/vectors", "adcs_bench.SimVectors", _obj(
    "Sun sensor and magnetometer samples (body frame) with the models' reference vectors",
    {"t_s": _NUM, "sun_body": _VEC3, "sun_ref": _VEC3, "field_body_nt": _VEC3, "field_ref_nt": _VEC3},
    ["t_s", "sun_body", "sun_ref", "field_body_nt", "field_ref_nt"]))

SIM_STAR_TRACKER = Topic("/sim/star_tracker", "adcs_bench.SimStarTracker", _obj(
    "A star tracker's measured attitude", {"t_s": _NUM, "quaternion": _QUAT}, ["t_s", "quaternion"]))

SIM_QUEST = Topic("/sim/quest", "adcs_bench.SimQuest", _obj(
    "The one-shot QUEST attitude from the sun vector and the field at a vector epoch",
    {"t_s": _NUM, "quaternion": _QUAT, "covariance_rad2": _MAT3, "error_rad": _VEC3, "error_deg": _NUM},
    ["t_s", "quaternion", "covariance_rad2", "error_rad"]))

SIM_ESTIMATE = Topic("/sim/estimate", "adcs_bench.SimEstimate", _obj(
    "The MEKF's state after the updates at t_s, its 1σ and its errors against the truth (body frame)",
    {"t_s": _NUM, "quaternion": _QUAT, "gyro_bias_rad_s": _VEC3,
     "sigma": {"type": "array", "items": _NUM, "minItems": 6, "maxItems": 6,
               "description": "1σ of [attitude x, y, z (rad), bias x, y, z (rad/s)]"},
     "attitude_error_rad": {**_VEC3, "description": "estimate − truth: A_est = exp([e×]) A_true, body frame"},
     "gyro_bias_error_rad_s": _VEC3, "nees": _NUM},
    ["t_s", "quaternion", "gyro_bias_rad_s", "sigma", "attitude_error_rad", "gyro_bias_error_rad_s", "nees"]))

SIM_RATE_ESTIMATE = Topic("/sim/rate_estimate", "adcs_bench.SimRateEstimate", _obj(
    "The body rate estimate (gyro − estimated bias) over the interval ending at t_s, against the truth at t_s",
    {"t_s": _NUM, "rate_rad_s": _VEC3, "error_rad_s": _VEC3, "sigma_rad_s": _VEC3},
    ["t_s", "rate_rad_s", "error_rad_s", "sigma_rad_s"]))

SIMULATION_TOPICS = (SIM_TRUTH, SIM_GYRO, SIM_VECTORS, SIM_STAR_TRACKER, SIM_QUEST, SIM_ESTIMATE, SIM_RATE_ESTIMATE)

RUN_METADATA = "run"  # MCAP metadata record written at the start (wiring and options as JSON strings)
RESULT_METADATA = "result"  # MCAP metadata record written at the end

# Each metadata record the bench writes carries a CRC of its other entries, so that the commands that read only
# the summary and the metadata (`bench log info`, campaigns) can check what they show without reading the whole
# file. Records without the entry (logs written before adcs-bench 0.2, or by other tools) are taken as they are.
METADATA_CRC_KEY = "crc32"


def _metadata_crc(entries: dict[str, str]) -> str:
    canonical = json.dumps(sorted((k, v) for k, v in entries.items() if k != METADATA_CRC_KEY),
                           ensure_ascii=False, separators=(",", ":"))
    return f"{zlib.crc32(canonical.encode('utf-8', 'surrogatepass')):08x}"


def with_metadata_crc(entries: dict[str, str]) -> dict[str, str]:
    """``entries`` plus their CRC, as written into a metadata record."""
    plain = {k: v for k, v in entries.items() if k != METADATA_CRC_KEY}
    return {**plain, METADATA_CRC_KEY: _metadata_crc(plain)}


def metadata_crc_ok(entries: dict[str, str]) -> bool:
    """False only when the record carries a CRC and its entries do not match it."""
    crc = entries.get(METADATA_CRC_KEY)
    return crc is None or crc == _metadata_crc(entries)
