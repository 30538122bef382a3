"""Noise characterisation (``bench run noise``): the unit at rest, one long capture, its Allan deviation.

The unit is set on the jig (any of the six positions, squarely), the bench waits until it is still and
(unless ``--no-soak``) until its die temperature has settled (:mod:`procedures.soak`: a self-heating die's
warm-up drift through the tempcos reads as bias instability and random walk), then streams the IMU through its
FIFO for ``--duration`` seconds, every sample logged as ``bench record`` logs them (phase "noise"). The
capture is judged block by block with the stillness test the other procedures use: a block that moved, a FIFO
overflow or a read the link spoilt restarts the capture (the Allan deviation needs one unbroken stretch of
rest), at most ``Settings.max_restarts`` times, after which the run ends with one sentence naming the cause.
The accepted capture's overlapping Allan deviation gives, per axis, the angle (velocity) random walk N at
τ = 1 s, the bias instability B from the floor of the three lines fitted together
(:mod:`bench.analysis.noise_fit`) and the rate random walk K at τ = 3 s (IEEE Std 952), each with its 1σ; N
is judged against the datasheet, B and K are reported. The "noise" section of calibration.json carries them
to the filters that need them (the seed's setting problem).

Memory does not grow with the capture: each block judged still goes into the capture's streaming Allan
deviation (:class:`procedures.noise.analysis.CaptureAllan`, about 10 MB whatever the duration) and is
dropped; the log keeps every sample (it is the record). The stillness blocks are judged on a sliding
accumulator.
"""

from __future__ import annotations

import gc
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bench.analysis.six_position import POSITIONS_BY_KEY, Position
from bench.analysis.stillness import StillnessThresholds, check_stillness, detect_orientation
from bench.config.wiring import DEFAULT_IMU_PART, UnitWiring
from bench.devices.assembly import ImuPlan, open_unit
from bench.devices.capabilities import Imu
from bench.errors import HardwareError
from bench.run.advice import Advice, RunPlace, shell_word
from bench.run.answers import enter_only
from bench.run.context import LoggingOperator, RunContext
from bench.run.operator import Prompt
from bench.run.procedure import Step
from bench.run.records import MeasurementSpec
from drivers.mpu9250 import ImuConfig
from procedures.imu_stream import ImuAccumulator, ImuStream, log_lost_samples, spoilt_error, wait_until_still
from procedures.noise.analysis import CaptureAllan, ImuSettings
from procedures.noise.logged_samples import PHASE
from procedures.noise.report_data import capture_summary, noise_data
from procedures.record.procedure import drain_interval_for
from procedures.soak import SoakCriteria, SoakWording, wait_for_soak

POSITION = POSITIONS_BY_KEY["+Z up"]  # asked for; any of the six, squarely, is accepted
AXES = "xyz"


@dataclass
class Settings:
    block_s: float = 10.0  # the stillness test's block: long enough that a knock shows, short enough to restart soon
    stillness: StillnessThresholds = field(default_factory=StillnessThresholds)
    stillness_window_s: float = 0.5  # before the capture: one still window, as the other procedures wait
    still_timeout_s: float = 60.0
    orientation_tolerance_deg: float = 20.0
    max_restarts: int = 3  # captures restarted (motion, an overflow, the link) before the run ends
    imu: ImuConfig = field(default_factory=ImuConfig)  # 1 kHz, DLPF 41 Hz: N is read at τ = 1 s, far below it


