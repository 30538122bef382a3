"""Building a thermal run: the set-point plan from the options or the station, the chamber from the bench, the
--calibration files' sections to carry, and the range checks.

The plan is the way up and the way back down (the way up's set points but the highest, in reverse), so the
hysteresis is measured at every set point but the top. A bench without a chamber ("none") cannot step the
temperature: its plan is a passive warm-up, captures taken as the die heats itself from power-on.

The six positions at every set point need an automated jig (the bench's ``automated_jig``; only the emulated
bench has one so far): asked for by ``--six-position`` or by the station's ``[jig] automated = true``; a resumed
run keeps the route its log took.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.config.station import JIG_TABLE, JigSetup
from bench.config.tomlconfig import Table
from bench.errors import ConfigError
from fixtures.chamber import NoChamber
from procedures.thermal.descriptor import DEFAULT_SETPOINTS_C, DESCRIPTOR, ThermalOptions
from procedures.thermal.procedure import SetPoint, ThermalCharacterisation
from procedures.thermal.resume import Resumed, read_resumed

MIN_SETPOINTS = 3  # the way up: three temperatures at least, so that a curve can be told from a line
MAX_SETPOINTS = 40
LOWEST_C, HIGHEST_C = -70.0, 150.0  # a test chamber's range (the F4 takes more; the unit's −40..85 °C is narrower)


@dataclass(frozen=True)
class ThermalStation:
    """A station's [thermal] table: the set points of its way up (°C), or None for the default."""

    setpoints_c: tuple[float, ...] | None = None


def read_station_section(t: Table) -> ThermalStation:
    """``[thermal] setpoints_c = [-20, 0, 20, 40, 60]``: the way up, every key checked."""
    values = t._checked("setpoints_c", False, lambda v: isinstance(v, list) and all(
        isinstance(x, (int, float)) and not isinstance(x, bool) for x in v), "a list of temperatures in °C")
    t.done()
    if values is None:
        return ThermalStation()
    _check_way_up(tuple(float(v) for v in values), f"{t.source}: key '{t.key('setpoints_c')}'")
    return ThermalStation(tuple(float(v) for v in values))


def parse_setpoints(text: str) -> tuple[float, ...]:
    """``"-20,0,20"`` as set points (°C), refused in one sentence when it is not a list of numbers."""
    try:
        values = tuple(float(word) for word in text.split(","))
    except ValueError:
        raise ConfigError(f"--setpoints must be temperatures in °C separated by commas (-20,0,20,40,60), not "
                          f"{text!r}") from None
    _check_way_up(values, "--setpoints")
    return values


def _check_way_up(values: tuple[float, ...], where: str) -> None:
    if not MIN_SETPOINTS <= len(values) <= MAX_SETPOINTS:
        raise ConfigError(f"{where} must give {MIN_SETPOINTS} to {MAX_SETPOINTS} set points, not {len(values)}")
    if not all(math.isfinite(v) and LOWEST_C <= v <= HIGHEST_C for v in values):
        raise ConfigError(f"{where}: every set point must be from {LOWEST_C:g} to {HIGHEST_C:g} °C")
    if any(b <= a for a, b in zip(values, values[1:], strict=False)):
        raise ConfigError(f"{where} must rise from one set point to the next (the way down is added)")


def check(options: ThermalOptions) -> None:
    if options.setpoints:
        parse_setpoints(options.setpoints)
    if options.resume and options.setpoints:
        raise ConfigError("--resume continues the logged run's own set points: give --resume or --setpoints, "
                          "not both")


def plan(way_up: tuple[float, ...]) -> tuple[SetPoint, ...]:
    """The way up and back down: every set point of the way up, then all but the highest in reverse."""
    return (tuple(SetPoint(c, "up") for c in way_up) +
            tuple(SetPoint(c, "down") for c in reversed(way_up[:-1])))


def way_up(options: ThermalOptions, station: ThermalStation | None) -> tuple[float, ...]:
    if options.setpoints:
        return parse_setpoints(options.setpoints)
    if station is not None and station.setpoints_c is not None:
        return station.setpoints_c
    return DEFAULT_SETPOINTS_C


def six_position_route(options: ThermalOptions, bench, resumed: Resumed | None) -> bool:
    """Whether the run takes six positions at every set point, refused in one sentence when the bench cannot."""
    jig = getattr(bench, "station_settings", {}).get(JIG_TABLE) or JigSetup()
    if resumed is not None and options.six_position and not resumed.six_position:
        raise ConfigError("--resume continues the logged run as it was taken, in one fixed pose: leave out "
                          "--six-position")
    wanted = resumed.six_position if resumed is not None else options.six_position or jig.automated
    if wanted and bench.automated_jig is None:
        why = ("the run it resumes took six positions at every set point" if resumed is not None and
               not options.six_position else "--six-position needs an automated jig")
        raise ConfigError(f"{why}, and this bench has none: only the emulated bench has one so far (--emulate, "
                          "or an emulated station)")
    return wanted


def build(options: ThermalOptions, wiring, bench) -> tuple[Any, Any]:
    chamber = getattr(bench, "chamber", None) or NoChamber()
    station = getattr(bench, "station_settings", {}).get("thermal")
    if chamber.name == "none" and options.setpoints:
        raise ConfigError("--setpoints needs a chamber, and this station has none (its [chamber] transport is "
                          "\"none\" or absent): leave --setpoints out for a passive warm-up, or give the chamber")
    resumed = read_resumed(Path(options.resume), DESCRIPTOR) if options.resume else None
    if resumed is not None:
        setpoints = resumed.plan
    else:
        setpoints = () if chamber.name == "none" else plan(way_up(options, station))
    six_position = six_position_route(options, bench, resumed)
    procedure = ThermalCharacterisation(setpoints, chamber, wiring, resumed=resumed.points if resumed else (),
                                        resumed_from=resumed.log if resumed else "", six_position=six_position)
    return procedure, bench.automated_jig if six_position else bench.jig
