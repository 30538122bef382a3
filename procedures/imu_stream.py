"""Sustained MPU-9250 capture through its FIFO, logging every sample as it arrives.

The FIFO holds 36 frames (36 ms at 1 kHz), so it is drained every 15 ms of
the run's clock, which leaves 21 ms for a slow link or a busy host; on the
emulator waiting costs no wall time. Sample times are
reconstructed from the drain time and the configured output rate.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from bench.analysis.stillness import StillnessThresholds, check_stillness
from bench.errors import HardwareError
from bench.log_schema import IMU_SAMPLE
from drivers.mpu9250 import MPU9250

DRAIN_INTERVAL_S = 0.015


@dataclass(frozen=True)
class ImuBatch:
    times: np.ndarray  # (n,) s since the epoch
    accel_counts: np.ndarray  # (n, 3)
    gyro_counts: np.ndarray  # (n, 3)
    temperature_counts: np.ndarray  # (n,)
    accel_g: np.ndarray  # (n, 3) nominal scale, uncalibrated, sensor frame
    gyro_dps: np.ndarray  # (n, 3)
    temperature_c: np.ndarray  # (n,)
    overflowed: bool

    def __len__(self) -> int:
        return len(self.times)

    @staticmethod
    def join(batches: list[ImuBatch]) -> ImuBatch:
        def cat(name):
            return np.concatenate([getattr(b, name) for b in batches]) if batches else np.empty((0,))

        return ImuBatch(*(cat(n) for n in ("times", "accel_counts", "gyro_counts", "temperature_counts",
                                           "accel_g", "gyro_dps", "temperature_c")),
                        overflowed=any(b.overflowed for b in batches))

    def slice(self, start: int | None, stop: int | None) -> ImuBatch:
        part = slice(start, stop)
        return ImuBatch(self.times[part], self.accel_counts[part], self.gyro_counts[part],
                        self.temperature_counts[part], self.accel_g[part], self.gyro_dps[part],
                        self.temperature_c[part], self.overflowed)

    def tail(self, n: int) -> ImuBatch:
        return self.slice(len(self) - n, None)


class ImuStream:
    def __init__(self, imu: MPU9250, clock, log, drain_interval_s: float = DRAIN_INTERVAL_S):
        self.imu = imu
        self.clock = clock
        self.log = log
        self.drain_interval_s = drain_interval_s
        self.samples = 0
        self.overflows = 0

    def start(self) -> None:
        self.imu.start_fifo()

    def stop(self) -> None:
        self.imu.stop_fifo()

    def read(self, phase: str = "", position: str = "") -> ImuBatch:
        """Wait one drain interval, then take every frame the FIFO holds."""
        self.clock.sleep(self.drain_interval_s)
        return self.read_now(phase, position)

    def read_now(self, phase: str = "", position: str = "") -> ImuBatch:
        """Take every frame the FIFO holds, without waiting."""
        fifo = self.imu.read_fifo()
        now = self.clock.now()
        counts = fifo.counts
        n = len(counts)
        period_s = 1.0 / self.imu.config.sample_rate_hz
        times = now - (n - 1 - np.arange(n)) * period_s
        batch = ImuBatch(times, counts.accel, counts.gyro, counts.temperature, self.imu.accel_g(counts),
                         self.imu.gyro_dps(counts), self.imu.temperature_c(counts), fifo.overflowed)
        self.samples += n
        self.overflows += int(fifo.overflowed)
        self._log(batch, phase, position)
        return batch

    def _log(self, b: ImuBatch, phase: str, position: str) -> None:
        """One /imu/sample message per sample (schema in bench.log_schema), encoded by hand for speed."""
        if not len(b):
            return
        tail = json.dumps({"position": position, "phase": phase}, separators=(",", ":"))[1:]
        times = b.times.tolist()
        payloads = [
            (f'{{"sample_time":{t!r},"source":"fifo","accel_counts":[{ac[0]},{ac[1]},{ac[2]}],'
             f'"gyro_counts":[{gc[0]},{gc[1]},{gc[2]}],"temperature_counts":{tc},'
             f'"accel_g":[{ag[0]!r},{ag[1]!r},{ag[2]!r}],"gyro_dps":[{gd[0]!r},{gd[1]!r},{gd[2]!r}],'
             f'"temperature_c":{tp!r},{tail}').encode()
            for t, ac, gc, tc, ag, gd, tp in zip(times, b.accel_counts.tolist(), b.gyro_counts.tolist(),
                                                 b.temperature_counts.tolist(), b.accel_g.tolist(),
                                                 b.gyro_dps.tolist(), b.temperature_c.tolist(), strict=True)
        ]
        self.log.write_encoded(IMU_SAMPLE, times, payloads)


def wait_until_still(ctx, stream: ImuStream, label: str, window_s: float, thresholds: StillnessThresholds,
                     timeout_s: float) -> np.ndarray:
    """Read until one window of ``window_s`` is still; return its mean acceleration (g, uncalibrated).

    A FIFO overflow restarts the window (samples were lost, so it is not one stretch of time); no still
    window within ``timeout_s`` is a hardware error that names the place, ``label``.
    """
    need = max(2, int(round(window_s * stream.imu.config.sample_rate_hz)))
    deadline = ctx.clock.now() + timeout_s
    window: list[ImuBatch] = []
    next_status = ctx.clock.now() + 1.0
    ctx.event("waiting_still", f"Waiting for the unit to be still ({label})…", show=False)
    while ctx.clock.now() < deadline:
        batch = stream.read("settle", label)
        if batch.overflowed:
            window = []
            ctx.event("fifo_overflow", "IMU FIFO overflowed; samples were lost and the window restarts",
                      level="warning", show=False)
            continue
        window.append(batch)
        joined = ImuBatch.join(window)
        if len(joined) < need:
            continue
        joined = joined.tail(need)
        window = [joined]
        check = check_stillness(joined.accel_g, joined.gyro_dps, thresholds)
        if check.still:
            ctx.event("still", f"Still: accel drift {check.accel_drift_mg:.1f} mg, noise "
                      f"{check.accel_std_mg:.1f} mg; gyro drift {check.gyro_drift_dps:.2f} °/s",
                      show=False, **check.__dict__)
            return joined.accel_g.mean(axis=0)
        if ctx.clock.now() >= next_status:
            ctx.operator.status(f"waiting for stillness: accel drift {check.accel_drift_mg:.1f} mg, "
                                f"gyro drift {check.gyro_drift_dps:.2f} °/s")
            next_status = ctx.clock.now() + 1.0
    raise HardwareError(f"the unit did not keep still within {timeout_s:g} s at {label}: "
                        "make sure the fixture stands on a steady bench and nothing moves it")
