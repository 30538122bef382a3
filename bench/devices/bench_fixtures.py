"""What every bench (emulated, real) supplies to the procedures' builders, so that none sniffs attributes.

A builder takes the bench as :class:`BenchFixtures` and asks it, never ``getattr``: the clock, the jig the
unit is set in by hand, the light panel, the station's settings for each procedure, the lab's magnetic field
and the attitude fixture for a set of poses. ``fixtures.emulated_bench.EmulatedBench`` and
``bench.run.real_bench.RealBench`` satisfy it structurally (``tests/devices/test_bench_fixtures.py`` checks
both). The fixture types are named in comments, not imported: this package sits below ``fixtures`` (see
``bench/devices/__init__.py``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple, Protocol, runtime_checkable

import numpy as np

STATION_LAB_FIELD = "station file [lab] magnetic_field_uT"


class LabField(NamedTuple):
    """The lab's magnetic field (µT, fixture frame) and where the bench knows it from, for the log."""

    field_fixture_uT: np.ndarray
    source: str  # STATION_LAB_FIELD, or "emulation profile [ak8963] lab_field_uT"


@runtime_checkable
class BenchFixtures(Protocol):
    """The fixtures of one bench. ``panel`` (fixtures.light_panel.LightPanel) may open the panel's port when
    first asked for, and raises a ConfigError when the station has none; ``station_settings`` holds a
    procedure's own table of the station file by its name, as the procedure's reader gave it (opaque here;
    empty when the station says nothing); ``lab_field_uT`` is the station's [lab] magnetic_field_uT, None
    when it has none. (``isinstance(bench, BenchFixtures)`` reads every member, so it opens a real panel.)"""

    clock: Any  # bench.run.clock: RealClock or VirtualClock
    jig: Any  # fixtures: ManualJig or EmulatedJig, the jig of the hand-placed positions
    hands: Any  # bench.devices.fixture_capabilities.Hands: fixtures.hands.ManualHands or EmulatedHands
    # bench.devices.fixture_capabilities.AutomatedJig: the motorised positioner that puts the unit in the six
    # positions itself (fixtures.automated_jig.EmulatedAutomatedJig); None on a bench without one (every real
    # station so far: no positioner driver exists)
    automated_jig: Any
    # bench.devices.fixture_capabilities.Chamber: the station's [chamber] (a real bench opens its port when first
    # asked for it), None when the station names none; the emulated bench's emulated chamber unless its station
    # says transport = "none"
    chamber: Any
    station_settings: Mapping[str, Any]
    lab_field_uT: Any  # np.ndarray (µT, fixture frame) or None

    @property
    def panel(self) -> Any: ...

    def lab_field(self) -> LabField | None:
        """The lab's field: the station's survey first, else what the bench itself knows (an emulated world's);
        None when neither says."""

    def attitude_fixture(self, poses: tuple) -> Any:
        """The light panel as the fixture (fixtures.attitude_fixture.AttitudeFixture) the unit is set down on
        in ``poses`` (fixtures.attitude_fixture.Pose): by the technician's hands, or by the emulator."""

    def close(self) -> None:
        """Release what the bench opened (a real station's transport and panel port), whatever happened."""


def station_lab_field(field_uT: Any) -> LabField | None:
    """The field a station's [lab] gives (µT, fixture frame), if it gives one."""
    if field_uT is None:
        return None
    return LabField(np.asarray(field_uT, float), STATION_LAB_FIELD)
