"""``bench run thermal --resume LOG``: what an interrupted run completed, read back from its log.

A run over a real chamber takes hours, and the log is its record: every completed set point is one
``setpoint_done`` event (its means, the die and chamber temperatures, the soak time) and the run's plan is its
``plan`` event. Resuming reads both back (every value checked as a replay checks it), and the new run starts at
the first set point the old one did not complete. The new log names the log it resumed and carries the
completed set points' events again, so that it alone re-analyses to the whole fit. A log is read once it is
finished: one cut short by a crash is first sealed with ``bench log recover``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.errors import ConfigError
from bench.log.replay import read_recording
from procedures.thermal.procedure import SetPoint


@dataclass(frozen=True)
class Resumed:
    plan: tuple[SetPoint, ...]
    points: list[dict[str, Any]]  # the completed set points' setpoint_done fields, in order
    log: str  # the log resumed
    six_position: bool = False  # its set points each had a six-position round (an automated jig)


def logged_plan(messages: dict[str, list[dict[str, Any]]]) -> tuple[SetPoint, ...] | None:
    """The plan a thermal log's ``plan`` event gives (None when it has none)."""
    for event in messages.get("/procedure/event", []):
        if event.get("event") == "plan":
            return tuple(SetPoint(p["set_point_c"], p["leg"]) for p in event["fields"]["setpoints"])
    return None


def logged_six_position(messages: dict[str, list[dict[str, Any]]]) -> bool:
    """Whether the log's plan took six positions at every set point (logs before the automated jig: never)."""
    for event in messages.get("/procedure/event", []):
        if event.get("event") == "plan":
            return bool(event["fields"].get("six_position"))
    return False


def completed_points(messages: dict[str, list[dict[str, Any]]]) -> list[dict[str, Any]]:
    return [e["fields"] for e in messages.get("/procedure/event", []) if e.get("event") == "setpoint_done"]


def read_resumed(path: Path, descriptor) -> Resumed:
    """The plan and the completed set points of the thermal log ``path``, refused in one sentence when it is not
    one or holds nothing left to do."""
    recording = read_recording(path, descriptor)
    procedure = recording.run.get("procedure")
    if procedure != descriptor.name:
        raise ConfigError(f"--resume {path}: that is a log of '{procedure}', not of a thermal run")
    plan = logged_plan(recording.messages)
    if not plan:
        raise ConfigError(f"--resume {path}: the log holds no set-point plan (the run ended before it began "
                          "soaking): start a new run instead")
    points = completed_points(recording.messages)
    if len(points) >= len(plan):
        raise ConfigError(f"--resume {path}: that run completed all {len(plan)} set points; nothing is left to "
                          "resume (re-analyse it with 'bench log reanalyze')")
    return Resumed(plan, points, str(path), logged_six_position(recording.messages))
