"""Rebuilding a streaming capture from its log, for a replay."""

from __future__ import annotations

from typing import Any

from bench.log.replay import faces_from_wiring
from procedures.record.descriptor import RecordOptions
from procedures.record.procedure import RecordCapture
from procedures.six_position.replay import ReplayJig


def rebuild(recording, options: RecordOptions, wiring: dict[str, Any], clock) -> tuple[Any, Any]:
    procedure = RecordCapture(options.duration_s, options.rate_hz, wiring["imu_address"], wiring["mux_address"],
                              faces_from_wiring(wiring))
    return procedure, ReplayJig(recording.messages["/fixture/state"])  # as live: the capture runs on the jig
