"""What a run records, and the one pure function that decides its outcome.

A :class:`MeasurementSpec` is declared by the step that takes it (name, unit,
what it means); its limits come from the limit files. Judging a value against
its limits happens when the value is recorded, so a value outside its limits
fails its step by itself. :func:`decide_outcome` reads a finished record and
nothing else; :func:`rejudge` decides a logged run again with it, and
:func:`same_value` is the one tolerance a replay or re-analysis is held to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any


class Outcome(StrEnum):
    PASS = "PASS"
    FAIL = "FAIL"
    ERROR = "ERROR"
    ABORTED = "ABORTED"
    SKIPPED = "SKIPPED"  # a step that never ran because an earlier one ended the run, or the technician skipped

    def __str__(self) -> str:
        return self.value


# The resolution a measurement is reported to, in its unit, when its declaration names none: the least
# digit that means something for values of that unit on this bench (a mean of many readings is finer than
# one reading, so a count of events is whole but a mean of counts is not). Reports round to it, so a
# value like 1.272e-14 where 0 is meant shows as 0.
UNIT_RESOLUTION = {"count": 1.0, "counts": 0.001, "mg": 0.001, "%": 0.001, "deg": 0.001}
DEFAULT_RESOLUTION = 0.0001  # a unit not in the table: four decimals


def default_resolution(unit: str) -> float:
    return UNIT_RESOLUTION.get(unit, DEFAULT_RESOLUTION)


def usable_resolution(value: Any) -> float | None:
    """A logged resolution if it is a positive finite number (a log from before resolutions, or a damaged
    one, gives None: the unit's default then applies)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        return None
    return float(value)


@dataclass(frozen=True)
class MeasurementSpec:
    """A measurement as a step declares it. Limits are inclusive; None means unbounded.

    ``resolution`` (in ``unit``) is the step a report rounds the value to; None takes the unit's
    (:data:`UNIT_RESOLUTION`). It changes how a value is shown, never how it is judged.
    """

    name: str
    unit: str
    description: str
    low: float | None = None
    high: float | None = None
    resolution: float | None = None

    def with_limits(self, low: float | None, high: float | None) -> MeasurementSpec:
        return MeasurementSpec(self.name, self.unit, self.description, low, high, self.resolution)

    def judge(self, value: float, step: str) -> Measurement:
        value = float(value)
        ok = math.isfinite(value) and (self.low is None or value >= self.low) and (
            self.high is None or value <= self.high)
        return Measurement(self.name, value, self.unit, self.low, self.high,
                           Outcome.PASS if ok else Outcome.FAIL, self.description, step,
                           self.resolution if self.resolution is not None else default_resolution(self.unit))


@dataclass(frozen=True)
class Measurement:
    name: str
    value: float
    unit: str
    low: float | None
    high: float | None
    outcome: Outcome
    description: str = ""
    step: str = ""
    resolution: float | None = None  # what a report rounds to (unit); None: the unit's default

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "value": _finite_or_none(self.value), "unit": self.unit,
                "low": self.low, "high": self.high, "outcome": self.outcome.value,
                "description": self.description, "step": self.step,
                "resolution": self.resolution if self.resolution is not None else default_resolution(self.unit)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Measurement:
        value = d.get("value")
        return cls(d["name"], float("nan") if value is None else float(value), d["unit"], d.get("low"),
                   d.get("high"), Outcome(d["outcome"]), d.get("description", ""), d.get("step", ""),
                   usable_resolution(d.get("resolution")))


def _finite_or_none(x: float) -> float | None:
    return x if math.isfinite(x) else None


@dataclass
class StepRecord:
    name: str
    title: str
    outcome: Outcome = Outcome.SKIPPED
    started: float | None = None
    ended: float | None = None
    message: str = ""

    def as_dict(self) -> dict[str, Any]:
        return {"name": self.name, "title": self.title, "outcome": self.outcome.value,
                "started": self.started, "ended": self.ended, "message": self.message}


@dataclass
class RunRecord:
    procedure: str
    serial: str
    station: str
    software_version: str
    started: float
    title: str = ""
    ended: float | None = None
    steps: list[StepRecord] = field(default_factory=list)
    measurements: list[Measurement] = field(default_factory=list)
    error: str | None = None  # one sentence: what failed, where, what to do
    aborted: str | None = None  # why the run was stopped by the operator
    data: dict[str, Any] = field(default_factory=dict)  # procedure-specific results
    calibration: dict[str, Any] | None = None
    warnings: list[str] = field(default_factory=list)  # each distinct warning once, in the order first given
    warning_counts: dict[str, int] = field(default_factory=dict)  # how many times each was given

    def warn(self, message: str) -> None:
        """Note a warning. One given again is counted, not repeated: a sensor can warn once per sample (a
        magnetometer near a magnet overflowed 5,714 times in one run), and 5,714 copies made the result
        unreadable and its log chunk compress past what any reader trusts."""
        if message not in self.warning_counts:
            self.warnings.append(message)
            self.warning_counts[message] = 0
        self.warning_counts[message] += 1

    def stated_warnings(self) -> list[str]:
        """The warnings as the result states them: each once, with the number of times when more than one."""
        return [w if self.warning_counts.get(w, 1) <= 1 else f"{w} ({self.warning_counts[w]} times)"
                for w in self.warnings]


def decide_outcome(record: RunRecord) -> Outcome:
    """ABORTED beats ERROR beats FAIL: a run that was stopped or broke proves nothing about the unit.

    A run that completed with no measurement at all is an ERROR too: PASS has
    to be earned by values inside their limits.
    """
    if record.aborted is not None:
        return Outcome.ABORTED
    if record.error is not None or any(s.outcome is Outcome.ERROR for s in record.steps):
        return Outcome.ERROR
    if not record.measurements:
        return Outcome.ERROR
    if any(m.outcome is not Outcome.PASS for m in record.measurements):
        return Outcome.FAIL
    return Outcome.PASS


def same_value(a: float | None, b: float | None, rel: float = 1e-9) -> bool:
    """Two values of one measurement agree: both absent (not finite), or within ``rel`` of the first (an
    absolute ``rel`` below 1). Replays and re-analyses are held to the recording by this one rule."""
    if a is None or b is None or not math.isfinite(a) or not math.isfinite(b):
        return (a is None or not math.isfinite(a)) and (b is None or not math.isfinite(b))
    return abs(a - b) <= rel * max(1.0, abs(a))


def judge_logged(m: dict[str, Any]) -> Measurement:
    """A logged measurement (its /measurement message) judged again against its logged limits."""
    value = m.get("value")
    spec = MeasurementSpec(m.get("name", ""), m.get("unit", ""), m.get("description", ""), m.get("low"), m.get("high"),
                           usable_resolution(m.get("resolution")))
    return spec.judge(float("nan") if value is None else value, m.get("step", ""))


def rejudge(result: dict[str, Any], measurements: list[dict[str, Any]]) -> tuple[list[Measurement], Outcome]:
    """A logged run decided again by the rule of a live run (:func:`decide_outcome`).

    Each measurement is judged against its logged limits, and the outcome is decided from them with the
    steps, error and abort the logged ``result`` gives. ``bench log verify`` holds the log's own verdict to
    this; ``bench log reanalyze`` hands it recomputed values.
    """
    judged = [judge_logged(m) for m in measurements]
    record = RunRecord(str(result.get("procedure", "")), "", "", "", 0.0)
    record.steps = [StepRecord(s["name"], s.get("title", ""), Outcome(s["outcome"])) for s in result.get("steps", [])]
    record.measurements = judged
    record.error, record.aborted = result.get("error"), result.get("aborted")
    return judged, decide_outcome(record)
