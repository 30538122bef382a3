"""Rebuilding a magnetometer calibration from its log, for a replay: the unit's wiring and the lab's field
strength as logged, and hands that only ask what the recorded run asked (the bus replay moves the unit)."""

from __future__ import annotations

from typing import Any

from bench.devices.fixture_capabilities import Movement
from bench.log.replay import unit_from_wiring
from procedures.mag_calibration.descriptor import MagCalibrationOptions
from procedures.mag_calibration.procedure import MagCalibration

NO_MOVEMENT = Movement(None, None, None)


class ReplayHands:
    """The hands in a replay: the recorded prompts answered as recorded, no motion of their own."""

    name = "hands (replay)"

    def __init__(self, emulated: bool):
        self.emulated = emulated  # as the recorded run's: the same script, so the same prompts

    def turn(self, axis, degrees, seconds, operator=None, prompt=None) -> Movement:
        return self._ask(operator, prompt)

    def tumble(self, seconds, operator=None, prompt=None) -> Movement:
        return self._ask(operator, prompt)

    def new_orientation(self, hold_s, operator=None, prompt=None, turn_s=0.0) -> Movement:
        return self._ask(operator, prompt)

    def attitude_quaternion(self):
        return None

    @staticmethod
    def _ask(operator, prompt) -> Movement:
        if operator is not None and prompt is not None:
            operator.ask(prompt)
        return NO_MOVEMENT


def rebuild(recording, options: MagCalibrationOptions, wiring: dict[str, Any], clock) -> tuple[Any, Any]:
    """The --calibration files are not read again (they may be gone): a replay reproduces the measurements with
    the accelerometer section the run logged, and its calibration.json holds the magnetometer section alone."""
    events = [e for e in recording.messages["/procedure/event"] if e["event"] == "capture_done"]
    fields = events[-1]["fields"] if events else {}
    hands = ReplayHands(bool(fields.get("emulated_hands", True)))
    stopped = [e for e in recording.messages["/procedure/event"] if e["event"] == "stopped_by_technician"]
    procedure = MagCalibration(unit_from_wiring(wiring), hands, options.timeout_s, options.coverage, options.cells,
                               fields.get("survey_field_uT"), accel_section=fields.get("accel_calibration"),
                               stopped_at_tick=stopped[-1]["fields"]["tick"] if stopped else None,
                               own_accel="accel_from_moments" in fields)  # a log from before it: raw "up"
    return procedure, hands
