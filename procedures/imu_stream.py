"""Sustained MPU-9250 capture through its FIFO, logging every sample as it arrives.

The FIFO holds 36 frames (36 ms at 1 kHz), so it is drained every 15 ms of
the run's clock, which leaves 21 ms for a slow link or a busy host; on the
emulator waiting costs no wall time. On a link, the interval is the one chosen
with the output rate at connect time (``link_drain_interval_s``, see
bench.devices.link_rate), and drains keep that cadence however long each one
took: waiting a whole interval after a slow drain would let each drain grow the
next one, until the FIFO overflows. Sample times are
reconstructed from the drain time and the configured output rate.
"""

from __future__ import annotations

import numpy as np

from bench.analysis.imu_plausibility import SPIKE_DLPF_SETTINGS, check_samples, frames_of, last_plausible
from bench.analysis.stillness import StillnessThresholds, check_stillness
from bench.devices.capabilities import Imu
from bench.errors import HardwareError
from bench.log.imu_samples import PackedDrains, packed_drain, packed_frames
from bench.log.later import later_writer
from bench.log.schema import IMU_SAMPLES
from drivers.i2c import LINK_ADVICE, link_name
from drivers.readings import frozen_dataclass

DRAIN_INTERVAL_S = 0.015
CADENCE_MIN_WAIT_S = 1e-6
# Samples in a stillness window, at least. The drift limit grows with the window's spread (for a noisy
# sensor), and a steady turn raises that spread itself: a ramp over n samples passes as still unless
# n > ~17. A loaded host's slow link once set the IMU at 32 Hz (16 samples in 0.5 s), and six-position
# captured in the middle of the technician's turn and failed a good unit. At 40 the ramp's drift is 1.6
# times the limit. (At 1 kHz a 0.5 s window holds 500: only a rate below 80 Hz lengthens it.)
MIN_STILL_WINDOW_SAMPLES = 40


@frozen_dataclass  # made quickly: drivers.readings
class ImuBatch:
    times: np.ndarray  # (n,) s since the epoch
    accel_counts: np.ndarray  # (n, 3)
    gyro_counts: np.ndarray  # (n, 3)
    temperature_counts: np.ndarray  # (n,)
    accel_g: np.ndarray  # (n, 3) nominal scale, uncalibrated, sensor frame
    gyro_dps: np.ndarray  # (n, 3)
    temperature_c: np.ndarray  # (n,)
    overflowed: bool  # samples were lost before these (the FIFO overflowed, or the link garbled a read)
    cause: str = ""  # why samples were lost: "overflow" or "link"
    implausible: int = 0  # samples the chip cannot have produced (corrupted on the link; see imu_plausibility)
    evidence: str = ""  # what was seen, for the log
    slave_bytes: np.ndarray | None = None  # (n, k) the I2C master's slave bytes of each frame, when the FIFO has them

    @property
    def link_fault(self) -> bool:
        """The link lost or corrupted something in this batch."""
        return self.implausible > 0 or (self.overflowed and self.cause == "link")

    def __len__(self) -> int:
        return len(self.times)

    @staticmethod
    def join(batches: list[ImuBatch]) -> ImuBatch:
        def cat(name):
            return np.concatenate([getattr(b, name) for b in batches]) if batches else np.empty((0,))

        return ImuBatch(*(cat(n) for n in ("times", "accel_counts", "gyro_counts", "temperature_counts",
                                           "accel_g", "gyro_dps", "temperature_c")),
                        overflowed=any(b.overflowed for b in batches),
                        cause=next((b.cause for b in batches if b.cause), ""),
                        implausible=sum(b.implausible for b in batches),
                        evidence="; ".join(b.evidence for b in batches if b.evidence))

    def slice(self, start: int | None, stop: int | None) -> ImuBatch:
        part = slice(start, stop)
        return ImuBatch(self.times[part], self.accel_counts[part], self.gyro_counts[part],
                        self.temperature_counts[part], self.accel_g[part], self.gyro_dps[part],
                        self.temperature_c[part], self.overflowed, self.cause, self.implausible, self.evidence)

    def tail(self, n: int) -> ImuBatch:
        return self.slice(len(self) - n, None)


_COLUMNS = ("times", "accel_counts", "gyro_counts", "temperature_counts", "accel_g", "gyro_dps", "temperature_c")


