"""``bench log reanalyze``: the procedure's analysis run again on the samples a log holds, with today's code.

The samples are taken exactly as the run used them (the accepted captures
of the six-position run; the dark frame and each lamp's final readings of the
sun-vector test), the analysis is the same code the procedures call, and the
limits are the ones the run was judged by. The outcome is decided again by
the same rule.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bench.analysis import six_position as sixpos
from bench.analysis import sun_vector as sv
from bench.log.logfile import READ_ERRORS, LogError, fast_messages
from bench.log.specs import EPOCH_HIGH_S, EPOCH_LOW_S, MAX_NAME
from bench.log.values import LogValueError, check_readable, fields_validator, parse_json, validate_message
from bench.run.records import Measurement, Outcome, RunRecord, StepRecord, decide_outcome
from drivers import tcs34725_registers as tcs_regs

TOPICS = ("/result", "/measurement", "/procedure/event", "/imu/sample", "/light/reading", "/mag/sample",
          "/attitude/estimate")


@dataclass
class Comparison:
    name: str
    unit: str
    logged: float | None
    recomputed: float | None
    logged_outcome: str
    recomputed_outcome: str

    @property
    def identical(self) -> bool:
        if self.logged is None or self.recomputed is None:
            return self.logged is None and self.recomputed is None
        return abs(self.logged - self.recomputed) <= 1e-9 * max(1.0, abs(self.logged))


@dataclass
class Reanalysis:
    procedure: str
    rows: list[Comparison]
    logged_outcome: str
    recomputed_outcome: str

    @property
    def outcome_changed(self) -> bool:
        return self.logged_outcome != self.recomputed_outcome


def _read(path: Path) -> dict[str, list[dict[str, Any]]]:
    """The messages re-analysis uses, each value checked ("message N" counts a topic's messages in file order)."""
    check_readable(path)
    messages: dict[str, list] = defaultdict(list)  # (log time, message), sorted below: a stable order
    counts: dict[str, int] = defaultdict(int)
    try:
        for topic, log_time, data in fast_messages(path, set(TOPICS)):
            counts[topic] += 1
            if topic == "/imu/sample":
                if b'"phase":"capture"' not in data:
                    continue  # only the captures go into the fit: leave the rest undecoded
                messages[topic].append((log_time, _capture_sample(data, path, counts[topic])))
            else:
                where = f"{path}: {topic} message {counts[topic]}"
                messages[topic].append((log_time, validate_message(topic, parse_json(data, where), where)))
    except READ_ERRORS as exc:
        raise LogError(f"{path} cannot be read to the end ({str(exc) or type(exc).__name__}): "
                       "run 'bench log verify' on it") from None
    if not messages["/result"]:
        raise LogError(f"{path} holds no /result message: the run did not end, so there is nothing to compare")
    return {topic: [m for _, m in sorted(items, key=lambda item: item[0])] for topic, items in messages.items()}


_CAPTURE_KEYS = (b'"sample_time":', b'"accel_counts":[', b'"position":"')
_capture_fields = fields_validator("/imu/sample", ("sample_time", "accel_counts", "position"))


def _capture_sample(data: bytes, path: Path | str = "the log", number: int = 0) -> dict[str, Any]:
    """The three fields the fit needs from an /imu/sample message, read without a full JSON decode (the hot
    path of re-analysis) and range-checked; any other layout, or a value out of range, is decoded as JSON and
    checked in full, which names what is wrong."""
    try:
        t0 = data.index(_CAPTURE_KEYS[0]) + len(_CAPTURE_KEYS[0])
        a0 = data.index(_CAPTURE_KEYS[1]) + len(_CAPTURE_KEYS[1])
        p0 = data.index(_CAPTURE_KEYS[2]) + len(_CAPTURE_KEYS[2])
        sample_time = float(data[t0:data.index(b",", t0)])
        accel = [int(v) for v in data[a0:data.index(b"]", a0)].split(b",")]
        position = data[p0:data.index(b'"', p0)].decode()
        if (EPOCH_LOW_S <= sample_time <= EPOCH_HIGH_S and len(accel) == 3 and len(position) <= MAX_NAME
                and all(-32768 <= a <= 32767 for a in accel)):
            return {"sample_time": sample_time, "accel_counts": accel, "position": position, "phase": "capture"}
    except (ValueError, UnicodeDecodeError):
        pass
    where = f"{path}: /imu/sample message {number}"
    return _capture_fields(parse_json(data, where), where)


def _discarded_position(event: dict[str, Any], path) -> str:
    """The position a capture_discarded event of step "position_N" belongs to."""
    number = event["step"].removeprefix("position_")
    if not (number.isdigit() and 1 <= int(number) <= len(sixpos.POSITIONS)):
        raise LogValueError(f"{path}: a capture_discarded event has step {event['step'][:40]!r} (expected "
                            f"position_1..position_{len(sixpos.POSITIONS)}): the log is damaged or was not written "
                            "by adcs-bench")
    return sixpos.POSITIONS[int(number) - 1].key


def _six_position(messages, path) -> dict[str, float]:
    result = messages["/result"][-1]
    lsb_per_g = {2: 16384.0, 4: 8192.0, 8: 4096.0, 16: 2048.0}[result["data"]["imu"]["accel_range_g"]]
    events = messages["/procedure/event"]
    done = {e["fields"]["position"]: e for e in events if e["event"] == "capture_done"}
    discarded: dict[str, float] = {}
    for e in events:
        if e["event"] == "capture_discarded" and e["step"].startswith("position_"):
            discarded[_discarded_position(e, path)] = e["time"]
    samples = defaultdict(list)
    for s in messages["/imu/sample"]:
        if s.get("phase") == "capture":
            samples[s["position"]].append(s)
    raws, expected, means, targets = [], [], [], []
    for position in sixpos.POSITIONS:
        if position.key not in done:
            continue
        after = discarded.get(position.key, -np.inf)
        accepted = [s["accel_counts"] for s in samples[position.key] if s["sample_time"] > after]
        wanted = done[position.key]["fields"]["samples"]
        if len(accepted) < wanted:
            raise LogValueError(f"{path}: the capture_done event at {position.key} counts {wanted} samples but the "
                                f"log holds {len(accepted)} accepted captures there: the log is damaged or was not "
                                "written by adcs-bench")
        accepted = np.array(accepted[:wanted], dtype=float)
        raws.append(accepted)
        expected.append(np.tile(position.expected_g, (len(accepted), 1)))
        means.append(accepted.mean(axis=0))
        targets.append(position.expected_g)
    if len(raws) < 4:
        return {}
    cal = sixpos.fit(np.vstack(raws), np.vstack(expected))
    figures = sixpos.sensor_figures(cal, lsb_per_g)
    residuals = sixpos.position_residuals_mg(cal, np.array(means), np.array(targets))
    from procedures.six_position.procedure import measurement_values

    return measurement_values(figures, residuals)


def _dark_frame(messages, names) -> tuple[dict, dict]:
    """Mean and (pooled, as in the run) standard deviation of the dark readings per (face, atime, gain)."""
    from drivers.tcs34725 import RANGE_LADDER

    dark: dict[tuple[str, int, int], list[int]] = defaultdict(list)
    for r in messages["/light/reading"]:
        if r["phase"] == "dark":
            dark[(r["face"], r["atime"], r["gain"])].append(r["clear"])
    dark_mean = {k: float(np.mean(v)) for k, v in dark.items()}
    dark_sigma = {k: float(np.std(v, ddof=1)) if len(v) > 1 else 0.0 for k, v in dark.items()}
    for atime, gain in RANGE_LADDER:  # the same pooling as the run
        keys = [(n, atime, gain) for n in names if (n, atime, gain) in dark_sigma]
        for key, sigma in zip(keys, sv.pooled_dark_sigma([dark_sigma[k] for k in keys]), strict=True):
            dark_sigma[key] = sigma
    return dark_mean, dark_sigma


def _face_values(faces, dark_mean) -> dict[str, float]:
    from drivers.tcs34725 import RANGE_LADDER
    from procedures.sun_vector.procedure import REFERENCE_SETTING

    ref = RANGE_LADDER[REFERENCE_SETTING]
    values = {f"light.dark_counts.{f['face']}": dark_mean.get((f["face"], *ref), float("nan")) for f in faces}
    values["light.sensors_unidentified"] = float(sum(not f["identified"] for f in faces))
    return values


def _estimate(faces, readings_by_face, dark_mean, dark_sigma, settings, responsivity) -> tuple[sv.SunEstimate, int]:
    """The sun vector from one lamp's readings per face, as the run computed it; and the saturated count."""
    names = [f["face"] for f in faces]
    normals = np.array([f["normal_body"] for f in faces])
    signals, sigmas = np.zeros(len(faces)), np.ones(len(faces))
    usable = np.zeros(len(faces), bool)
    saturated = 0
    for i, name in enumerate(names):
        readings = readings_by_face.get(name)
        if not readings:
            continue
        last = readings[-1]
        bucket = []
        for r in reversed(readings):  # the final readings at the setting auto-ranging settled on
            if (r["atime"], r["gain"]) != (last["atime"], last["gain"]):
                break
            bucket.append(r)
        key = (name, last["atime"], last["gain"])
        signal, sigma = sv.face_signal([r["clear"] for r in bucket], dark_mean[key], dark_sigma[key],
                                       settings["dark_readings"], tcs_regs.counts_per_lux(last["atime"], last["gain"]))
        is_saturated = any(r["saturated"] for r in bucket)
        saturated += int(is_saturated)
        signals[i], sigmas[i], usable[i] = signal / responsivity[name], sigma / responsivity[name], not is_saturated
    return sv.estimate_sun_vector(normals, signals, sigmas, settings["threshold_sigma"], usable), saturated


def _responsivity(messages, names, path) -> dict[str, float]:
    used = next((e["fields"]["responsivities"] for e in messages["/procedure/event"] if e["event"] == "responsivity"),
                {n: 1.0 for n in names})
    missing = sorted(set(names) - set(used))
    if missing:
        raise LogValueError(f"{path}: the responsivity event gives no responsivity for face {missing[0][:40]!r}: "
                            "the log is damaged or was not written by adcs-bench")
    return used


def _sun_vector(messages, path) -> dict[str, float]:
    data = messages["/result"][-1]["data"]
    settings = data.get("settings", {"dark_readings": 8, "threshold_sigma": 5.0})
    faces = data["faces"]
    names = [f["face"] for f in faces]
    responsivity = _responsivity(messages, names, path)
    dark_mean, dark_sigma = _dark_frame(messages, names)
    lamp_readings: dict[int, dict[str, list[dict]]] = defaultdict(lambda: defaultdict(list))
    for r in messages["/light/reading"]:
        if r["phase"] == "lamp":
            lamp_readings[r["lamp"]][r["face"]].append(r)
    values = _face_values(faces, dark_mean)
    errors, saturated, undetermined = [], 0, 0
    for lamp in data["lamps"]:
        k = lamp["index"]
        estimate, sat = _estimate(faces, lamp_readings.get(k, {}), dark_mean, dark_sigma, settings, responsivity)
        saturated += sat
        if estimate.determined:
            error = sv.angle_deg(estimate.direction_body, lamp["truth_body"])
            errors.append(error)
        else:
            error = float("nan")
            undetermined += 1
        values[f"light.lamp_error_deg.{k}"] = error
    values["light.rms_error_deg"] = float(np.sqrt(np.mean(np.square(errors)))) if errors else float("nan")
    values["light.lamps_undetermined"] = float(undetermined)
    values["light.saturated_readings"] = float(saturated)
    return values


def _attitude_check(messages, path) -> dict[str, float]:
    """Each pose's sun vector from its light readings, its field from its magnetometer samples, QUEST, and the
    error against the pose: the pose's readings are the ones logged after the previous pose's estimate."""
    from bench.analysis import rotations, wahba
    from bench.config.calibration_files import MagnetometerCalibration

    data = messages["/result"][-1]["data"]
    settings = data["settings"]
    faces = data["faces"]
    names = [f["face"] for f in faces]
    responsivity = _responsivity(messages, names, path)
    dark_mean, dark_sigma = _dark_frame(messages, names)
    values = _face_values(faces, dark_mean)
    logged_cal = data.get("magnetometer_calibration")
    cal = None if logged_cal is None else MagnetometerCalibration.from_dict(logged_cal)
    lamp = np.asarray(data["lamp"]["direction_fixture"])
    lab = np.asarray(data["lab_field_fixture_uT"])
    sigmas = np.radians([settings["sun_sigma_deg"], settings["field_sigma_deg"]])
    ends = [e["time"] for e in messages.get("/attitude/estimate", [])]
    errors, magnitudes, undetermined, start = [], [], 0, -np.inf
    light = [r for r in messages["/light/reading"] if r["phase"] == "lamp"]
    mags = [m for m in messages.get("/mag/sample", []) if not m["overflow"]]
    for pose, end in zip(data["poses"], ends, strict=False):
        readings = defaultdict(list)
        for r in light:
            if start < r["time"] <= end:
                readings[r["face"]].append(r)
        fields = [m["field_uT"] for m in mags if start < m["sample_time"] <= end][-settings["mag_samples"]:]
        start = end
        truth = np.asarray(pose["body_from_fixture"])
        field = np.mean(fields, axis=0)
        if cal is not None:
            field = cal.correct(field)
        magnitudes.append(abs(100 * (np.linalg.norm(field) / np.linalg.norm(lab) - 1)))
        estimate, _ = _estimate(faces, readings, dark_mean, dark_sigma, settings, responsivity)
        error = float("nan")
        if estimate.determined:
            try:
                q = wahba.solve([estimate.direction_body, field], [lamp, lab], 1.0 / sigmas ** 2).quaternion
                error = float(np.degrees(rotations.angle_between(q, rotations.matrix_to_quaternion(truth))))
            except wahba.WahbaError:
                pass
        if np.isnan(error):
            undetermined += 1
        else:
            errors.append(error)
        values[f"attitude.error_deg.{pose['name']}"] = error
    values["attitude.rms_error_deg"] = float(np.sqrt(np.mean(np.square(errors)))) if errors else float("nan")
    values["attitude.poses_undetermined"] = float(undetermined)
    values["attitude.field_magnitude_error_pct"] = max(magnitudes) if magnitudes else float("nan")
    return values


ANALYSES = {"six-position": _six_position, "sun-vector": _sun_vector, "attitude-check": _attitude_check}


def reanalyze(path: str | Path) -> Reanalysis:
    path = Path(path)
    messages = _read(path)
    result = messages["/result"][-1]
    procedure = result["procedure"]
    if procedure not in ANALYSES:
        raise LogError(f"{path} is a {procedure!r} run, which has no analysis to re-run "
                       f"(re-analysable: {', '.join(ANALYSES)})")
    try:
        values = ANALYSES[procedure](messages, path)
    except (KeyError, IndexError, ValueError, TypeError, ArithmeticError) as exc:
        raise LogError(f"{path} lacks what the {procedure} analysis needs ({type(exc).__name__}: {exc})") from None
    rows, recomputed = [], []
    for m in messages["/measurement"]:
        logged = Measurement.from_dict(m)
        new_value = values.get(m["name"])
        new = logged if new_value is None else Measurement(
            logged.name, new_value, logged.unit, logged.low, logged.high, _judge(new_value, logged.low, logged.high))
        recomputed.append(new)
        rows.append(Comparison(m["name"], m["unit"], m["value"], None if np.isnan(new.value) else new.value,
                               m["outcome"], new.outcome.value))
    record = RunRecord(procedure, "", "", "", 0.0)
    record.steps = [StepRecord(s["name"], s["title"], Outcome(s["outcome"])) for s in result["steps"]]
    record.measurements = recomputed
    record.error, record.aborted = result.get("error"), result.get("aborted")
    return Reanalysis(procedure, rows, result["outcome"], decide_outcome(record).value)


def _judge(value: float, low: float | None, high: float | None) -> Outcome:
    from bench.run.records import MeasurementSpec

    return MeasurementSpec("", "", "", low, high).judge(value, "").outcome
