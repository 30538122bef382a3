"""Streaming capture (``bench record``): IMU through the FIFO, magnetometer and light sensors, into the log.

Not a test of the unit so much as of the acquisition: the measurements say
whether every sample arrived (rate, dropped samples, FIFO overflows,
magnetometer overflows), so a recording with gaps cannot pass for a clean one.

The magnetometer is polled on its own sample clock through the bypass; through the IMU's I2C master its
samples come in the IMU's FIFO frames (slave 0 reads ST1..ST2 at every IMU sample), so one clock times both
and nothing polls it: a frame whose ST1 has DRDY set is a new measurement, at that frame's sample time.
"""

from __future__ import annotations

import gc
import time

from bench.config.unit_correction_files import UnitCalibration
from bench.config.wiring import (
    DEFAULT_IMU_PART,
    DEFAULT_MAGNETOMETER_PART,
    DEFAULT_MAGNETOMETER_PATH,
    FaceWiring,
    UnitWiring,
)
from bench.devices.assembly import FacesPlan, ImuPlan, MagnetometerPlan, open_unit
from bench.devices.capabilities import Imu, LightSensor, Magnetometer
from bench.errors import HardwareError
from bench.log.later import later_writer
from bench.log.schema import LIGHT_READING, MAG_SAMPLE
from bench.run.context import RunContext
from bench.run.procedure import Step
from bench.run.records import MeasurementSpec
from drivers import mpu9250_registers as regs
from drivers.i2c import link_fault, link_name
from drivers.mpu9250 import ImuConfig
from drivers.tcs34725 import RANGE_LADDER, dn40
from procedures.imu_stream import ImuStream, log_lost_samples
from procedures.record import messages
from procedures.record.analysis import acquisition_values
from procedures.record.live_calibration import LiveCalibration

LIGHT_SETTING = RANGE_LADDER[1]  # 154 ms, gain 1
STATUS_INTERVAL_S = 1.0
LEGACY_DRAIN_INTERVAL_S = 0.01  # what every recording drained at before the interval was logged (replays of those)
MAG_PERIOD_S = 0.01  # the AK8963 makes a sample every 10 ms in continuous mode 2
MAG_EARLY_S = 0.001
MAG_RETRY_S = 0.001
DRAIN_INTERVALS_S = (2 * MAG_PERIOD_S, MAG_PERIOD_S)  # what a run with no link chooses from, longest first
MIN_FIFO_ROOM_S = 0.012  # of samples the FIFO must still have room for when a drain is due
# a capture from this long on has its log written by a process of its own (on two cores): its JSON and records are
# half of an emulated capture's CPU, and the writer's start-up (0.2 s of CPU, a tenth of a second before the
# capture can start) pays for itself from about 15 s at the emulator's pace; at a real unit's pace either way
# costs the run process a few per cent of a core
SEPARATE_WRITER_MIN_S = 15.0


def drain_interval_for(frame_bytes: int, rate_hz: float) -> float:
    """The drain interval of a run whose link chose none (the emulator's): the longest of DRAIN_INTERVALS_S
    that leaves the FIFO room for MIN_FIFO_ROOM_S more of samples (for a stall of the host or the GC). At
    1 kHz: 20 ms with the IMU's 14-byte frames (16 ms of the FIFO's 36 left), 10 ms with the magnetometer's
    8 bytes in each frame through the I2C master (13 ms of 23). Each drain costs the host its fixed work
    (the transactions, the driver, the plausibility checks), so fewer drains make a faster emulated run;
    the intervals are whole magnetometer periods, so the polls keep their phase to the drains (a drain
    holds the bus for a few ms: at any other interval it pushes polls early, and each early poll is one more
    transaction)."""
    fifo_s = regs.FIFO_DEPTH_BYTES // frame_bytes / rate_hz
    return next((s for s in DRAIN_INTERVALS_S if fifo_s - s >= MIN_FIFO_ROOM_S), DRAIN_INTERVALS_S[-1])


def _writer_cpu_s(log) -> float:
    """The CPU time (s) of ``log``'s writer process so far; 0 when it writes in this process."""
    cpu_time_s = getattr(log, "writer_cpu_time_s", None)
    return (cpu_time_s() if cpu_time_s is not None else None) or 0.0


