"""Multi-position IMU calibration (``bench run imu-calibration``): still orientations of the technician's
choice, turns between them, no jig (Tedaldi, Pretto & Menegatti, ICRA 2014; the method of imu_tk).

The IMU is streamed through its FIFO at :data:`RATE_HZ` for the whole capture, every sample logged as
``bench record`` logs them (phase :data:`PHASE`): first the unit held still for ``Settings.init_s`` (the
paper's T_init, which sets the detector's threshold), then for each orientation a prompt, a turn and a hold.
Live, a variance detector like the analysis's (:mod:`bench.analysis.static_intervals`) tells motion from
rest, so that each prompt can say how many distinct orientations are still needed
(:func:`bench.analysis.multi_position.still_needed`) and warn when the one just held is too close to an old
one. The fit is done once, on the whole capture (:func:`bench.analysis.imu_calibration.calibrate_imu`,
through :mod:`procedures.imu_calibration.analysis`), which re-analysis repeats from the log.

The FIFO is stopped while the bench waits for the technician's answer (the unit is held still then) and
streams everything else. The turns are integrated sample by sample, so a lost sample (a FIFO overflow, a read
the link spoilt) spoils the capture: the run ends with the sentence naming the cause rather than fit across a
gap.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bench.analysis.multi_position import MIN_SEPARATION_DEG, novelty_deg, still_needed
from bench.analysis.static_intervals import NeverStillError, initial_variance_magnitude
from bench.config.wiring import DEFAULT_IMU_PART, UnitWiring
from bench.devices.assembly import ImuPlan, open_unit
from bench.run.answers import Answers, enter_only
from bench.run.context import LoggingOperator, RunContext
from bench.run.operator import Prompt
from bench.run.procedure import Step
from drivers.mpu9250 import ImuConfig
from fixtures.hands import DEFAULT_TURN_S
from procedures.imu_calibration.analysis import CalibrationRefused, analyse, measurement_specs
from procedures.imu_calibration.descriptor import MIN_ORIENTATIONS
from procedures.imu_calibration.logged_samples import PHASE
from procedures.imu_stream import ImuAccumulator, ImuStream, log_lost_samples, spoilt_error
from procedures.record.procedure import drain_interval_for

RATE_DIVIDER = 4  # 1 kHz / (1 + 4) = 200 Hz: a 144 °/s turn moves 0.7° a sample, well inside RK4's reach
DONE = "done"  # the answer, in the bench's words, that ends the collection once enough orientations are held
DONE_WORDS = ("done", "finish", "finished", "end", "enough")  # what the technician may type for it
DONE_TYPED = "done (or finish, end, enough)"  # the words as a prompt lists them


@dataclass
class Settings:
    imu: ImuConfig = field(default_factory=lambda: ImuConfig(sample_rate_divider=RATE_DIVIDER))
    init_s: float = 10.0  # the first still period (T_init): the detector's threshold is a multiple of its ς
    window_s: float = 1.0  # the detector's window, live and in the analysis
    live_multiple: float = 4.0  # of ς_init: the live detector's threshold (the fit tries 2..10 itself)
    min_still_s: float = 2.0  # live: a still run this long is one held orientation
    motion_timeout_s: float = 30.0  # no turn this long after a prompt: the technician has stopped
    still_timeout_s: float = 30.0  # moving this long after a turn began: the unit never stands still
    turn_s: float = DEFAULT_TURN_S  # the emulated hands' turn


class ImuCalibration:
    name = "imu-calibration"
    title = "Multi-position IMU calibration: accelerometer and gyro from still orientations, no jig"

    def __init__(self, orientations: int, hold_s: float, hands: Any, imu_address: int = 0x68,
                 imu_part: str = DEFAULT_IMU_PART, settings: Settings | None = None,
                 drain_interval_s: float | None = None):
        self.orientations, self.hold_s = orientations, hold_s
        self.hands = hands
        self.imu_address, self.imu_part = imu_address, imu_part
        self.settings = settings or Settings()
        self.drain_interval_s = drain_interval_s  # None: chosen at connect, logged with the "configured" event
        self.stream: ImuStream | None = None
        self.capture = ImuAccumulator(1 << 15)
        self.directions: list[np.ndarray] = []  # mean raw accel of each still orientation held so far
        self.sigma_init = 0.0

    def steps(self) -> list[Step]:
        return [Step("connect", "Identify and configure the MPU-9250", self.connect),
                Step("hold", f"Hold the unit still for {self.settings.init_s:g} s", self.hold),
                Step("orientations", f"Hold the unit still in {self.orientations} orientations, turning it "
                     "between them", self.turn_and_hold),
                Step("fit", "Fit the accelerometer and the gyro", self.fit, measurement_specs())]

    def connect(self, ctx: RunContext) -> None:
        unit = open_unit(ctx, UnitWiring(self.imu_address, imu_part=self.imu_part),
                         imu=ImuPlan(self.settings.imu, announce=True, verify=True))
        rate = unit.imu.config.sample_rate_hz
        interval = self.drain_interval_s or drain_interval_for(unit.imu.fifo_frame_bytes, rate)
        self.stream = ImuStream(unit.imu, ctx.clock, ctx.log, interval)
        self.drain_interval_s = self.stream.drain_interval_s
        ctx.event("configured", f"IMU at {rate:g} Hz, streamed through its FIFO for the whole capture",
                  show=False, drain_interval_s=self.drain_interval_s)  # a replay drains at the same times

    @property
    def rate_hz(self) -> float:
        return self.stream.imu.config.sample_rate_hz

    def _read(self, ctx: RunContext) -> None:
        """One drain into the capture; a lost sample ends the run (the turns cannot be integrated over it)."""
        batch = self.stream.read(PHASE)
        if batch.link_fault or batch.overflowed:
            log_lost_samples(ctx, self.stream, batch, "the capture cannot go on")
            causes = {"link": int(batch.link_fault), "overflow": int(not batch.link_fault), "motion": 0}
            raise spoilt_error(self.stream, causes, "samples of the capture were lost and the turns cannot be "
                               "integrated across the gap", "")
        self.capture.append(batch)

    def hold(self, ctx: RunContext) -> None:
        s = self.settings
        ctx.ask(Prompt("hold", f"Hold the unit still in any orientation, press Enter and keep it still for "
                       f"{s.init_s:g} s.", default="", answers=enter_only("when the unit is held still"),
                       reask="Unit held still"))
        self.stream.start()  # after the answer: the FIFO would overflow while a technician reads the prompt
        need = int(round(s.init_s * self.rate_hz))
        while len(self.capture) < need:
            self._read(ctx)
            ctx.operator.status(f"Holding still: {len(self.capture) / self.rate_hz:.0f} of {s.init_s:g} s")
        accel_g = self.capture.view().accel_g
        try:
            self.sigma_init = initial_variance_magnitude(accel_g, self.rate_hz, s.init_s)
        except NeverStillError as exc:
            raise CalibrationRefused(str(exc)) from exc
        self.directions.append(self.capture.view(0, need).accel_counts.mean(axis=0))
        ctx.event("initial_hold", f"Held still for {s.init_s:g} s: the detector's threshold is "
                  f"{s.live_multiple:g} × ς_init = {s.live_multiple * self.sigma_init:.3g} g².", show=False,
                  sigma_init_g2=self.sigma_init, samples=need,
                  first_sample_time=float(self.capture.view().times[0]))

    def _while_held(self, ask: Callable[[], Any]) -> Any:
        """Ask the technician with the FIFO stopped: a prompt may wait minutes and the FIFO holds 180 ms at
        200 Hz (36 frames of 14 bytes). The unit is held still in its last orientation while the bench waits
        and is turned only after the answer, so the samples on either side of the wait belong to one still
        interval and every turn is streamed whole."""
        self.stream.stop()
        try:
            return ask()
        finally:
            self.stream.start()

    def _moving(self) -> bool:
        """The live detector: the accelerometer's variance magnitude over the latest window above threshold."""
        window = max(int(round(self.settings.window_s * self.rate_hz)), 3)
        recent = self.capture.view(max(len(self.capture) - window, 0)).accel_g
        variance = np.linalg.norm(np.var(recent, axis=0))
        return bool(variance > self.settings.live_multiple * self.sigma_init)

    def _wait_for_motion(self, ctx: RunContext) -> bool:
        deadline = ctx.clock.now() + self.settings.motion_timeout_s
        while ctx.clock.now() < deadline:
            self._read(ctx)
            if self._moving():
                return True
        return False

    def _wait_for_rest(self, ctx: RunContext, number: int) -> tuple[int, int]:
        """(start, stop) sample indices of the first still run of ``min_still_s`` once the turn began."""
        s = self.settings
        deadline = ctx.clock.now() + s.still_timeout_s
        need = int(round(s.min_still_s * self.rate_hz))
        still_from = None
        while ctx.clock.now() < deadline:
            self._read(ctx)
            if self._moving():
                still_from = None
                continue
            still_from = len(self.capture) if still_from is None else still_from
            if len(self.capture) - still_from >= need:
                return still_from, len(self.capture)
        raise CalibrationRefused(f"The unit never stood still for {s.min_still_s:g} s within "
                                 f"{s.still_timeout_s:g} s of turning it to orientation {number}: hold it still "
                                 "in each orientation until the bench says it is held.")

    def turn_and_hold(self, ctx: RunContext) -> None:
        ctx.record.data["orientations_done"] = []
        for number in range(1, self.orientations + 1):
            try:
                held = self._one_orientation(ctx, number)
            except CollectionEnded:
                ctx.event("collection_ended", f"The technician ended the collection after {number - 1} of "
                          f"{self.orientations} orientations.", orientations=number - 1)
                return
            if not held:
                ctx.event("turns_stopped", f"The unit was not turned within {self.settings.motion_timeout_s:g} s "
                          f"of asking for orientation {number}: the capture ends with {number - 1}.",
                          level="warning", orientations=number - 1)
                return

    def _one_orientation(self, ctx: RunContext, number: int) -> bool:
        """Ask for orientation ``number``, let the hands turn the unit there, and wait until it is held; False
        when it is never turned. A "done" answer (taken only once enough distinct orientations are held)
        raises CollectionEnded before the hands move."""
        needed = still_needed(np.array(self.directions), MIN_ORIENTATIONS)
        still = (f"{needed} more distinct orientation{'s' if needed > 1 else ''} needed" if needed else
                 f"enough distinct orientations held: type {DONE_TYPED} to end the collection here")
        prompt = Prompt("orientation", f"Orientation {number} of {self.orientations} ({still}): press Enter, "
                        f"turn the unit smoothly to an orientation unlike the ones before (another face or corner "
                        f"up) and hold it still for {self.hold_s:g} s.", default="",
                        context={"orientation": number, "still_needed": needed},
                        answers=orientation_answers(needed), reask=f"Orientation {number}")
        self._while_held(lambda: self.hands.new_orientation(self.hold_s, DoneEndsCollection(ctx), prompt,
                                                            self.settings.turn_s))
        if not self._wait_for_motion(ctx):
            return False
        start, stop = self._wait_for_rest(ctx, number)
        mean = self.capture.view(start, stop).accel_counts.mean(axis=0)
        novelty = novelty_deg(mean, np.array(self.directions))
        self.directions.append(mean)
        if novelty < MIN_SEPARATION_DEG:
            ctx.event("orientation_too_close", f"Orientation {number} is {novelty:.0f}° from one held before "
                      f"(less than {MIN_SEPARATION_DEG:g}°): it counts as the same; turn the unit further next "
                      "time.", level="warning", orientation=number, novelty_deg=novelty)
        left = still_needed(np.array(self.directions), MIN_ORIENTATIONS)
        ctx.event("orientation_held", f"Orientation {number} held ({novelty:.0f}° from the nearest before; "
                  f"{left} more distinct needed).", show=False, orientation=number, novelty_deg=novelty,
                  still_needed=left)
        ctx.record.data["orientations_done"].append(str(number))
        ctx.operator.status(f"Orientation {number} of {self.orientations} held; {left} more distinct needed")
        return True

    def fit(self, ctx: RunContext) -> None:
        capture = self.capture.view()
        config = self.stream.imu.config
        temperature_c = float(np.mean(capture.temperature_c))
        ctx.event("capture_done", f"Captured {len(capture)} samples ({len(capture) / self.rate_hz:.0f} s) at "
                  f"{temperature_c:.1f} °C.", samples=len(capture), first_sample_time=float(capture.times[0]),
                  init_s=self.settings.init_s, temperature_c=temperature_c)
        ctx.record.data["capture"] = {"samples": len(capture), "sample_rate_hz": self.rate_hz,
                                      "init_s": self.settings.init_s, "temperature_c": temperature_c,
                                      "gyro_range_dps": config.gyro_range_dps, "accel_range_g": config.accel_range_g}
        ctx.operator.status(f"Fitting {len(self.directions)} orientations…")
        result = analyse(capture.accel_counts, capture.gyro_counts, self.rate_hz, self.settings.init_s,
                         config.accel_range_g, config.gyro_range_dps)
        for name, value in result.values.items():
            ctx.measure(name, value)
        ctx.record.data.update(result.data())
        ctx.record.calibration = result.calibration_sections(config.accel_range_g, config.gyro_range_dps,
                                                             temperature_c)

    def cleanup(self, ctx: RunContext) -> None:
        if self.stream is not None:
            self.stream.stop()