def measurement_specs() -> tuple[MeasurementSpec, ...]:
    specs = []
    for a in AXES:
        specs += [MeasurementSpec(f"gyro.angle_random_walk.{a}", "dps/rtHz",
                                  f"gyro {a.upper()}: angle random walk N, (°/s)/√Hz, from the Allan deviation at "
                                  "τ = 1 s", resolution=1e-5),
                  MeasurementSpec(f"gyro.bias_instability.{a}", "dps",
                                  f"gyro {a.upper()}: bias instability B, the fitted Allan floor / 0.664",
                                  resolution=1e-6),
                  MeasurementSpec(f"gyro.rate_random_walk.{a}", "dps/rts",
                                  f"gyro {a.upper()}: rate random walk K, (°/s)/√s, at τ = 3 s on the +½ slope "
                                  "(an upper bound when the capture is too short to show the slope)",
                                  resolution=1e-7),
                  MeasurementSpec(f"accel.velocity_random_walk.{a}", "ug/rtHz",
                                  f"accelerometer {a.upper()}: velocity random walk, µg/√Hz, from the Allan "
                                  "deviation at τ = 1 s", resolution=0.1),
                  MeasurementSpec(f"accel.bias_instability.{a}", "ug",
                                  f"accelerometer {a.upper()}: bias instability, the fitted Allan floor / 0.664, µg",
                                  resolution=0.01)]
    return tuple(specs)