class ImuAccumulator:
    """Samples gathered batch by batch in constant time per sample, however many are kept.

    Joining every batch so far on each drain made a long capture quadratic (a 200 s capture took 20 min,
    and at that length one join outlasted the FIFO's margin). Here each column is a preallocated array
    that doubles when full, so an append copies only the new samples (amortised O(1) per sample), and
    :meth:`view` hands out views, not copies. :meth:`drop_front` forgets the oldest samples by moving a
    start index; the live samples are moved to the front only when the dead ones outnumber them, so a
    sliding window also costs O(1) per sample. Memory: at most twice the samples kept, plus one batch.
    ``copied_samples`` counts every sample written or moved (the work done, for tests and benchmarks).
    """

    def __init__(self, capacity: int = 1024):
        self._capacity = max(1, capacity)
        self._columns: dict[str, np.ndarray] | None = None  # made at the first append, with its dtypes
        self._start = self._stop = 0
        self.overflowed = False
        self.cause = ""
        self.implausible = 0
        self._evidence: list[str] = []
        self.copied_samples = 0

    def __len__(self) -> int:
        return self._stop - self._start

    def clear(self) -> None:
        """Forget every sample and flag (the buffers are kept for reuse)."""
        self._start = self._stop = 0
        self.overflowed, self.cause, self.implausible, self._evidence = False, "", 0, []

    def append(self, batch: ImuBatch) -> None:
        n = len(batch)
        if self._columns is None:
            self._columns = {name: np.empty((max(self._capacity, n),) + getattr(batch, name).shape[1:],
                                            dtype=getattr(batch, name).dtype) for name in _COLUMNS}
        elif self._stop + n > len(self._columns["times"]):
            self._make_room(n)
        for name in _COLUMNS:
            self._columns[name][self._stop:self._stop + n] = getattr(batch, name)
        self._stop += n
        self.copied_samples += n
        self.overflowed |= batch.overflowed
        self.cause = self.cause or batch.cause
        self.implausible += batch.implausible
        if batch.evidence:
            self._evidence.append(batch.evidence)

    def _make_room(self, n: int) -> None:
        """Room for ``n`` more: move the live samples to the front of the same arrays when at least half as many
        dead ones lie before them (so each move is paid for by the samples dropped) and the rest then fits,
        else into arrays twice as large."""
        live = len(self)
        size = len(self._columns["times"])
        if 2 * self._start < live or live + n > size:
            size = max(2 * size, live + n)
        for name, column in self._columns.items():
            target = column if size == len(column) else np.empty((size,) + column.shape[1:], dtype=column.dtype)
            target[:live] = column[self._start:self._stop]
            self._columns[name] = target
        self._start, self._stop = 0, live
        self.copied_samples += live

    def drop_front(self, n: int) -> None:
        """Forget the oldest ``n`` samples (the flags stay: they describe what was appended)."""
        self._start = min(self._stop, self._start + max(0, n))

    def view(self, start: int = 0, stop: int | None = None) -> ImuBatch:
        """Samples ``start``..``stop`` of those kept (indices from the oldest kept), as views: valid until
        the next append."""
        stop = len(self) if stop is None else min(stop, len(self))
        if self._columns is None:
            return ImuBatch.join([])
        part = slice(self._start + start, self._start + stop)
        return ImuBatch(*(self._columns[name][part] for name in _COLUMNS), overflowed=self.overflowed,
                        cause=self.cause, implausible=self.implausible, evidence="; ".join(self._evidence))

    def batch(self, start: int = 0, stop: int | None = None) -> ImuBatch:
        """Samples ``start``..``stop`` as an ImuBatch of their own (copies: they outlive later appends)."""
        view = self.view(start, stop)
        return ImuBatch(*(getattr(view, name).copy() for name in _COLUMNS), overflowed=view.overflowed,
                        cause=view.cause, implausible=view.implausible, evidence=view.evidence)