class CollectionEnded(Exception):
    """The technician answered "done" to an orientation's prompt: the collection ends with what is held."""


class DoneEndsCollection(LoggingOperator):
    """The operator the hands ask through (prompts logged as any other): a "done" answer ends the collection
    before the hands turn the unit, emulated or real."""

    def ask(self, prompt: Prompt) -> str:
        answer = super().ask(prompt)
        if answer == DONE:
            raise CollectionEnded()
        return answer


def orientation_answers(needed: int) -> Answers:
    """An orientation prompt's grammar: Enter (turn the unit), or "done" once no more distinct orientations
    are needed; before that "done" is refused with a sentence saying how many more are."""
    words = set(DONE_WORDS)

    def read(text: str) -> str | None:
        return DONE if " ".join(text.lower().split()) in words else None

    def not_yet(text: str) -> str | None:
        if not needed or read(text) is None:
            return None
        more = "1 more distinct orientation is" if needed == 1 else f"{needed} more distinct orientations are"
        return (f"The collection cannot end yet: {more} needed for the {MIN_ORIENTATIONS} the fit must have; "
                "press Enter and turn the unit to a new one, or abort to stop the run.")

    can_type = ("nothing and press Enter when ready to turn the unit" + (f", {DONE_TYPED} to end the collection" if not
                needed else "") + ", or abort to stop the run")
    return Answers(read, can_type, not_yet)