class NoiseCharacterisation:
    name = "noise"
    title = "Noise characterisation: Allan deviation of the gyro and accelerometer at rest"

    def __init__(self, duration_s: float, imu_address: int = 0x68, imu_part: str = DEFAULT_IMU_PART,
                 settings: Settings | None = None,
                 drain_interval_s: float | None = None, calibration_files: tuple[Path, ...] = (),
                 soak: SoakCriteria | None = SoakCriteria()):
        self.duration_s = duration_s
        self.imu_address, self.imu_part = imu_address, imu_part
        self.settings = settings or Settings()
        self.calibration_files = calibration_files
        self.drain_interval_s = drain_interval_s  # None: chosen at connect, logged with the "configured" event
        self.imu: Imu | None = None
        self.stream: ImuStream | None = None
        self.position: Position = POSITION
        self.restarts = 0
        self.soak = soak  # None: captured once still (--no-soak)

    def steps(self) -> list[Step]:
        soak = [Step("soak", "Wait until the die temperature has settled", self.wait_for_soak)] if self.soak else []
        return [Step("connect", "Identify and configure the MPU-9250", self.connect),
                Step("place", "Set the unit on the jig and wait until it is still", self.place),
                *soak,
                Step("capture", f"Capture {self.duration_s:g} s at rest and fit the noise terms", self.capture,
                     measurement_specs())]

    def connect(self, ctx: RunContext) -> None:
        unit = open_unit(ctx, UnitWiring(self.imu_address, imu_part=self.imu_part),
                         imu=ImuPlan(self.settings.imu, announce=True, verify=True))
        self.imu = unit.imu
        interval = self.drain_interval_s or drain_interval_for(unit.imu.fifo_frame_bytes,
                                                               unit.imu.config.sample_rate_hz)
        self.stream = ImuStream(unit.imu, ctx.clock, ctx.log, interval)
        self.drain_interval_s = self.stream.drain_interval_s
        ctx.event("configured", f"IMU at {unit.imu.config.sample_rate_hz:g} Hz for a {self.duration_s:g} s capture",
                  show=False, drain_interval_s=self.drain_interval_s)  # a replay drains at the same times
        gc.collect()  # a full collection can stall a drain past the FIFO's margin: freeze what exists (cleanup)
        gc.freeze()
        self.stream.start()

    def place(self, ctx: RunContext) -> None:
        prompt = Prompt("placement", f"Set the unit on the jig with its {POSITION.up_axis} axis up (any of the six "
                        "positions will do, squarely), where nothing will touch or shake it for the next "
                        f"{self.duration_s:g} s, and press Enter.", default="",
                        context={"position": POSITION.key}, answers=enter_only("when the unit is in place"),
                        reask="Unit on the jig, at rest")
        placed = ctx.fixture.place(POSITION, prompt, LoggingOperator(ctx))
        ctx.fixture_state(POSITION.key, 1, placed)
        mean_g = self._settle(ctx)
        seen = detect_orientation(mean_g, self.settings.orientation_tolerance_deg)
        if seen.position is None:
            raise HardwareError(f"the unit is {seen.tilt_deg:.0f}° away from the nearest jig position "
                                f"({seen.nearest.key}): set it squarely on the jig, on one of its faces, and run "
                                "again")
        self.position = seen.position
        ctx.event("orientation_ok", f"At rest {seen.position.key} (tilt {seen.tilt_deg:.1f}°).",
                  position=seen.position.key, tilt_deg=seen.tilt_deg)

    def wait_for_soak(self, ctx: RunContext) -> None:
        """Poll the die with the FIFO stopped until it has settled, then wait for rest again on a fresh FIFO."""
        began = ctx.clock.now()
        self.stream.stop()
        soaked = wait_for_soak(ctx, lambda: float(self.imu.temperature_c(self.imu.read_counts())[0]), self.soak,
                               began, SoakWording("", "let the unit warm up in still air away from draughts, give "
                                                  "--soak-timeout more time, or use --no-soak for a unit known to "
                                                  "have settled", "Before the capture: "))
        ctx.record.data["soak"] = {"soak_s": soaked.soak_s, "die_c": soaked.die_c,
                                   "rate_c_per_min": soaked.rate_c_per_min,
                                   "max_rate_c_per_min": self.soak.max_rate_c_per_min,
                                   "window_s": self.soak.window_s}
        self.stream.start()
        self._settle(ctx)

    def _settle(self, ctx: RunContext) -> np.ndarray:
        s = self.settings
        return wait_until_still(ctx, self.stream, self.position.key, s.stillness_window_s, s.stillness,
                                s.still_timeout_s)

    def capture(self, ctx: RunContext) -> None:
        s = self.settings
        causes = {"motion": 0, "overflow": 0, "link": 0}
        attempt = 1
        while True:
            kept, cause = self._capture_once(ctx, attempt)
            if kept is not None:
                break
            causes[cause] += 1
            if attempt > s.max_restarts:
                raise spoilt_error(self.stream, causes, f"no capture of {self.duration_s:g} s at rest was made",
                                   f"the unit moved during every one of {attempt} captures ({s.max_restarts} "
                                   "restarts): make sure nothing touches or shakes the jig for the whole "
                                   "capture, then run again")
            self.restarts = attempt
            ctx.event("capture_restarted", f"Capture {attempt} spoilt ({cause}); waiting for rest and starting "
                      f"again ({attempt} of {s.max_restarts} restarts).", level="warning", reason=cause,
                      attempt=attempt)
            self._settle(ctx)
            attempt += 1
        self._analyse(ctx, *kept, attempt)

    def _capture_once(self, ctx: RunContext, attempt: int):
        """One capture: ((its Allan deviation so far, samples, first sample time, mean °C), "") or (None, why):
        "motion", "overflow" or "link". Blocks are judged as they complete and fed to the deviation."""
        s = self.settings
        rate = self.imu.config.sample_rate_hz
        need = max(1, int(round(self.duration_s * rate)))
        block = max(2 * s.stillness.segments, int(round(s.block_s * rate)))
        window = ImuAccumulator(block + 256)
        allan = CaptureAllan(need, _imu_settings(self.imu.config))
        kept, temperature_sum, first_time, die_c = 0, 0.0, None, []  # die_c: each block's mean (°C)
        ctx.event("capture_started", f"Capture {attempt}: {self.duration_s:g} s at {self.position.key}…",
                  position=self.position.key, attempt=attempt)
        ctx.fixture.capture_started(self.position)
        while kept < need:
            batch = self.stream.read(PHASE, self.position.key)
            lost = "link" if batch.link_fault else "overflow" if batch.overflowed else ""
            if lost:
                log_lost_samples(ctx, self.stream, batch, "the capture restarts")
                return None, lost
            if first_time is None and len(batch):
                first_time = float(batch.times[0])
            window.append(batch)
            while kept < need and (len(window) >= block or kept + len(window) >= need):
                n = min(block, need - kept)
                part = window.view(0, n)
                check = check_stillness(part.accel_g, part.gyro_dps, s.stillness)
                if n >= 2 * s.stillness.segments and not check.still:
                    ctx.event("capture_discarded", f"The unit moved {kept / rate:.0f} s into capture {attempt} "
                              f"(accel drift {check.accel_drift_mg:.1f} mg, spread {check.accel_std_mg:.1f} mg; "
                              f"gyro drift {check.gyro_drift_dps:.2f} °/s, spread {check.gyro_std_dps:.2f} °/s).",
                              level="warning", reason="motion", **check.__dict__)
                    return None, "motion"
                allan.add(part.gyro_counts, part.accel_counts)
                temperature_sum += float(part.temperature_c.sum())
                die_c.append(float(part.temperature_c.mean()))
                kept += n
                window.drop_front(n)
                ctx.operator.status(f"Capture {attempt}: {kept / rate:.0f} of {self.duration_s:g} s at rest "
                                    f"({self.restarts} of {s.max_restarts} restarts)")
        return (allan, kept, first_time, temperature_sum / kept, (die_c[0], die_c[-1])), ""

    def _analyse(self, ctx: RunContext, allan: CaptureAllan, samples: int, first_time: float,
                 temperature_c: float, die_ends_c: tuple[float, float], attempt: int) -> None:
        config = self.imu.config
        ctx.event("capture_done", f"Captured {samples} samples ({samples / config.sample_rate_hz:g} s) at "
                  f"{self.position.key}, {temperature_c:.1f} °C.", position=self.position.key, samples=samples,
                  first_sample_time=first_time, attempt=attempt, temperature_c=temperature_c,
                  die_start_c=die_ends_c[0], die_end_c=die_ends_c[1])
        ctx.operator.status(f"Allan deviation of {samples} samples…")
        result = allan.analyse()
        for name, value in result.values.items():
            ctx.measure(name, value)
        bounded = [a for a, t in zip(AXES, result.gyro.terms, strict=True) if t.rate_random_walk_is_upper_bound]
        if bounded:
            ctx.event("rate_random_walk_bound", f"Gyro K on {', '.join(bounded)} is an upper bound (≤ "
                      f"{max(t.rate_random_walk for t in result.gyro.terms):.3g} (°/s)/√s): the capture is too "
                      "short for the +½ slope to rise above the floor; a longer --duration measures it.",
                      show=True, axes=bounded)
        for sensor, name, unit in ((result.gyro, "Gyro", "°/s"), (result.accel, "Accelerometer", "µg")):
            unseen = [a for a, t in zip(AXES, sensor.terms, strict=True) if t.bias_instability_is_upper_bound]
            if unseen:
                ctx.event("bias_instability_bound", f"{name} B on {', '.join(unseen)} is an upper bound (≤ "
                          f"{max(t.bias_instability for t in sensor.terms):.3g} {unit}): the capture shows white "
                          "noise alone, its floor not reached; a longer --duration measures it.", show=True,
                          axes=unseen)
        ctx.record.data.update(noise_data(result))
        ctx.record.data["capture"] = capture_summary(config, self.position.key, samples, first_time,
                                                     temperature_c, self.restarts, die_ends_c)
        # the capture's mean die temperature becomes its provenance's; the runner carries the --calibration
        # files' sections beside it (bench.run.unit_file)
        ctx.record.calibration = {"noise": {**result.calibration_section(), "temperature_c": temperature_c}}

    def advice(self, result: dict, place: RunPlace) -> Advice | None:
        """Where the noise figures went, and the simulation that uses them."""
        if "noise" not in (result.get("calibration") or {}):
            return None
        path = place.run_dir / "calibration.json"
        gyro = result["calibration"]["noise"]["gyro"]["angle_random_walk_dps_per_rthz"]
        return Advice(cause="", next_command=f"bench simulate attitude --noise-from {shell_word(str(path))}",
                      calibration=f"noise figures written to {path}: gyro N "
                                  f"{', '.join(f'{n:.5f}' for n in gyro)} (°/s)/√Hz")

    def cleanup(self, ctx: RunContext) -> None:
        gc.unfreeze()
        if self.stream is not None:
            self.stream.stop()


def _imu_settings(config: ImuConfig) -> ImuSettings:
    return ImuSettings(config.sample_rate_hz, config.gyro_range_dps, config.accel_range_g, config.dlpf_cfg,
                       config.accel_dlpf_cfg)
