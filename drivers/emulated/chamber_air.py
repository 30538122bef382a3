"""The air inside an emulated thermal chamber: a ramp toward the set point, then a first-order settle.

A chamber controller does not step its air: it ramps a working set point from where the air is toward the
new set point at ``ramp_rate_c_per_min`` (the F4's ramp-rate setting; a chamber's heaters and compressor
manage a few °C per minute), and the air follows that working set point with a first-order lag of
``settle_time_constant_s`` (the air mass, its walls and the control loop). So after a set point change the
air rises at the ramp rate, arrives lagging by rate·τ, and settles on the set point with time constant τ.

Both pieces are solved exactly on the clock the chamber runs on (no integration steps): while the working
set point ramps, w(t) = w0 + v·(t − t0), and τ·dx/dt = w − x gives
x(t) = w(t) − v·τ + (x0 − w0 + v·τ)·e^(−(t−t0)/τ); once w has reached the set point S at t1,
x(t) = S + (x(t1) − S)·e^(−(t−t1)/τ). A new set point starts a new ramp from the air as it is then.
The last few segments are kept (not the history) so a reader asking about a moment just before a change is
answered from the segment that held then; memory does not grow with the run.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

DEFAULT_RAMP_RATE_C_PER_MIN = 2.0
DEFAULT_SETTLE_TIME_CONSTANT_S = 120.0
SEGMENTS_KEPT = 4


@dataclass(frozen=True)
class _Segment:
    t0_s: float
    air0_c: float  # x(t0)
    set_point_c: float
    rate_c_per_s: float  # > 0
    tau_s: float  # >= 0
    stuck: bool = False  # a fault: the air stays at air0_c whatever the set point

    @property
    def ramp_end_s(self) -> float:
        return self.t0_s + abs(self.set_point_c - self.air0_c) / self.rate_c_per_s

    def _lagged(self, x0: float, target: float, dt: float) -> float:
        return target if self.tau_s <= 0 else target + (x0 - target) * math.exp(-dt / self.tau_s)

    def air_c(self, t_s: float) -> float:
        if self.stuck:
            return self.air0_c
        dt = max(0.0, t_s - self.t0_s)
        t1 = self.ramp_end_s
        v = math.copysign(self.rate_c_per_s, self.set_point_c - self.air0_c)
        vt = v * self.tau_s
        if t_s <= t1:
            # the working set point starts at the air (w0 = x0)
            return self.air0_c + v * dt - vt * (1.0 - math.exp(-dt / self.tau_s)) if self.tau_s > 0 \
                else self.air0_c + v * dt
        at_end = self.air_c(t1)
        return self._lagged(at_end, self.set_point_c, t_s - t1)

    def working_set_point_c(self, t_s: float) -> float:
        if self.stuck or t_s >= self.ramp_end_s:
            return self.set_point_c
        v = math.copysign(self.rate_c_per_s, self.set_point_c - self.air0_c)
        return self.air0_c + v * max(0.0, t_s - self.t0_s)


class ChamberAir:
    """The air temperature (°C) of an emulated chamber at any time of its clock."""

    def __init__(self, air_c: float, start_s: float, ramp_rate_c_per_min: float = DEFAULT_RAMP_RATE_C_PER_MIN,
                 settle_time_constant_s: float = DEFAULT_SETTLE_TIME_CONSTANT_S):
        if not ramp_rate_c_per_min > 0 or not settle_time_constant_s >= 0:
            raise ValueError("the ramp rate must be above 0 °C/min and the settle time constant at least 0 s")
        self.ramp_rate_c_per_min = ramp_rate_c_per_min
        self.settle_time_constant_s = settle_time_constant_s
        self._segments: deque[_Segment] = deque(maxlen=SEGMENTS_KEPT)
        self._segments.append(self._segment(start_s, air_c, air_c))

    def _segment(self, t_s: float, air_c: float, set_point_c: float, stuck: bool = False) -> _Segment:
        return _Segment(t_s, air_c, set_point_c, self.ramp_rate_c_per_min / 60.0, self.settle_time_constant_s,
                        stuck)

    def _at(self, t_s: float) -> _Segment:
        for segment in reversed(self._segments):
            if segment.t0_s <= t_s:
                return segment
        return self._segments[0]

    @property
    def set_point_c(self) -> float:
        return self._segments[-1].set_point_c

    @property
    def stuck(self) -> bool:
        return self._segments[-1].stuck

    def air_c(self, t_s: float) -> float:
        return self._at(t_s).air_c(t_s)

    def air_array(self, t_s: Sequence[float]) -> list[float]:
        """``air_c`` at each of the times ``t_s``, the same floats: at once when every time falls in the newest
        segment and that one is steady (its air already at its set point, or stuck), where the air is the
        segment's start for good (the emulated chips ask for their samples' times a FIFO drain at a time)."""
        last = self._segments[-1]
        if len(t_s) and min(t_s) >= last.t0_s and (last.stuck or last.air0_c == last.set_point_c):
            return [last.air0_c] * len(t_s)
        return [self.air_c(t) for t in t_s]

    def working_set_point_c(self, t_s: float) -> float:
        return self._at(t_s).working_set_point_c(t_s)

    @property
    def key(self) -> _Segment:
        """Equal for as long as ``air_c`` gives what it gives now at every time: the newest segment (a set point
        or a fault starts a new one). An emulated chip making its samples ahead keeps them while this holds."""
        return self._segments[-1]

    @property
    def changed_from_s(self) -> float:
        """The time from which ``air_c`` last changed (the newest segment's start): before it the air is as it was."""
        return self._segments[-1].t0_s

    def set(self, set_point_c: float, t_s: float) -> None:
        """A new set point from ``t_s`` on: a new ramp from the air as it is then (a stuck air stays stuck)."""
        self._segments.append(self._segment(t_s, self.air_c(t_s), set_point_c, self.stuck))

    def stick(self, stuck: bool, t_s: float) -> None:
        """A fault: the air stops following the set point (a failed compressor, a door left open), or resumes."""
        if stuck != self.stuck:
            self._segments.append(self._segment(t_s, self.air_c(t_s), self.set_point_c, stuck))