class ImuStream:
    def __init__(self, imu: Imu, clock, log, drain_interval_s: float = DRAIN_INTERVAL_S):
        self.imu = imu
        self.clock = clock
        self.log = log
        link_interval_s = getattr(imu, "link_drain_interval_s", None)
        self.drain_interval_s = link_interval_s or drain_interval_s
        self.cadence = link_interval_s is not None  # drains due at fixed times (on a link), not after a wait
        self._last_drain = float("-inf")
        self.samples = 0
        self.overflows = 0  # FIFO overflows (the link or the host did not keep up)
        self.link_faults = 0  # reads the link garbled, or that held samples the chip cannot have produced
        self._previous: np.ndarray | None = None  # the last plausible sample, to judge the next read's first
        handle_of, self._write = later_writer(log)
        self._drains = handle_of(PackedDrains())  # the drains' JSON (see _log)
        self._ages: dict[tuple[int, float], np.ndarray] = {}  # (count, rate) -> the samples' ages (see _ages_s)

    @property
    def link_name(self) -> str:
        return link_name(self.imu.bus)

    def start(self) -> None:
        self.imu.start_fifo()
        self._previous = None

    def stop(self) -> None:
        self.imu.stop_fifo()

    def read(self, phase: str = "", position: str = "") -> ImuBatch:
        """Wait one drain interval (on a link: until the next drain is due), then take every frame the FIFO holds."""
        if self.cadence:  # a wait even when late (1 µs): a replay's clock then catches up with the recorded drain
            self.clock.sleep(max(CADENCE_MIN_WAIT_S, self._last_drain + self.drain_interval_s - self.clock.now()))
        else:
            self.clock.sleep(self.drain_interval_s)
        return self.read_now(phase, position)

    def read_now(self, phase: str = "", position: str = "") -> ImuBatch:
        """Take every frame the FIFO holds, without waiting."""
        self._last_drain = self.clock.now()
        fifo = self.imu.read_fifo()
        now = self.clock.now()
        counts = fifo.counts
        n = len(counts)
        times = now - self._ages_s(n, self.imu.config.sample_rate_hz)
        if fifo.overflowed:
            self._previous = None  # the FIFO restarted: what comes next does not follow the last sample
        frames = counts.frames  # the (n, 7) array the counts are views of (drivers.mpu9250.ImuCounts)
        if frames is None:
            frames = frames_of(counts.accel, counts.temperature, counts.gyro)
        config = self.imu.config
        check = check_samples(frames, self._previous, spikes=config.dlpf_cfg in SPIKE_DLPF_SETTINGS
                              and config.accel_dlpf_cfg in SPIKE_DLPF_SETTINGS)
        if n:
            self._previous = last_plausible(frames, check)
        link_detail = fifo.detail if fifo.cause == "link" else ""
        evidence = "; ".join(e for e in (link_detail, check.evidence) if e) if link_detail or check.evidence else ""
        physical_frames = getattr(self.imu, "physical_frames", None)
        if physical_frames is not None:  # the values in the frames' order, one array (the drain's log takes both)
            values = physical_frames(frames)
            accel_g, gyro_dps, temperature_c = values[:, 0:3], values[:, 4:7], values[:, 3]
        else:
            values = None
            accel_g, gyro_dps, temperature_c = self.imu.physical(counts)
        batch = ImuBatch(times, counts.accel, counts.gyro, counts.temperature, accel_g, gyro_dps, temperature_c,
                         fifo.overflowed, fifo.cause, check.count, evidence, slave_bytes=counts.slave_bytes)
        self.samples += n
        self.overflows += int(fifo.overflowed and fifo.cause != "link")
        self.link_faults += int(batch.link_fault)
        self._log(batch, phase, position, frames, values)
        return batch

    def _ages_s(self, n: int, rate_hz: float) -> np.ndarray:
        """How long before the read each of its ``n`` samples was taken (s), the last 0: ``(n - 1 - i) / rate``,
        worked out once per count and rate (a drain's count is nearly always one of a few)."""
        key = (n, rate_hz)
        ages = self._ages.get(key)
        if ages is None:
            if len(self._ages) >= 64:
                self._ages.clear()
            ages = self._ages[key] = (n - 1 - np.arange(n)) * (1.0 / rate_hz)
        return ages

    def _log(self, b: ImuBatch, phase: str, position: str, frames: np.ndarray | None = None,
             values: np.ndarray | None = None) -> None:
        """One /imu/samples message per drain (schema in bench.log.schema; its JSON made by
        bench.log.imu_samples.BatchEncoder, here or in the log's writer process), published at its first
        sample's time. ``frames`` and ``values``, when given, are the batch's counts and physical values as
        (n, 7) arrays in the FIFO's order (packed as they are: the drain's columns are views of them)."""
        if not len(b):
            return
        if frames is not None and values is not None:
            packed = packed_frames(b.times, frames, values)
        else:
            packed = packed_drain(b.times, b.accel_counts, b.gyro_counts, b.temperature_counts, b.accel_g, b.gyro_dps,
                                  b.temperature_c)
        self._write(IMU_SAMPLES, float(b.times[0]), self._drains, ("fifo", position, phase, packed))


