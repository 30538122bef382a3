"""Replay: run a procedure again, drivers included, on the bus transactions a log recorded.

The bus, the clock and the technician come from the log
(:mod:`bench.log.replay_bus`); the procedure and its fixture are rebuilt by the
procedure's own descriptor (``rebuild``) from the logged options, wiring and
events. The replayed measurements are then held against the recorded ones
with the same tolerance re-analysis uses.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bench.config.wiring import (
    DEFAULT_IMU_PART,
    DEFAULT_LIGHT_PART,
    DEFAULT_MAGNETOMETER_PART,
    DEFAULT_MAGNETOMETER_PATH,
    FaceWiring,
    UnitWiring,
)
from bench.errors import ConfigError
from bench.log.logfile import LogError, check_file, fast_messages, read_metadata
from bench.log.replay_bus import RecordedStop, ReplayBus, ReplayClock, ReplayDivergence, ReplayOperator
from bench.log.schema import RUN_METADATA
from bench.log.values import (
    check_readable,
    parse_json,
    run_options,
    run_wiring,
    start_time,
    validate_message,
    validate_run_metadata,
)
from bench.run.descriptor import ProcedureDescriptor
from bench.run.records import same_value
from bench.run.runner import RunSetup, sha256_of
from drivers.i2c import DEFAULT_MAX_READ_BYTES

__all__ = ["Recording", "ReplayBus", "ReplayClock", "ReplayDivergence", "ReplayOperator", "compare_with_recording",
           "faces_from_wiring", "logged_fields", "read_recording", "replay_setup", "unit_from_wiring"]

TOPICS = ("/bus/transaction", "/operator/prompt", "/fixture/state", "/procedure/event", "/result", "/measurement")


@dataclass
class Recording:
    path: Path
    run: dict[str, str]
    messages: dict[str, list[dict[str, Any]]]


def read_recording(path: str | Path, descriptor: ProcedureDescriptor | None = None) -> Recording:
    """The run metadata and the messages a replay uses, every value checked before the replay sees it: with
    the descriptor of the logged procedure, its options, the events it reads back and its result data too."""
    path = Path(path)
    check_file(path)
    check_readable(path)
    messages: dict[str, list] = defaultdict(list)
    run = read_metadata(path).get(RUN_METADATA)  # checked: summary CRC, index, the record's own CRC
    if run is None:
        raise LogError(f"{path} has no run metadata: it was not written by a bench run")
    validate_run_metadata(run, f"{path}: the run metadata", descriptor)
    own = descriptor if descriptor is not None and run.get("procedure") == descriptor.name else None
    max_read_bytes = int(run.get("max_read_bytes", DEFAULT_MAX_READ_BYTES))
    for topic, _, data in fast_messages(path, set(TOPICS)):  # checked: data-section and chunk CRCs, bounds
        where = f"{path}: {topic} message {len(messages[topic]) + 1}"
        messages[topic].append(validate_message(topic, parse_json(data, where), where, max_read_bytes, own))
    messages["/bus/transaction"].sort(key=lambda t: t["seq"])
    return Recording(path, run, messages)


def logged_fields(recording: Recording, name: str, what: str) -> dict[str, Any]:
    """The fields of the first ``name`` event; a log without one never got as far as ``what``."""
    event = next((e for e in recording.messages["/procedure/event"] if e["event"] == name), None)
    if event is None:
        raise LogError(f"{recording.path}: the recorded run never got as far as {what}, so there is nothing to "
                       "replay")
    return event["fields"]


def faces_from_wiring(wiring: dict[str, Any]) -> list[FaceWiring]:
    """The unit's faces as the run's metadata recorded them (a log older than the parts: the default part)."""
    return [FaceWiring(x["face"], np.asarray(x["normal_body"], float), x["mux_channel"],
                       x.get("part", DEFAULT_LIGHT_PART)) for x in wiring["faces"]]


def unit_from_wiring(wiring: dict[str, Any]) -> UnitWiring:
    """The unit's wiring as the run's metadata recorded it, parts and the magnetometer's path included (the
    defaults where an older log names none: the unit the bench was built for, its magnetometer through the
    bypass)."""
    return UnitWiring(wiring["imu_address"], wiring["mux_address"], tuple(faces_from_wiring(wiring)),
                      wiring.get("imu_part", DEFAULT_IMU_PART),
                      wiring.get("magnetometer_part", DEFAULT_MAGNETOMETER_PART),
                      magnetometer_path=wiring.get("magnetometer_path", DEFAULT_MAGNETOMETER_PATH))


def replay_setup(path: str | Path, descriptor: ProcedureDescriptor, out_root: Path,
                 console=None) -> tuple[RunSetup, Recording]:
    """The run ``path`` recorded, set up to run again through ``descriptor``'s rebuild."""
    rec = read_recording(path, descriptor)
    run = rec.run
    if run.get("procedure") != descriptor.name:
        raise ConfigError(f"{path} records a {run.get('procedure')!r} run, not {descriptor.name!r}: replay it as "
                          f"'bench run {run.get('procedure')} --replay {path}'")
    if "wiring" not in run or "options" not in run:
        raise LogError(f"{path} was written before replays were possible (no wiring in its metadata)")
    if descriptor.rebuild is None:
        raise LogError(f"{path}: procedure {descriptor.name!r} cannot be replayed")
    where = f"{path}: the run metadata"
    wiring, options = run_wiring(run, where), descriptor.read_options(run_options(run, where, descriptor))
    clock = ReplayClock(start_time(run, where))
    bus = ReplayBus(rec.messages["/bus/transaction"], clock, int(run.get("max_read_bytes", DEFAULT_MAX_READ_BYTES)),
                    stop=RecordedStop.from_events(rec.messages["/procedure/event"]))
    operator = ReplayOperator(rec.messages["/operator/prompt"], console)
    procedure, fixture = descriptor.rebuild(rec, options, wiring, clock)
    setup = RunSetup(procedure=procedure, descriptor=descriptor, out_root=Path(out_root),
                     serial=run.get("serial", "UNKNOWN"), station=f"replay of {run.get('station', '?')}", clock=clock,
                     operator=operator, bus=bus, bus_name=f"replay:{path}", fixture=fixture,
                     emulated=run.get("emulated") == "true",
                     metadata={"replay_of": str(path), "replay_of_sha256": sha256_of(Path(path)),  # which log, if moved
                               "wiring": run["wiring"], "options": run["options"]})
    return setup, rec


def compare_with_recording(result: dict[str, Any], rec: Recording) -> list[str]:
    """Differences between the replayed run's measurements and the recorded ones (empty: identical)."""
    recorded = {m["name"]: m for m in rec.messages["/measurement"]}
    now = {m["name"]: m for m in result["measurements"]}
    out = []
    for name in sorted(set(recorded) | set(now)):
        a, b = recorded.get(name), now.get(name)
        if a is None or b is None:
            out.append(f"{name}: {'only in the replay' if a is None else 'missing from the replay'}")
        elif a["outcome"] != b["outcome"] or not same_value(a["value"], b["value"]):
            out.append(f"{name}: recorded {a['value']} ({a['outcome']}), replayed {b['value']} ({b['outcome']})")
    return out
