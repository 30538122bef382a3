"""``bench record --calibration``: the unit's calibration applied to every sample as it comes, logged beside
the raw samples (which stay on their own topics: /imu/samples, /mag/sample).

/imu/calibrated holds each IMU sample's calibrated acceleration and rate at its die temperature, /mag/calibrated
each magnetometer sample's calibrated field at the die temperature of that instant: the MPU-9250's sensor is
the unit's only thermometer, so it is the IMU's temperature interpolated at the magnetometer's sample time
(:func:`bench.analysis.unit_correction.die_temperature_at`). A magnetometer sample waits for the IMU sample
after it (the next FIFO drain, a few ms later) so that the live value is the one the whole log gives; those
after the last IMU sample take its temperature. Samples flagged HOFL (field out of range) have no calibrated
value.

The run logs what it applied as its ``unit_calibration`` event (the files' paths and sha256, which section came
from which, the correction itself, the IMU's ranges), before the first sample: a replay applies that, not the
files (which may have changed or gone), and :func:`recalibrated` computes both topics from the log alone.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bench.analysis.unit_correction import UnitCorrection, die_temperature_at
from bench.config.unit_correction_files import UnitCalibration
from bench.log.schema import IMU_CALIBRATED, MAG_CALIBRATED

EVENT = "unit_calibration"


def _imu_payloads(times: list[float], accel: np.ndarray, gyro: np.ndarray, die: np.ndarray) -> list[bytes]:
    """The /imu/calibrated messages, the bytes ``json.dumps(..., separators=(",", ":"))`` makes of them."""
    return [(f'{{"sample_time":{t!r},"accel_g":[{a[0]!r},{a[1]!r},{a[2]!r}],'
             f'"gyro_dps":[{g[0]!r},{g[1]!r},{g[2]!r}],"temperature_c":{c!r}}}').encode()
            for t, a, g, c in zip(times, accel.tolist(), gyro.tolist(), die.tolist(), strict=True)]


def _mag_payloads(times: list[float], field: np.ndarray, die: np.ndarray) -> list[bytes]:
    return [f'{{"sample_time":{t!r},"field_uT":[{f[0]!r},{f[1]!r},{f[2]!r}],"temperature_c":{c!r}}}'.encode()
            for t, f, c in zip(times, field.tolist(), die.tolist(), strict=True)]


class LiveCalibration:
    """The correction of one recording, applied drain by drain."""

    def __init__(self, calibration: UnitCalibration, accel_range_g: int, gyro_range_dps: int):
        self.calibration = calibration
        self.correction = calibration.correction
        self.accel_range_g, self.gyro_range_dps = accel_range_g, gyro_range_dps
        self._pending: list[tuple[float, np.ndarray]] = []  # magnetometer samples waiting for a later IMU sample
        self._last: tuple[float, float] | None = None  # the last IMU sample's (time, die temperature)

    def log_setup(self, ctx) -> None:
        files = ", ".join(f"{f['path']} (sha256 {f['sha256'][:12]}…)" for f in self.calibration.files)
        sections = ", ".join(sorted(self.calibration.sources)) or "none"
        ctx.event(EVENT, f"Applying the unit's calibration live ({sections}) from {files}; the calibrated values go "
                  "to /imu/calibrated and /mag/calibrated beside the raw ones.",
                  **self.calibration.as_dict(), accel_range_g=self.accel_range_g, gyro_range_dps=self.gyro_range_dps)

    def imu(self, ctx, batch) -> None:
        """Log the calibrated values of a FIFO drain's samples, then the magnetometer samples it brackets."""
        if not len(batch):
            return
        die = np.asarray(batch.temperature_c, dtype=float)
        accel = self.correction.accel_g(batch.accel_counts, self.accel_range_g, die)
        gyro = self.correction.gyro_dps(batch.gyro_counts, self.gyro_range_dps, die)
        times = np.asarray(batch.times, dtype=float)
        ctx.log.write_encoded(IMU_CALIBRATED, times.tolist(), _imu_payloads(times.tolist(), accel, gyro, die))
        known_t, known_c = times, die
        if self._last is not None:  # the sample before this drain: what a mag sample between the two lies between
            known_t, known_c = np.r_[self._last[0], times], np.r_[self._last[1], die]
        self._last = (float(times[-1]), float(die[-1]))
        ready = [p for p in self._pending if p[0] <= self._last[0]]
        self._pending = [p for p in self._pending if p[0] > self._last[0]]
        self._log_mag(ctx, ready, known_t, known_c)

    def mag(self, ctx, sample_time: float, reading) -> None:
        if not reading.overflow:
            self._pending.append((sample_time, np.asarray(reading.field_uT, dtype=float)))

    def finish(self, ctx) -> None:
        """The magnetometer samples after the last IMU sample, at its temperature (none without one)."""
        if self._last is not None:
            self._log_mag(ctx, self._pending, np.array([self._last[0]]), np.array([self._last[1]]))
        self._pending = []

    def _log_mag(self, ctx, samples: list[tuple[float, np.ndarray]], known_t, known_c) -> None:
        if not samples:
            return
        times = [t for t, _ in samples]
        die = die_temperature_at(times, known_t, known_c)
        field = self.correction.field_uT(np.array([f for _, f in samples]), die)
        ctx.log.write_encoded(MAG_CALIBRATED, times, _mag_payloads(times, field, die))


def logged_calibration(events: list[dict[str, Any]]) -> tuple[UnitCalibration, int, int] | None:
    """The calibration a recording applied, from its ``unit_calibration`` event (checked by the log specs); None
    for a recording that applied none (every recording before --calibration)."""
    event = next((e for e in events if e["event"] == EVENT), None)
    if event is None:
        return None
    f = event["fields"]
    calibration = UnitCalibration(UnitCorrection.from_dict(f["correction"]), tuple(f["files"]), dict(f["sources"]))
    return calibration, f["accel_range_g"], f["gyro_range_dps"]


def recalibrated(messages: dict[str, list[dict[str, Any]]]) -> dict[str, np.ndarray] | None:
    """Both calibrated topics computed again from the log alone (its raw samples and its unit_calibration
    event): ``imu_accel_g``, ``imu_gyro_dps``, ``mag_field_uT`` and their temperatures, in the order logged."""
    logged = logged_calibration(messages.get("/procedure/event", []))
    if logged is None:
        return None
    calibration, accel_range, gyro_range = logged
    c = calibration.correction
    imu = [m for m in messages.get("/imu/sample", []) if m.get("phase") == "record"]
    mag = [m for m in messages.get("/mag/sample", []) if not m["overflow"]]
    imu_t = np.array([m["sample_time"] for m in imu], dtype=float)
    imu_c = np.array([m["temperature_c"] for m in imu], dtype=float)
    mag_t = np.array([m["sample_time"] for m in mag], dtype=float)
    mag_c = die_temperature_at(mag_t, imu_t, imu_c) if len(imu) and len(mag) else np.zeros(0)
    return {"imu_accel_g": c.accel_g(np.array([m["accel_counts"] for m in imu]).reshape(-1, 3), accel_range, imu_c),
            "imu_gyro_dps": c.gyro_dps(np.array([m["gyro_counts"] for m in imu]).reshape(-1, 3), gyro_range, imu_c),
            "imu_temperature_c": imu_c,
            "mag_field_uT": c.field_uT(np.array([m["field_uT"] for m in mag]).reshape(-1, 3), mag_c)
            if len(mag_c) else np.zeros((0, 3)),
            "mag_temperature_c": mag_c}
