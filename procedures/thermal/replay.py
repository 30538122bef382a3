"""Rebuilding a thermal run from its log, for a replay: the jig's placement and the chamber's states from
/fixture/state, the drains at the logged interval, the set points from the logged options; a run on an
automated jig gets a replay of its moves (each ends when the recording's jig reported it in place)."""

from __future__ import annotations

from typing import Any

from bench.devices.fixture_capabilities import Movement
from bench.log.replay import unit_from_wiring
from procedures.record.replay import logged_drain_interval_s
from procedures.six_position.replay import ReplayJig
from procedures.thermal.descriptor import ThermalOptions
from procedures.thermal.procedure import ThermalCharacterisation
from procedures.thermal.resume import completed_points, logged_plan, logged_six_position

FAR_C = float("inf")  # an air reading of a poll the live run found short of its set point


class ReplayChamber:
    """The chamber as the log saw it: set points are taken (the log holds what it did); its states are the
    logged ones, in order, and its air readings answer the live run's polls as they went: short of the set point
    until the poll its ``air_reached`` event counts, then the set point, then the air the set point logged."""

    def __init__(self, name: str, states: list[dict[str, Any]], events: list[dict[str, Any]]):
        self.name = name
        self.states = [s.get("chamber") or {} for s in states]
        self.shown: dict[str, Any] = {}
        self.airs: list[float | None] = []
        for e in events:
            fields = e.get("fields") or {}
            if e.get("event") == "air_reached":
                air = fields.get("air_c")
                self.airs += [FAR_C] * (int(fields.get("polls", 1)) - 1) + [air]
            elif e.get("event") == "setpoint_done" and fields.get("set_point_c") is not None:
                self.airs.append(fields.get("air_c"))

    def set_point_c(self, value_c: float) -> None:
        pass

    def _next(self) -> dict[str, Any]:
        if self.states:
            self.shown = self.states.pop(0)
        return self.shown

    def state(self) -> dict:
        return self._next()

    def air_c(self) -> float | None:
        return self.airs.pop(0) if self.airs else FAR_C

    def close(self) -> None:
        """Nothing to release."""


class ReplayAutomatedJig(ReplayJig):
    """The automated jig in a replay: each placement and move takes the next logged state, and lasts until the
    time the recording logged it (when its jig was in place), as the live jig's move did."""

    name = "automated-jig (replay)"
    automated = True

    def __init__(self, states: list[dict[str, Any]], clock):
        super().__init__(states)
        self.clock = clock

    def _next_state(self) -> dict[str, Any]:
        if not self.states:
            self.pose = None
            return {}
        self.clock.sleep(max(0.0, float(self.states[0].get("time", 0.0)) - self.clock.now()))
        state = self.states.pop(0)
        self.pose = state.get("body_from_lab_quaternion")
        return state

    def place(self, position, prompt, operator) -> str | None:
        operator.ask(prompt)
        return self._next_state().get("placed")

    def move_to(self, position) -> Movement:
        self._next_state()
        return Movement(None, None, None)


def rebuild(recording, options: ThermalOptions, wiring: dict[str, Any], clock) -> tuple[Any, Any]:
    """The plan, and a resumed run's earlier set points, from the log itself (the --calibration files and the log
    a run resumed are not read again: they may be gone); a replay reproduces the measurements."""
    states = recording.messages.get("/fixture/state", [])
    events = recording.messages.get("/procedure/event", [])
    chamber_states = [m for m in states if "chamber" in m]
    placements = [m for m in states if "chamber" not in m]
    name = chamber_states[0]["fixture"].removeprefix("chamber:") if chamber_states else "none"
    setpoints = logged_plan(recording.messages) or ()
    resumed_from = next((e["fields"].get("resumed_from") for e in events if e.get("event") == "plan"), None)
    resumed = completed_points(recording.messages) if resumed_from else []
    done = next((e["fields"].get("completed", 0) for e in events if e.get("event") == "resumed"), 0)
    chamber = ReplayChamber(name, chamber_states, [e for e in events if e not in _resumed_events(events, done)])
    six_position = logged_six_position(recording.messages)
    procedure = ThermalCharacterisation(setpoints, chamber, unit_from_wiring(wiring),
                                        drain_interval_s=logged_drain_interval_s(recording),
                                        resumed=resumed[:done], resumed_from=resumed_from or "",
                                        six_position=six_position)
    return procedure, ReplayAutomatedJig(placements, clock) if six_position else ReplayJig(placements)


def _resumed_events(events: list[dict[str, Any]], done: int) -> list[dict[str, Any]]:
    """The setpoint_done events a resumed run copied from the log it resumed (no chamber poll answered them)."""
    return [e for e in events if e.get("event") == "setpoint_done"][:done]
