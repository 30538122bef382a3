"""Rebuilding a six-position run from its log, for a replay: the jig's placements come from the log."""

from __future__ import annotations

from typing import Any

from bench.log.replay import unit_from_wiring
from procedures.six_position.descriptor import SixPositionOptions
from procedures.six_position.procedure import SixPositionCalibration


class ReplayJig:
    """The jig in a replay: the technician's recorded answers, and the positions the log says were placed."""

    name = "six-position-jig (replay)"
    emulated = False

    def __init__(self, states: list[dict[str, Any]]):
        self.placed = [s.get("placed") for s in states]

    def place(self, position, prompt, operator) -> str | None:
        operator.ask(prompt)
        return self.placed.pop(0) if self.placed else None

    def capture_started(self, position) -> None:
        pass

    def attitude_quaternion(self) -> None:
        return None


def rebuild(recording, options: SixPositionOptions, wiring: dict[str, Any], clock) -> tuple[Any, Any]:
    unit = unit_from_wiring(wiring)
    procedure = SixPositionCalibration(options.capture_seconds, imu_address=unit.imu_address,
                                       imu_part=unit.imu_part)
    return procedure, ReplayJig(recording.messages["/fixture/state"])
