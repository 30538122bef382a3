"""What procedures use of each kind of test fixture, as structural protocols beside the devices' own.

Each fixture exists three times, side by side: on a real station (``fixtures.jig.ManualJig``,
``fixtures.light_panel.LightPanel`` on its serial controller, ``fixtures.attitude_fixture.AttitudeFixture``),
emulated (``EmulatedJig``, the panel on ``EmulatedPanelController``, ``EmulatedAttitudeFixture``) and in a
replay (the procedures' ``replay`` modules rebuild them from the log). A procedure is written against these
protocols only, so any of the three serves it; ``tests/devices/test_fixture_capabilities.py`` holds every
implementation to them. The thermal chamber (issue 14) joins them the same way: a Watlow F4 over Modbus
(``drivers.watlow_f4.WatlowF4Chamber``), the emulated one (``fixtures.emulated_chamber.EmulatedChamber``), a
manual one and none (``fixtures.chamber``); its errors are ``drivers.watlow_f4.ChamberError`` sentences.
A jig that moves the unit itself (issue 14: the six-position calibration at each of a chamber's set points) is
an :class:`AutomatedJig`: ``fixtures.automated_jig.EmulatedAutomatedJig`` turns the emulated world; a real
motorised positioner's driver would implement the same protocol (no such driver exists yet: see
``fixtures/stations/README.md`` for what it must provide).
The technician's hands with no fixture at all (issue 15: turning the unit through many orientations, holding it
still in many) are :class:`Hands`: ``fixtures.hands.ManualHands`` asks the technician, ``EmulatedHands`` turns
the emulated world.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Placing(Protocol):
    """A fixture the unit is set in by the technician (or by the emulator): it names what it holds."""

    name: str

    def place(self, target: Any, prompt: Any, operator: Any) -> str | None:
        """Set the unit as ``target`` asks (asking the technician with ``prompt``); return what the fixture
        reports was placed, when it can tell (an emulated jig knows; a manual one says None)."""

    def attitude_quaternion(self) -> list[float] | None: ...  # body from lab, scalar first; None: unknown


@runtime_checkable
class Jig(Placing, Protocol):
    """A jig that sets the unit in known orientations (the six of seed Table 1): place it, and hold it still
    while capturing."""

    def capture_started(self, position: Any) -> None: ...  # an emulated technician may bump it now


@runtime_checkable
class AutomatedJig(Jig, Protocol):
    """A motorised jig (a two-axis positioner inside the chamber) that puts the unit in each of the six positions
    of seed Table 1 on command, with no technician. The unit is mounted on it once (``place`` asks for that with
    its prompt, then moves to ``target``); after that ``move_to`` alone sets each position."""

    automated: bool  # True: procedures may command positions without asking anyone

    def move_to(self, position: Any) -> Movement:
        """Put the unit in ``position`` (a ``bench.analysis.six_position.Position``) and return once the jig holds
        it there (``still_from_s``: when the motion ended); a positioner fault is a HardwareError sentence."""


@runtime_checkable
class PanelController(Protocol):
    """The light panel's controller: identified, how many lamps, one lamp on or all off, which is lit."""

    def identify(self) -> str: ...

    def lamp_count(self) -> int: ...

    def lamp_on(self, index: int) -> None: ...

    def all_off(self) -> None: ...

    def lit(self) -> int | None: ...


@runtime_checkable
class LightPanel(Protocol):
    """Lamps at known directions (fixture frame) over the unit, which stands on the panel as
    ``body_from_fixture`` says; one lamp at a time is lit."""

    name: str
    controller: PanelController
    lamps: list  # fixtures.light_panel.PanelLamp: index and direction_fixture (unit vector)
    body_from_fixture: np.ndarray
    lit: int | None

    def switch(self, index: int | None) -> None: ...  # one lamp alone, or None: all off; waits until settled

    def direction_body(self, index: int) -> np.ndarray: ...  # from the unit's centre to the lamp, body frame (truth)

    def direction_fixture(self, index: int) -> np.ndarray: ...  # the same in the fixture frame

    def distance_m(self, index: int) -> float: ...  # from the unit's centre to the lamp (inf: far)

    def attitude_quaternion(self) -> list[float] | None: ...


@runtime_checkable
class PosingPanel(LightPanel, Placing, Protocol):
    """The attitude fixture: the light panel on which the unit is set in known poses."""


@runtime_checkable
class Chamber(Protocol):
    """A thermal chamber the unit sits in: given a set point, it brings its air there (or asks the technician
    to); its state goes on /fixture/state with every set point."""

    name: str  # "watlow-f4", "emulated", "manual", "none"

    def set_point_c(self, value_c: float) -> None:
        """Bring the air to ``value_c`` (°C); returns once asked (it does not wait for the air). A manual chamber
        asks the technician; none refuses with ChamberError."""

    def air_c(self) -> float | None: ...  # the chamber's process value (°C); None when unknown (manual, none)

    def state(self) -> dict: ...  # JSON: chamber, set_point_c, air_c, mode, alarms (a list of sentences)

    def close(self) -> None: ...  # release its port


class Movement(NamedTuple):
    """When a motion of the hands happens (virtual or real seconds, the bench clock's): None where only the
    sensors can tell (a technician's hands)."""

    moving_from_s: float | None  # the motion starts
    still_from_s: float | None  # it has ended: the unit is at rest
    still_until_s: float | None  # and is held still until then (None: until the next motion)


@runtime_checkable
class Hands(Protocol):
    """The technician's hands on the unit, with no jig: turns about a body axis, a tumble through orientations
    covering the sphere, and a new still orientation far from the ones before. Each may ask the technician
    first (``prompt`` through ``operator``; a manual one has its own words when given no prompt)."""

    name: str
    emulated: bool

    def turn(self, axis: str, degrees: float, seconds: float, operator: Any = None,
             prompt: Any = None) -> Movement:
        """Turn the unit by ``degrees`` about its body ``axis`` ('x', '-y', ...) over about ``seconds``."""

    def tumble(self, seconds: float, operator: Any = None, prompt: Any = None) -> Movement:
        """Turn it slowly through as many orientations as can be, for about ``seconds``."""

    def new_orientation(self, hold_s: float, operator: Any = None, prompt: Any = None,
                        turn_s: float = ...) -> Movement:
        """Turn it to an orientation unlike those before, then hold it still for ``hold_s``."""
