"""``bench log reanalyze``: the procedure's analysis run again on the samples a log holds, with today's code.

The procedure's descriptor does the analysis (``reanalyse``): it takes the
samples exactly as the run used them and calls the same pure function the live
run calls. The limits are the ones the run was judged by, and the outcome is
decided again by the rule of a live run (:func:`bench.run.records.rejudge`).
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.errors import ConfigError
from bench.log.capture_samples import CaptureReader
from bench.log.imu_samples import BATCH_TOPIC, PER_SAMPLE_TOPIC
from bench.log.imu_samples import TOPICS as IMU_TOPICS
from bench.log.logfile import READ_ERRORS, LogError, message_batches
from bench.log.values import (
    Lookup,
    check_readable,
    named_procedure,
    parse_json,
    validate_event,
    validate_message,
)
from bench.run.descriptor import ProcedureDescriptor
from bench.run.records import rejudge, same_value

TOPICS = ("/result", "/measurement", "/procedure/event", PER_SAMPLE_TOPIC, BATCH_TOPIC, "/light/reading",
          "/mag/sample", "/attitude/estimate")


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
        return same_value(self.logged, self.recomputed)


@dataclass
class Reanalysis:
    procedure: str
    rows: list[Comparison]
    logged_outcome: str
    recomputed_outcome: str

    @property
    def outcome_changed(self) -> bool:
        return self.logged_outcome != self.recomputed_outcome


def _read(path: Path, lookup: Lookup) -> dict[str, Any]:
    """The messages re-analysis uses, each value checked ("message N" counts a topic's messages in file order):
    the events' fields once the /result has said whose they are, before anything reads them. Each topic is a
    list of messages in sample order (by publish time, the sample's time in every log; ties in file order),
    except "/imu/sample": the captures' samples as :class:`bench.log.capture_samples.CaptureSamples` (the
    bulk of a log, kept as columns and never decoded one by one), from whichever layout the log holds (one
    /imu/sample message per sample before adcs-bench 0.3, one /imu/samples message per drain since)."""
    check_readable(path)
    messages: dict[str, list] = defaultdict(list)  # (publish time, message), sorted below: a stable order
    counts: dict[str, int] = defaultdict(int)
    events: list[tuple[dict[str, Any], str]] = []
    captures = CaptureReader(path)  # the samples of the captures, as columns: most of a log, kept small
    try:
        for topics, batch in message_batches(path, set(TOPICS), columns={PER_SAMPLE_TOPIC}):
            captures.add_chunk(topics, batch, counts)  # the IMU's samples: the captures' columns, never dicts
            for channel, _, _, publish_time, data in batch.messages:
                topic = topics[channel]
                if topic in IMU_TOPICS:
                    continue
                counts[topic] += 1
                where = f"{path}: {topic} message {counts[topic]}"
                message = parse_json(data, where)
                messages[topic].append((publish_time, validate_message(topic, message, where,
                                                                       descriptor=named_procedure(lookup, message))))
                if topic == "/procedure/event":
                    events.append((message, where))
        captures.finish()
    except READ_ERRORS as exc:
        raise LogError(f"{path} cannot be read to the end ({str(exc) or type(exc).__name__}): "
                       "run 'bench log verify' on it") from None
    if not messages["/result"]:
        raise LogError(f"{path} holds no /result message: the run did not end, so there is nothing to compare")
    descriptor = named_procedure(lookup, sorted(messages["/result"], key=lambda item: item[0])[-1][1])
    for event, where in events:
        validate_event(event, where, descriptor)
    ordered: dict[str, Any] = {topic: [m for _, m in sorted(items, key=lambda item: item[0])]
                               for topic, items in messages.items()}
    ordered[PER_SAMPLE_TOPIC] = captures.samples.in_sample_order()
    return ordered


def reanalyze(path: str | Path, lookup: Callable[[str], ProcedureDescriptor | None]) -> Reanalysis:
    """Re-run the analysis of the log at ``path``; ``lookup`` gives the descriptor of the logged procedure."""
    path = Path(path)
    messages = _read(path, lookup)
    result = messages["/result"][-1]
    procedure = result["procedure"]
    descriptor = lookup(procedure)
    if descriptor is None:
        raise LogError(f"{path} is a {procedure!r} run, a procedure this bench does not have: install the "
                       "package that provides it to re-analyse the log")
    if descriptor.reanalyse is None:
        raise ConfigError(f"{path} is a {procedure!r} run, which has no analysis to re-run (it records; "
                       "'bench log export' and 'bench log plot' show what it recorded)")
    try:
        values = descriptor.reanalyse(messages, path)
    except (KeyError, IndexError, ValueError, TypeError, ArithmeticError) as exc:
        if result.get("outcome") in ("ERROR", "ABORTED"):  # stopped before the analysis: nothing is missing
            raise LogError(f"{path}: this {procedure} run ended {result['outcome']} before its analysis, so there "
                           "is nothing to re-analyse; 'bench log info' and 'bench log report' show what it "
                           "recorded") from None
        raise LogError(f"{path} lacks what the {procedure} analysis needs ({type(exc).__name__}: {exc})") from None
    logged = messages.get("/measurement", [])
    if not logged:  # a run stopped before its first measurement: nothing to compare the analysis with
        raise LogError(f"{path}: this {procedure} run ended {result.get('outcome', '?')} before it took any "
                       "measurement, so there is nothing to re-analyse; 'bench log info' and 'bench log report' show "
                       "what it recorded")
    again = [m if m["name"] not in values else {**m, "value": _finite_or_none(values[m["name"]])} for m in logged]
    judged, outcome = rejudge(result, again)
    rows = [Comparison(m["name"], m["unit"], m["value"], n["value"], m["outcome"], j.outcome.value)
            for m, n, j in zip(logged, again, judged, strict=True)]
    return Reanalysis(procedure, rows, result["outcome"], outcome.value)


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None
