"""The attitude check's own table of a station file, ``[attitude_check]``: the lamp it lights and the poses.

Read by :func:`read_section`, which the descriptor hands the command line
(``StationSection``), so the station reader knows no procedure. The lab's
magnetic field is the bench's, not the procedure's: ``[lab]`` stays with the
station (``bench.config.station``).
"""

from __future__ import annotations

from dataclasses import dataclass

from bench.config.tomlconfig import Table, read_rotation
from bench.errors import ConfigError
from fixtures.attitude_fixture import POSE_NAME, Pose

TABLE = "attitude_check"


@dataclass(frozen=True)
class AttitudeCheckSetup:
    """What a station says about the attitude check (each part optional)."""

    lamp: int | None = None  # the one lamp lit; None: chosen from the lamp table and the field
    poses: tuple[Pose, ...] = ()  # empty: the default turns


def read_section(t: Table) -> AttitudeCheckSetup:
    """``[attitude_check]``: ``lamp`` and ``[[attitude_check.pose]]`` entries, every key checked."""
    lamp = t.integer("lamp", None, low=0) if t.has("lamp") else None
    poses = []
    for p in t.tables("pose"):
        name = p.string("name", required=True)
        if not POSE_NAME.match(name):
            raise ConfigError(f"{p.source}: key '{p.key('name')}' = {name!r} must be 1 to 32 letters, digits, "
                              "'-' or '_' (it becomes part of a measurement name)")
        poses.append(Pose(name, p.string("description", f"in pose {name}"), read_rotation(p, "body_from_fixture")))
        p.done()
    t.done()
    if len({p.name for p in poses}) != len(poses):
        raise ConfigError(f"{t.source}: two [[attitude_check.pose]] entries share a name; each needs its own")
    return AttitudeCheckSetup(lamp, tuple(poses))


def station_setup(bench) -> AttitudeCheckSetup:
    """The station's attitude-check settings on ``bench`` (the defaults when it says nothing)."""
    return bench.station_settings.get(TABLE) or AttitudeCheckSetup()
