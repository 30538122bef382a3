"""The magnetometer calibration: the unit turned by hand through as many orientations as can be, the AK8963 and
the accelerometer sampled at 100 Hz, a live coverage map, then the fit (issue 15, procedure 1).

1. The MPU-9250 at 100 Hz (±2 g, DLPF 3) and the AK8963 measuring continuously at 100 Hz, polled through the
   bypass or read from the FIFO's frames through the I2C master, as the unit's wiring says.
2. The technician holds the unit still for the first seconds (the still-interval detector's reference), then
   turns it slowly through every orientation they can, stopping now and then for a second or two (the still
   moments that align the magnetometer to the accelerometer). On the emulator the hands do that
   (:mod:`procedures.mag_calibration.motion`). A sample that overflowed (HOFL) is logged, flagged, and left out.
3. The capture ends when the coverage reaches ``--coverage`` with enough still moments, or at ``--timeout``;
   then the fit (analysis.py). A capture too thin for the soft iron is refused with one sentence.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bench.analysis.ellipsoid_fit import EllipsoidFitError
from bench.analysis.mag_alignment import AlignmentError
from bench.analysis.sphere_coverage import ThinCoverageError, coverage
from bench.analysis.static_intervals import NeverStillError
from bench.config.wiring import UnitWiring
from bench.devices.assembly import ImuPlan, MagnetometerPlan, open_unit
from bench.errors import BenchError
from bench.run.context import RunContext
from bench.run.procedure import Step
from drivers.mpu9250 import ImuConfig
from procedures.field_samples import take_sample
from procedures.imu_stream import DRAIN_INTERVAL_S, ImuStream, log_lost_samples
from procedures.mag_calibration.analysis import (
    INIT_S,
    MIN_MOMENTS,
    TooFewMomentsError,
    accel_from_moments,
    analyse,
    coverage_of,
    measurement_values,
    still_moments,
)
from procedures.mag_calibration.capture import Capture
from procedures.mag_calibration.coverage_map import coverage_grid
from procedures.mag_calibration.logged_samples import accel_correction
from procedures.mag_calibration.measurements import measurement_specs
from procedures.mag_calibration.motion import start_motion

CAPTURE_CONFIG = ImuConfig(accel_range_g=2, gyro_range_dps=250, dlpf_cfg=3, accel_dlpf_cfg=3,
                           sample_rate_divider=9)  # 1 kHz / (1 + 9) = 100 Hz
PHASE = "capture"
MAG_PERIOD_S = 0.01  # the AK8963's continuous mode 2: a sample every 10 ms
MAG_EARLY_S = MAG_RETRY_S = 0.001
STATUS_INTERVAL_S = 1.0  # the coverage is recomputed (a sphere fit of every sample so far) this often
FIT_ERRORS = (TooFewMomentsError, ThinCoverageError, EllipsoidFitError, AlignmentError, NeverStillError)


class MagCalibration:
    name = "mag-calibration"
    title = "Magnetometer calibration: hard iron, soft iron and alignment to the accelerometer"

    def __init__(self, wiring: UnitWiring, hands: Any, timeout_s: float, coverage_goal: float, cells: int,
                 survey_field_uT: float | None,
                 accel_section: dict[str, Any] | None = None, drain_interval_s: float = DRAIN_INTERVAL_S,
                 stopped_at_tick: int | None = None, own_accel: bool = True):
        self.wiring, self.hands = wiring, hands
        self.timeout_s, self.coverage_goal, self.cells = timeout_s, coverage_goal, cells
        self.survey_field_uT = survey_field_uT
        self.accel_section = accel_section  # {"matrix", "offset"}: the still moments' "up" is the calibrated one
        self.own_accel = own_accel  # without a section, fit one on the capture's still moments (False: logs before)
        self.accel_from_moments: dict[str, Any] | None = None
        self.drain_interval_s = drain_interval_s
        self.stopped_at_tick = stopped_at_tick  # a replay: the status tick at which the technician pressed Enter
        self._ticks = 0
        self.imu: Any = None
        self.mag: Any = None
        self.mag_in_fifo = False
        self.stream: ImuStream | None = None
        self._fields: list[np.ndarray] = []
        self._field_times: list[float] = []
        self._accel: list[np.ndarray] = []
        self._accel_times: list[np.ndarray] = []
        self.overflowed = 0
        self._temperature_c = [0.0, 0]  # sum of the IMU's die temperatures (°C) and their count

    def steps(self) -> list[Step]:
        return [Step("connect", "Identify the MPU-9250 and the AK8963 and set both measuring at 100 Hz",
                     self.connect),
                Step("capture", "Turn the unit through as many orientations as possible", self.capture),
                Step("fit", "Ellipsoid fit, soft iron and alignment to the accelerometer", self.fit,
                     measurement_specs(self.survey_field_uT is not None))]

    def connect(self, ctx: RunContext) -> None:
        unit = open_unit(ctx, self.wiring, imu=ImuPlan(CAPTURE_CONFIG, announce=True, verify=True),
                         magnetometer=MagnetometerPlan(needed_by="the magnetometer calibration"))
        self.imu = unit.imu
        self.mag = unit.magnetometer.device
        self.mag_in_fifo = unit.magnetometer.in_fifo
        self.stream = ImuStream(unit.imu, ctx.clock, ctx.log, self.drain_interval_s)
        c = unit.imu.config
        ctx.record.data["capture"] = {"sample_rate_hz": c.sample_rate_hz, "accel_range_g": c.accel_range_g,
                                      "magnetometer_path": unit.magnetometer.path, "cells": self.cells,
                                      "coverage_goal": self.coverage_goal, "timeout_s": self.timeout_s}

    def capture(self, ctx: RunContext) -> None:
        start_motion(self.hands, ctx.operator, self.timeout_s, INIT_S)
        self.stream.start()
        try:
            self._sample(ctx)
        finally:
            self.stream.stop()
        if self.accel_section is None and self.own_accel:
            self.accel_from_moments = accel_from_moments(self._capture_so_far())
        summary = ctx.record.data["capture"]
        summary.update({"field_samples": len(self._fields), "overflowed_samples": self.overflowed,
                        "accel_samples": int(sum(len(t) for t in self._accel_times))})
        ctx.event("capture_done", f"Captured {len(self._fields)} field samples ({self.overflowed} overflowed, "
                  "left out).", show=True, field_samples=len(self._fields), overflowed=self.overflowed,
                  accel_lsb_per_g=self.imu.config.accel_lsb_per_g, rate_hz=self.imu.config.sample_rate_hz,
                  cells=self.cells, survey_field_uT=self.survey_field_uT,
                  emulated_hands=bool(getattr(self.hands, "emulated", False)), accel_calibration=self.accel_section,
                  accel_from_moments=self.accel_from_moments)

    def _sample(self, ctx: RunContext) -> None:
        """Drain the FIFO and poll the magnetometer, each when it is due, until the goal or the time-out."""
        start = ctx.clock.now()
        next_drain, next_mag, next_status = start + self.drain_interval_s, start + MAG_PERIOD_S, start + 1.0
        polled = not self.mag_in_fifo
        while ctx.clock.now() - start < self.timeout_s:
            due = min(next_drain, next_status, next_mag if polled else next_drain)
            ctx.clock.sleep(max(due - ctx.clock.now(), 0.0))
            now = ctx.clock.now()
            if polled and now >= next_mag:
                reading = self.mag.read()
                if reading is not None:
                    self._field(ctx, reading, now, "poll")
                next_mag = now + (MAG_PERIOD_S - MAG_EARLY_S if reading is not None else MAG_RETRY_S)
            if now >= next_drain:
                next_drain += self.drain_interval_s
                self._drain(ctx)
            if ctx.clock.now() >= next_status:
                next_status += STATUS_INTERVAL_S
                if self._status(ctx, ctx.clock.now() - start):
                    return

    def _drain(self, ctx: RunContext) -> None:
        batch = self.stream.read_now(PHASE)
        if batch.link_fault or batch.overflowed:
            log_lost_samples(ctx, self.stream, batch, "the capture goes on without them")
            return
        self._accel.append(batch.accel_counts)
        self._accel_times.append(batch.times)
        self._temperature_c[0] += float(batch.temperature_c.sum())
        self._temperature_c[1] += len(batch)
        if self.mag_in_fifo and batch.slave_bytes is not None:
            for i, reading in self.mag.readings_in_frames(batch.slave_bytes):
                self._field(ctx, reading, float(batch.times[i]), "fifo")

    def _field(self, ctx: RunContext, reading, sample_time: float, source: str) -> None:
        field = take_sample(ctx, reading, sample_time, source)
        if field is not None:
            self._fields.append(np.array(field.tolist(), dtype=float))  # the logged numbers, to the bit
            self._field_times.append(sample_time)
        elif reading.overflow:
            self.overflowed += 1

    def _capture_so_far(self) -> Capture:
        accel = np.concatenate(self._accel) if self._accel else np.zeros((0, 3), dtype=np.int64)
        times = np.concatenate(self._accel_times) if self._accel_times else np.zeros(0)
        return Capture(np.array(self._field_times), np.array(self._fields).reshape(-1, 3), times, accel,
                       self.imu.config.accel_lsb_per_g, self.imu.config.sample_rate_hz,
                       *accel_correction(self.accel_section or self.accel_from_moments))

    def _stop_pressed(self, ctx: RunContext, elapsed_s: float) -> bool:
        """The technician pressed Enter (logged with the tick, so that a replay stops at the same one)."""
        self._ticks += 1
        if self.stopped_at_tick is not None:
            pressed = self._ticks == self.stopped_at_tick
        else:
            look = getattr(ctx.operator, "enter_pressed", None)  # only a technician at a terminal has Enter
            pressed = bool(look is not None and look())
        if pressed:
            ctx.event("stopped_by_technician", f"The capture was ended by the technician after {elapsed_s:.0f} s.",
                      tick=self._ticks, elapsed_s=elapsed_s)
        return pressed

    def _status(self, ctx: RunContext, elapsed_s: float) -> bool:
        """Show the live coverage map (a grid at a terminal, its line elsewhere); True once the coverage goal
        and enough still moments are reached, or when the technician pressed Enter."""
        if self._stop_pressed(ctx, elapsed_s):
            return True
        try:
            cov = coverage_of(np.array(self._fields).reshape(-1, 3), self.cells)
        except ThinCoverageError:  # too few samples yet for a sphere fit: nothing visited
            cov = coverage(np.zeros((0, 3)), np.zeros(3), self.cells)
        try:
            moments = len(still_moments(self._capture_so_far())[0])
        except NeverStillError:
            moments = 0
        ctx.operator.status_grid(coverage_grid(cov, moments, MIN_MOMENTS, self.coverage_goal, elapsed_s,
                                               self.timeout_s))
        return cov.fraction >= self.coverage_goal and moments >= MIN_MOMENTS

    def fit(self, ctx: RunContext) -> None:
        try:
            result, moments = analyse(self._capture_so_far(), self.survey_field_uT, self.cells)
        except FIT_ERRORS as exc:
            raise BenchError(f"the magnetometer cannot be calibrated from this capture: {exc}") from None
        for name, value in measurement_values(result).items():
            ctx.measure(name, value)
        ctx.record.data["fit"] = fit_data(result, moments)
        ctx.record.calibration = {"magnetometer": {  # the given files' sections are carried by the framework
            **result.section(), "temperature_c": self._temperature_c[0] / max(self._temperature_c[1], 1)}}


def fit_data(result, moments: int) -> dict[str, Any]:
    """What the report shows: the correction, the coverage counts, the baseline and the still moments."""
    return {"matrix": result.matrix.tolist(), "hard_iron_uT": result.hard_iron_uT.tolist(),
            "cell_counts": [int(c) for c in result.coverage.counts], "cells": result.coverage.cells,
            "sphere_hard_iron_uT": result.sphere.hard_iron_uT.tolist(), "still_moments": moments,
            "semi_axes_uT": result.ellipsoid.semi_axes_uT.tolist()}