class RecordCapture:
    name = "record"
    title = "Streaming capture"

    def __init__(self, duration_s: float, rate_hz: float = 1000.0, imu_address: int = 0x68,
                 mux_address: int = 0x70, faces: list[FaceWiring] | None = None,
                 drain_interval_s: float | None = None, imu_part: str = DEFAULT_IMU_PART,
                 magnetometer_part: str = DEFAULT_MAGNETOMETER_PART,
                 magnetometer_path: str = DEFAULT_MAGNETOMETER_PATH, rate_requested: bool = False,
                 calibration: UnitCalibration | None = None):
        divider = round(1000.0 / rate_hz) - 1
        if not 0 <= divider <= 255:
            raise ValueError(f"the IMU rate must be between 4 and 1000 Hz, not {rate_hz:g}")
        self.config = ImuConfig(sample_rate_divider=divider)
        self.rate_requested = rate_requested  # refused, not lowered, when the link cannot carry it
        self.duration_s = duration_s
        self.drain_interval_s = drain_interval_s  # None: chosen at connect (drain_interval_for), logged with it
        self.imu_address = imu_address
        self.mux_address = mux_address
        self.faces = faces or []
        self.imu_part, self.magnetometer_part = imu_part, magnetometer_part
        self.magnetometer_path = magnetometer_path
        self.mag_in_fifo = False  # its samples come in the IMU's FIFO frames (through the I2C master)
        self.imu: Imu | None = None
        self.stream: ImuStream | None = None
        self.mag: Magnetometer | None = None
        self.sensors: list[tuple[FaceWiring, LightSensor]] = []
        self._light_due: list[float] = []  # each face's next reading's time (s), from the capture's start on
        self.counts = {"imu": 0, "mag": 0, "mag_overflow": 0, "mag_overrun": 0, "light": 0, "fifo_overflows": 0,
                       "link_faults": 0}
        self.expected_imu = 0.0
        self.calibration = calibration  # --calibration: applied live, logged beside the raw samples
        self.live: LiveCalibration | None = None

    @property
    def separate_log_writer(self) -> bool:
        """Whether the run log is worth a process of its own (bench.run.procedure.Procedure)."""
        return self.duration_s >= SEPARATE_WRITER_MIN_S

    def steps(self) -> list[Step]:
        return [
            Step("connect", "Identify and set up the sensors", self.connect),
            Step("capture", f"Capture {self.duration_s:g} s", self.capture,
                 (MeasurementSpec("record.imu_rate_error_pct", "%",
                                  "IMU samples received per second against the configured rate, minus 100 %"),
                  MeasurementSpec("record.imu_dropped_samples", "count",
                                  "IMU samples that the configured rate promised but never arrived"),
                  MeasurementSpec("record.fifo_overflows", "count", "times the IMU FIFO overflowed"),
                  MeasurementSpec("record.mag_overflow_samples", "count",
                                  "magnetometer samples flagged HOFL (field out of range)"))),
        ]

    def connect(self, ctx: RunContext) -> None:
        wiring = UnitWiring(self.imu_address, self.mux_address, tuple(self.faces), self.imu_part,
                            self.magnetometer_part, magnetometer_path=self.magnetometer_path)
        unit = open_unit(ctx, wiring, imu=ImuPlan(self.config, rate_requested=self.rate_requested),
                         magnetometer=MagnetometerPlan(), faces=FacesPlan(LIGHT_SETTING, recording=True))
        handle_of, self._write = later_writer(ctx.log)  # the messages' JSON made here or by the log's writer process
        self._mag_messages, self._light_messages = handle_of(messages.MagSamples()), handle_of(messages.LightReadings())
        self.imu = unit.imu
        self.config = unit.imu.config  # at the rate the link carries (bench.devices.link_rate)
        self.mag = unit.magnetometer.device if unit.magnetometer else None
        self.mag_in_fifo = bool(unit.magnetometer and unit.magnetometer.in_fifo)
        self.sensors = [(face.wiring, face.sensor) for face in unit.faces if face.sensor is not None]
        interval = self.drain_interval_s or drain_interval_for(unit.imu.fifo_frame_bytes, self.config.sample_rate_hz)
        self.stream = ImuStream(unit.imu, ctx.clock, ctx.log, interval)
        self.drain_interval_s = self.stream.drain_interval_s  # the link's, when it chose one
        if self.calibration is not None:
            self.live = LiveCalibration(self.calibration, self.config.accel_range_g, self.config.gyro_range_dps)
            self.live.log_setup(ctx)
        ctx.event("configured", f"IMU at {self.config.sample_rate_hz:g} Hz, magnetometer "
                  f"{'on' if self.mag else 'off'}, {len(self.sensors)} light sensors", show=True,
                  drain_interval_s=self.drain_interval_s)  # a replay drains at the same times (replay.py)

    def _light(self, ctx: RunContext) -> None:
        """One face's reading per pass at most: the six come due together, and reading them back to back held
        a slow link (a Bus Pirate: 60 ms) past several of the magnetometer's 10 ms samples."""
        now = ctx.clock.now()
        due = self._light_due
        for i, (face, sensor) in enumerate(self.sensors):
            if now < due[i]:
                continue
            reading = sensor.read_continuous()
            due[i] = sensor.ready_at
            if reading is None:
                continue
            light = dn40(reading.clear, reading.red, reading.green, reading.blue, reading.atime, reading.gain)
            now = ctx.clock.now()
            self._write(LIGHT_READING, now, self._light_messages,
                        messages.light_fields(now, face.name, face.mux_channel, reading, light.lux, light.cct_k))
            self.counts["light"] += 1
            return

    def _next_light(self) -> float:
        """When the first face's next reading is due: the least of ``_light_due``, each face's ``ready_at`` as it was
        after its start or its last reading (it moves only then; the loop asks this after every reading)."""
        return min(self._light_due, default=float("inf"))

    def _magnetometer(self, ctx: RunContext) -> bool:
        """Poll the magnetometer (the bypass path): True when it had a new sample."""
        reading = self.mag.read()
        if reading is None:
            return False
        self._mag_sample(ctx, reading, ctx.clock.now(), "poll")
        return True

    def _magnetometer_in_frames(self, ctx: RunContext, batch) -> None:
        """The magnetometer's new samples in a FIFO drain's frames (the I2C-master path), each at its frame's time."""
        if batch.slave_bytes is None or not len(batch):
            return
        for i, reading in self.mag.readings_in_frames(batch.slave_bytes):
            self._mag_sample(ctx, reading, float(batch.times[i]), "fifo")

    def _mag_sample(self, ctx: RunContext, reading, sample_time: float, source: str) -> None:
        if reading.garbled:
            self.counts["link_faults"] += 1
            ctx.event("link_fault", f"{link_name(ctx.bus)} corrupted a magnetometer sample ({reading.garbled})",
                      level="warning", show=False, reason="link_fault", evidence=reading.garbled)
            return
        self.counts["mag"] += 1
        self.counts["mag_overflow"] += int(reading.overflow)
        self.counts["mag_overrun"] += int(reading.data_overrun)
        self._write(MAG_SAMPLE, ctx.clock.now(), self._mag_messages, messages.mag_fields(sample_time, source, reading))
        if self.live is not None:
            self.live.mag(ctx, sample_time, reading)

    def capture(self, ctx: RunContext) -> None:
        rate = self.config.sample_rate_hz
        # before anything streams: asking the log's writer process waits until it has written what it was sent
        writer_start = _writer_cpu_s(ctx.log)
        for _, sensor in self.sensors:
            sensor.start()
        self._light_due = [sensor.ready_at for _, sensor in self.sensors]
        # A full collection of the heap (numpy, scipy, rich...) can stall the loop for >10 ms, a third
        # of the FIFO; freezing what exists now leaves the collector only the capture's own objects, so that
        # any collection during the capture (a full one too) looks at those alone. The freeze is what keeps
        # the stalls away, not a collection before it: a full one here cost 35-45 ms once per run (the whole
        # heap), while the young generations (collected here in well under 1 ms) hold most of the connect
        # step's garbage; older garbage is frozen with the rest and collected after gc.unfreeze().
        gc.collect(1)
        gc.freeze()
        self.stream.start()  # an empty FIFO from here: every sample counted below was made after it
        start = ctx.clock.now()
        cpu_start = time.process_time()
        self._loop(ctx, start)
        gc.unfreeze()
        if self.live is not None:
            self.live.finish(ctx)
        in_fifo = self.imu.fifo_count_bytes() // self.imu.fifo_frame_bytes  # made during the last read, not lost
        elapsed = ctx.clock.now() - start
        writer_s = _writer_cpu_s(ctx.log) - writer_start  # the log's writer process's part (0: none); the FIFO's
        # count is read first: waiting for the writer to catch up may take longer than the FIFO holds
        cpu_s = time.process_time() - cpu_start + writer_s
        values, dropped = acquisition_values(self.counts["imu"], in_fifo, elapsed, rate, self.counts["fifo_overflows"],
                                             self.counts["mag_overflow"])
        self._status(ctx, elapsed, rate)
        if self.counts["link_faults"]:  # lost or corrupted samples say nothing about the unit: no verdict
            ctx.record.data.update({"duration_s": elapsed, "counts": dict(self.counts)})
            raise link_fault(ctx.bus, f"corrupted or lost IMU data {self.counts['link_faults']} times during the "
                             f"recording (every sample is in the log, the faulty ones marked by link_fault events)")
        for name, value in values.items():
            ctx.measure(name, value)
        ctx.record.data.update({"duration_s": elapsed, "imu_rate_hz": rate, "counts": dict(self.counts),
                                "imu_dropped_samples": dropped, "capture_cpu_s": cpu_s,
                                "capture_log_writer_cpu_s": writer_s,
                                "capture_cpu_fraction_of_one_core": cpu_s / elapsed})
        if self.counts["fifo_overflows"]:  # the bench fell behind the unit: no verdict on the unit
            raise HardwareError(
                f"the IMU FIFO overflowed {self.counts['fifo_overflows']} times ({dropped} samples lost): "
                f"{link_name(ctx.bus)} or the host could not keep up at {rate:g} Hz, which says nothing about the "
                "unit (every sample that arrived is in the log); close other programs or record at a lower --rate, "
                "then run again")

    def _loop(self, ctx: RunContext, start: float) -> None:
        """Sleep until the next thing is due (a magnetometer sample, a FIFO drain, a light reading, the status
        line) and do it, until the duration has passed since ``start``. The clock's methods and the intervals
        are bound once: the loop turns some 400 times a simulated second."""
        now_of, sleep = ctx.clock.now, ctx.clock.sleep
        rate, duration, drain_interval = self.config.sample_rate_hz, self.duration_s, self.drain_interval_s
        next_status = start + STATUS_INTERVAL_S
        next_drain = start + drain_interval
        next_mag = start + MAG_PERIOD_S
        polled = self.mag is not None and not self.mag_in_fifo
        next_light = self._next_light()
        while now_of() - start < duration:
            due = min(next_drain, next_status, next_light, next_mag if polled else next_drain)
            sleep(due - now_of())
            now = now_of()
            if polled and now >= next_mag:
                # lock on to the chip's own sample clock: poll just before the next sample is due,
                # and again 1 ms later while it is not there yet
                got = self._magnetometer(ctx)
                next_mag = now + (MAG_PERIOD_S - MAG_EARLY_S if got else MAG_RETRY_S)
            if now >= next_drain:
                next_drain += drain_interval
                self._drain(ctx)
            if now_of() >= next_light:  # else no face is due, and _light would look at each for nothing
                self._light(ctx)
                next_light = self._next_light()
            if now_of() >= next_status:
                self._status(ctx, now_of() - start, rate)
                next_status += STATUS_INTERVAL_S

    def _drain(self, ctx: RunContext) -> None:
        """One FIFO drain: its samples counted and logged, the magnetometer's in its frames (the I2C master's
        path), the live calibration, a link fault or an overflow noted."""
        batch = self.stream.read_now("record")
        self.counts["imu"] += len(batch)
        if self.mag_in_fifo:
            self._magnetometer_in_frames(ctx, batch)
        if self.live is not None:  # after the drain's magnetometer samples: they lie within it
            self.live.imu(ctx, batch)
        if batch.link_fault:
            self.counts["link_faults"] += 1
            log_lost_samples(ctx, self.stream, batch, "the recording goes on")
        elif batch.overflowed:
            self.counts["fifo_overflows"] += 1
            ctx.event("fifo_overflow", "the IMU FIFO overflowed: samples were lost", level="warning", show=False)

    def _status(self, ctx: RunContext, elapsed: float, rate: float) -> None:
        received = self.counts["imu"]
        in_flight = rate * (self.drain_interval_s + 0.005)  # what may sit in the FIFO between drains
        dropped = max(0, round(elapsed * rate - received - in_flight))
        # short words, so that every field (light last) fits an 80-column terminal
        ctx.operator.status(f"{elapsed:.0f}/{self.duration_s:g} s  IMU {received} "
                            f"({received / max(elapsed, 1e-9):.0f} Hz, {dropped} dropped, "
                            f"{self.counts['fifo_overflows']} overflows)  mag {self.counts['mag']}  "
                            f"light {self.counts['light']}")

    def cleanup(self, ctx: RunContext) -> None:
        if self.stream is not None:
            self.stream.stop()
