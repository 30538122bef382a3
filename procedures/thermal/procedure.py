"""Thermal characterisation (``bench run thermal``): the unit in a chamber, stepped through set points.

The unit is set in one fixed pose (on the jig inside the chamber, any of the six positions, squarely) and kept
there. At each set point the chamber is commanded, its state logged on /fixture/state, and the unit soaked
until its own temperature register is steady (:mod:`bench.analysis.soak`: the die lags behind the air and heats
itself, so the air's reading says nothing of it); a soak not reached within ``Settings.soak_timeout_s`` ends
the run with one sentence. Then the IMU is streamed through its FIFO for ``Settings.capture_s`` (every sample
logged) and the magnetometer read beside it; the means, with the die and chamber temperatures and the soak
time, are logged as one ``setpoint_done`` event, which is what re-analysis fits again. Between captures the
FIFO is stopped and the temperature polled every ``Settings.poll_s``: on the emulator the hours of a soak pass
on the virtual clock at a few register reads a minute.

A bench with no chamber ("none") takes a passive warm-up: captures every ``Settings.warmup_interval_s`` from
power-on while the die heats itself, over its self-heating range alone.

With an automated jig (``six_position``: the station's ``[jig] automated = true`` or ``--six-position``) the unit
is mounted on the jig once; at each set point the jig turns it back to the first position before the soak, and
after that position's capture to the other five of seed Table 1 in turn (:mod:`procedures.thermal.six_positions`),
so that the accelerometer's zero-g offsets, and its sensitivities, come from a six-position calibration at every
set point rather than from one pose, where the up axis's sensitivity drift reads as offset drift.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bench.analysis.six_position import POSITIONS_BY_KEY, Position
from bench.analysis.stillness import StillnessThresholds, detect_orientation
from bench.devices.assembly import ImuPlan, MagnetometerPlan, open_unit
from bench.errors import HardwareError
from bench.log.schema import FIXTURE_STATE
from bench.run.advice import Advice, RunPlace, shell_word
from bench.run.answers import enter_only
from bench.run.context import LoggingOperator, RunContext
from bench.run.operator import Prompt
from bench.run.procedure import Step
from drivers.mpu9250 import ImuConfig
from procedures.imu_stream import ImuStream, wait_until_still
from procedures.record.procedure import drain_interval_for
from procedures.soak import SoakCriteria, SoakWording, wait_for_soak
from procedures.thermal.analysis import AXES, analyse
from procedures.thermal.six_positions import SixPositionRound
from procedures.thermal.specs import fit_specs

POSITION = POSITIONS_BY_KEY["+Z up"]  # asked for; any of the six, squarely, is accepted
PHASE = "thermal"


@dataclass(frozen=True)
class SetPoint:
    set_point_c: float | None  # °C; None: a passive warm-up capture (no chamber)
    leg: str  # "up", "down" or "warm-up"

    @property
    def label(self) -> str:
        return "warm-up" if self.set_point_c is None else f"{self.set_point_c:g} °C {self.leg}"


@dataclass
class Settings:
    soak_max_rate_c_per_min: float = 0.05  # the example: stable within 0.05 °C/min over 5 min
    soak_window_s: float = 300.0
    soak_timeout_s: float = 4 * 3600.0  # a chamber's ramp and the die's lag: hours at most
    poll_s: float = 10.0  # the temperature register (and the chamber's air) read while soaking
    air_tolerance_c: float = 1.0  # the chamber's air this close to its set point before the die is judged
    capture_s: float = 20.0  # the IMU streamed at each set point; the mean's noise is below the Allan floor
    warmup_captures: int = 6  # no chamber: captures while the die heats itself
    warmup_interval_s: float = 120.0
    stillness: StillnessThresholds = field(default_factory=StillnessThresholds)
    stillness_window_s: float = 0.5
    still_timeout_s: float = 60.0
    orientation_tolerance_deg: float = 20.0
    six_position_capture_s: float = 5.0  # each of the other five positions with an automated jig
    imu: ImuConfig = field(default_factory=ImuConfig)


class ThermalCharacterisation:
    name = "thermal"
    title = "Thermal characterisation: gyro bias, accelerometer and magnetometer offsets against temperature"

    def __init__(self, setpoints: tuple[SetPoint, ...], chamber, wiring, settings: Settings | None = None,
                 drain_interval_s: float | None = None,
                 resumed=(), resumed_from: str = "", six_position: bool = False):
        self.settings = settings or Settings()
        self.chamber = chamber
        s = self.settings
        self.setpoints = setpoints or tuple(SetPoint(None, "warm-up") for _ in range(s.warmup_captures))
        self.wiring = wiring  # bench.config.wiring.UnitWiring: the IMU and the magnetometer behind it
        self.drain_interval_s = drain_interval_s
        self.imu = self.magnetometer = self.stream = None
        self.position: Position = POSITION
        self.resumed = [dict(p) for p in resumed]  # set points an interrupted run completed (procedures.thermal.resume)
        self.resumed_from = resumed_from
        self.points: list[dict[str, Any]] = list(self.resumed)
        self.started_at: float | None = None
        self.six_position = six_position  # an automated jig sets the six positions at every set point
        self.round = SixPositionRound(self) if six_position else None

    def steps(self) -> list[Step]:
        n = len(self.setpoints)
        steps = [Step("connect", "Identify and configure the MPU-9250 and its magnetometer", self.connect),
                 Step("place", "Mount the unit on the automated jig in the chamber and wait until it is still"
                      if self.six_position else "Set the unit in the chamber in one fixed pose and wait until it is "
                      "still", self.place)]
        for i, point in enumerate(self.setpoints):
            if i < len(self.resumed):
                continue  # done by the run resumed
            steps.append(Step(f"setpoint-{i + 1}", f"Set point {i + 1} of {n}: {point.label}, soak and capture",
                              lambda ctx, i=i: self.take(ctx, i)))
        steps.append(Step("fit", "Fit the bias and offsets against the die temperature", self.fit, fit_specs()))
        return steps

    def connect(self, ctx: RunContext) -> None:
        unit = open_unit(ctx, self.wiring, imu=ImuPlan(self.settings.imu, announce=True, verify=True),
                         magnetometer=MagnetometerPlan(needed_by="the thermal characterisation"))
        self.imu, self.magnetometer = unit.imu, unit.magnetometer
        interval = self.drain_interval_s or drain_interval_for(unit.imu.fifo_frame_bytes,
                                                               unit.imu.config.sample_rate_hz)
        self.stream = ImuStream(unit.imu, ctx.clock, ctx.log, interval)
        self.drain_interval_s = self.stream.drain_interval_s
        ctx.event("configured", f"IMU at {unit.imu.config.sample_rate_hz:g} Hz; chamber {self.chamber.name}; "
                  f"{len(self.setpoints)} set points", show=False, drain_interval_s=self.drain_interval_s,
                  chamber=self.chamber.name)
        if getattr(self.chamber, "operator", False) is None:  # a manual chamber asks through the run's log
            self.chamber.operator = LoggingOperator(ctx)
        self.started_at = ctx.clock.now()
        self._log_plan(ctx)

    def _log_plan(self, ctx: RunContext) -> None:
        """The plan (what --resume and a replay read back) and, on a resumed run, the set points done before."""
        ctx.event("plan", f"{len(self.setpoints)} set points: " + ", ".join(p.label for p in self.setpoints),
                  show=False, setpoints=[{"set_point_c": p.set_point_c, "leg": p.leg} for p in self.setpoints],
                  resumed_from=self.resumed_from or None, **({"six_position": True} if self.six_position else {}))
        if not self.resumed:
            return
        ctx.event("resumed", f"Resuming {self.resumed_from}: {len(self.resumed)} of {len(self.setpoints)} set points "
                  "were completed there.", resumed_from=self.resumed_from, completed=len(self.resumed))
        for p in self.resumed:
            ctx.event("setpoint_done", f"Set point {p['index'] + 1} ({self.setpoints[p['index']].label}) from "
                      f"{self.resumed_from}.", show=False, **p)
        ctx.record.data["resumed_from"] = self.resumed_from
        self._record_progress(ctx)

    def _record_progress(self, ctx: RunContext) -> None:
        ctx.record.data["setpoints"] = list(self.points)
        ctx.record.data["setpoints_done"] = [p.label for p in self.setpoints[:len(self.points)]]

    def _placement_prompt(self) -> Prompt:
        if self.six_position:
            return Prompt("placement", "Mount the unit on the automated jig in the chamber as its drawing shows "
                          "(the jig then turns it to each of the six positions itself) and press Enter.", default="",
                          context={"position": POSITION.key}, answers=enter_only("when the unit is mounted"),
                          reask="Unit mounted on the automated jig")
        return Prompt("placement", f"Set the unit in the chamber with its {POSITION.up_axis} axis up (any of the "
                      "six jig positions will do, squarely), where it stays for the whole run, and press Enter.",
                      default="", context={"position": POSITION.key},
                      answers=enter_only("when the unit is in place"), reask="Unit in the chamber, at rest")

    def place(self, ctx: RunContext) -> None:
        placed = ctx.fixture.place(POSITION, self._placement_prompt(), LoggingOperator(ctx))
        ctx.fixture_state(POSITION.key, 1, placed)
        s = self.settings
        self.stream.start()
        try:
            mean_g = wait_until_still(ctx, self.stream, POSITION.key, s.stillness_window_s, s.stillness,
                                      s.still_timeout_s)
        finally:
            self.stream.stop()
        seen = detect_orientation(mean_g, s.orientation_tolerance_deg)
        if seen.position is None:
            raise HardwareError(f"the unit is {seen.tilt_deg:.0f}° away from the nearest jig position "
                                f"({seen.nearest.key}): set it squarely, on one of its faces, and run again")
        if self.round is not None:
            self.round.check_orientation(seen, POSITION)
        self.position = seen.position
        ctx.event("orientation_ok", f"At rest {seen.position.key} (tilt {seen.tilt_deg:.1f}°).",
                  position=seen.position.key, tilt_deg=seen.tilt_deg)

    def _chamber_state(self, ctx: RunContext, point: SetPoint, index: int) -> None:
        """The chamber's state and the set point on /fixture/state (beside the jig's placement)."""
        ctx.log.write(FIXTURE_STATE, {
            "time": ctx.clock.now(), "fixture": f"chamber:{self.chamber.name}", "requested": point.label,
            "attempt": 1, "placed": None, "body_from_lab_quaternion": ctx.fixture.attitude_quaternion(), "note": "",
            "set_point_c": point.set_point_c, "leg": point.leg, "setpoint_index": index,
            "chamber": self.chamber.state()})

    def take(self, ctx: RunContext, index: int) -> None:
        point = self.setpoints[index]
        if point.set_point_c is not None:
            self.chamber.set_point_c(point.set_point_c)
        if self.round is not None:
            self.round.return_to_first(ctx)
        self._chamber_state(ctx, point, index)
        began = ctx.clock.now()
        if point.set_point_c is None:
            self._wait(ctx, point, began)
        else:
            self._await_air(ctx, point, index, began)
            self._soak(ctx, point, index, began)
        soak_s = ctx.clock.now() - began
        means = self._capture(ctx, point, index)
        first_counts = means.pop("accel_counts")
        six = None if self.round is None else self.round.take(ctx, point, first_counts, means)
        air = self.chamber.air_c()
        self._chamber_state(ctx, point, index)
        record = {"index": index, "set_point_c": point.set_point_c, "leg": point.leg, "air_c": air,
                  "soak_s": soak_s, "position": self.position.key, "expected_g": list(self.position.expected_g),
                  **means, **({"six_position": six} if six is not None else {})}
        self.points.append(record)
        ctx.event("setpoint_done", f"Set point {index + 1} of {len(self.setpoints)} ({point.label}): die "
                  f"{means['die_c']:.2f} °C after {soak_s / 60:.0f} min; gyro bias "
                  f"{', '.join(f'{v:+.3f}' for v in means['gyro_dps'])} °/s.", **record)
        self._record_progress(ctx)

    def _temperature_c(self) -> float:
        return float(self.imu.temperature_c(self.imu.read_counts())[0])

    def _wait(self, ctx: RunContext, point: SetPoint, began: float) -> None:
        """A passive warm-up step: the die heats itself for one interval (the first capture comes at once)."""
        if not self.points:
            return
        while ctx.clock.now() - began < self.settings.warmup_interval_s:
            ctx.clock.sleep(self.settings.poll_s)
            ctx.operator.status(f"Warm-up: die {self._temperature_c():.2f} °C")

    def _await_air(self, ctx: RunContext, point: SetPoint, index: int, began: float) -> None:
        """Wait until the chamber's air is within ``air_tolerance_c`` of the set point, when the chamber knows its
        air: the die alone can pause while it turns (its self-heating rising as the air falls) and look soaked."""
        s = self.settings
        polls = 0
        while True:
            polls += 1
            air = self.chamber.air_c()
            if air is None or abs(air - point.set_point_c) <= s.air_tolerance_c:
                ctx.event("air_reached", f"Chamber air at {point.label}" + ("" if air is None else f": {air:.2f} °C"),
                          show=False, polls=polls, air_c=air)
                return
            if ctx.clock.now() - began >= s.soak_timeout_s:
                raise HardwareError(f"the chamber's air did not reach {point.label} within "
                                    f"{s.soak_timeout_s / 60:g} min (it reads {air:.2f} °C): check the chamber, or "
                                    "give the soak more time")
            ctx.operator.status(f"Set point {index + 1} of {len(self.setpoints)} ({point.label}): chamber air "
                                f"{air:.2f} °C")
            ctx.clock.sleep(s.poll_s)

    def _soak(self, ctx: RunContext, point: SetPoint, index: int, began: float) -> None:
        """Poll the die until it is steady (:mod:`procedures.soak`); past the time-out, end the run."""
        s = self.settings
        criteria = SoakCriteria(s.soak_max_rate_c_per_min, s.soak_window_s, s.soak_timeout_s, s.poll_s)
        wait_for_soak(ctx, self._temperature_c, criteria, began, SoakWording(
            f" at {point.label}", "check that the chamber reaches its set point, or give the soak more time",
            f"Set point {index + 1} of {len(self.setpoints)} ({point.label}): "))

    def _capture(self, ctx: RunContext, point: SetPoint, index: int) -> dict[str, Any]:
        """Stream the IMU for capture_s and read the magnetometer beside it: the means (sensor frame), with the
        raw accelerometer counts' mean (``accel_counts``, for a six-position round) beside them."""
        means, fields = self.stream_means(point.label, self.settings.capture_s, magnetometer=True)
        if not fields:
            raise HardwareError(f"the magnetometer gave no reading during the capture at {point.label}: check "
                                "the unit")
        return {**means, "mag_uT": np.mean(fields, axis=0).tolist(), "mag_samples": len(fields)}

    def stream_means(self, label: str, seconds: float,
                     magnetometer: bool) -> tuple[dict[str, Any], list[np.ndarray]]:
        """Stream the IMU for ``seconds`` (its samples logged at ``label``): the means, and the magnetometer's
        fields beside them when asked for; lost samples end the run, naming ``label``."""
        need = max(1, int(round(seconds * self.imu.config.sample_rate_hz)))
        gyro, accel, counts, temperature, fields, n = np.zeros(3), np.zeros(3), np.zeros(3), 0.0, [], 0
        self.stream.start()
        try:
            while n < need:
                batch = self.stream.read(PHASE, label)
                if batch.link_fault or batch.overflowed:
                    raise HardwareError(f"the IMU's samples were lost during the capture at {label} "
                                        f"({batch.cause or 'link'}): check the link, then run again")
                take = min(len(batch), need - n)
                gyro += batch.gyro_dps[:take].sum(axis=0)
                accel += batch.accel_g[:take].sum(axis=0)
                counts += batch.accel_counts[:take].sum(axis=0)
                temperature += float(batch.temperature_c[:take].sum())
                n += take
                if magnetometer:
                    fields += self._mag_fields(batch)
        finally:
            self.stream.stop()
        return {"samples": n, "die_c": temperature / n, "gyro_dps": (gyro / n).tolist(),
                "accel_g": (accel / n).tolist(), "accel_counts": (counts / n).tolist()}, fields

    def _mag_fields(self, batch) -> list[np.ndarray]:
        mag = self.magnetometer
        if mag.in_fifo:
            readings = [r for _, r in mag.device.readings_in_frames(batch.slave_bytes)]
        else:
            readings = [mag.device.read()]
        return [np.asarray(r.field_uT, dtype=float) for r in readings
                if r is not None and not r.overflow and not r.garbled]

    def fit(self, ctx: RunContext) -> None:
        result = analyse(self.points)
        for name, value in result.values.items():
            ctx.measure(name, value)
        ctx.record.data["fit"] = result.fit
        ctx.record.calibration = {"temperature": result.section}  # the runner carries the given files' beside it
        orders = ", ".join(f"{a} {result.fit['gyro'][a]['order']}" for a in AXES)
        ctx.event("fitted", f"Gyro bias polynomial order by axis: {orders}.", orders=orders)

    def advice(self, result: dict, place: RunPlace) -> Advice | None:
        """Where the coefficients went; an interrupted run is told how to continue."""
        if "temperature" in (result.get("calibration") or {}):
            orders = ", ".join(f"{a} {result['data']['fit']['gyro'][a]['order']}" for a in AXES)
            return Advice(calibration=f"temperature coefficients written to {place.run_dir / 'calibration.json'} "
                                      f"(gyro bias polynomial orders {orders})")
        done = len((result.get("data") or {}).get("setpoints") or [])
        if result.get("outcome") in ("ERROR", "ABORTED") and done:
            log = shell_word(str(place.run_dir / "run.mcap"))
            return Advice(next_command=place.command("thermal", "--resume", log))
        return None

    def cleanup(self, ctx: RunContext) -> None:
        if self.stream is not None:
            self.stream.stop()