def still_window_samples(window_s: float, rate_hz: float) -> int:
    """Samples in a stillness window of ``window_s`` at ``rate_hz``: never fewer than MIN_STILL_WINDOW_SAMPLES."""
    return max(MIN_STILL_WINDOW_SAMPLES, int(round(window_s * rate_hz)))


def wait_until_still(ctx, stream: ImuStream, label: str, window_s: float, thresholds: StillnessThresholds,
                     timeout_s: float) -> np.ndarray:
    """Read until one window of ``window_s`` is still; return its mean acceleration (g, uncalibrated).

    A FIFO overflow restarts the window (samples were lost, so it is not one stretch of time), and so
    does a read the link garbled or corrupted (its samples are not the unit's). No still window within
    ``timeout_s`` is a hardware error that names the place, ``label``, and the cause: motion when windows
    were judged and found moving, else the link or the overflows that kept every window from filling.
    """
    need = still_window_samples(window_s, stream.imu.config.sample_rate_hz)
    deadline = ctx.clock.now() + timeout_s
    window = ImuAccumulator(2 * need)  # the latest samples, at most one window: O(1) per drain to slide
    next_status = ctx.clock.now() + 1.0
    ctx.event("waiting_still", f"Waiting for the unit to be still ({label})…", show=False)
    causes = {"motion": 0, "overflow": 0, "link": 0}
    while ctx.clock.now() < deadline:
        batch = stream.read("settle", label)
        if batch.link_fault or batch.overflowed:
            window.clear()
            log_lost_samples(ctx, stream, batch, "the window restarts")
            causes["link" if batch.link_fault else "overflow"] += 1
            continue
        window.append(batch)
        if len(window) < need:
            continue
        window.drop_front(len(window) - need)
        joined = window.view()
        check = check_stillness(joined.accel_g, joined.gyro_dps, thresholds)
        if check.still:
            ctx.event("still", f"Still: accel drift {check.accel_drift_mg:.1f} mg, noise "
                      f"{check.accel_std_mg:.1f} mg; gyro drift {check.gyro_drift_dps:.2f} °/s",
                      show=False, **check.__dict__)
            return joined.accel_g.mean(axis=0)
        causes["motion"] += 1
        if ctx.clock.now() >= next_status:
            ctx.operator.status(f"waiting for stillness: accel drift {check.accel_drift_mg:.1f} mg, "
                                f"gyro drift {check.gyro_drift_dps:.2f} °/s")
            next_status = ctx.clock.now() + 1.0
    raise spoilt_error(stream, causes, f"the unit was not found still within {timeout_s:g} s at {label}",
                       f"the unit did not keep still within {timeout_s:g} s at {label}: make sure the fixture "
                       "stands on a steady bench and nothing moves it")


def log_lost_samples(ctx, stream: ImuStream, batch: ImuBatch, then: str) -> None:
    """One event for a read whose samples cannot be used: a link fault (with its evidence) or an overflow."""
    if batch.link_fault:
        ctx.event("link_fault", f"{stream.link_name} corrupted or lost IMU data ({batch.evidence}); {then}",
                  level="warning", show=False, reason="link_fault", evidence=batch.evidence,
                  implausible_samples=batch.implausible, link_faults=stream.link_faults)
    else:
        ctx.event("fifo_overflow", f"IMU FIFO overflowed; samples were lost and {then}", level="warning",
                  show=False, reason="fifo_overflow", overflows=stream.overflows)


def spoilt_error(stream: ImuStream, causes: dict[str, int], what: str, motion_sentence: str) -> HardwareError:
    """The one sentence for a place where nothing usable came: it names the real cause, with counts.

    ``causes`` counts the tries lost to "link" (corrupted or garbled reads), "overflow" (the FIFO filled:
    the link or the host could not keep up) and "motion"; ``motion_sentence`` is said when motion alone
    is to blame. Link faults are named first: they also cause overflows (a garbled read costs time).
    """
    counts = (f"{causes['link']} by link faults, {causes['overflow']} by FIFO overflows, "
              f"{causes['motion']} by motion")
    if causes["link"]:
        return HardwareError(f"{stream.link_name} corrupted or lost IMU data, so {what} ({counts}; "
                             f"{stream.link_faults} link faults in the run), which says nothing about the unit: "
                             f"{LINK_ADVICE}")
    if causes["overflow"] and not causes["motion"]:
        return HardwareError(f"the IMU FIFO kept overflowing, so {what} ({counts}): {stream.link_name} or the host "
                             "could not keep up; close other programs, check the link, then run again")
    return HardwareError(motion_sentence)
