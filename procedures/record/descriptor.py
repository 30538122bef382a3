"""The streaming capture as the framework sees it: its options and its entries (also 'bench record')."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from bench.run.descriptor import in_folder, option

MAX_DURATION_S = 24 * 3600.0
MIN_RATE_HZ, MAX_RATE_HZ = 4.0, 1000.0  # the MPU-9250's output rate: 1 kHz / (1 + divider), divider 0..255


@dataclass(frozen=True)
class RecordOptions:
    duration_s: float = option(10.0, "--duration", "how long to record (s)", metavar="SECONDS", parse=float,
                                 bounds=(0.001, 86_400.0))
    rate_hz: float = option(1000.0, "--rate", "IMU output rate (4..1000 Hz); 1000, the default, takes the highest "
                            "the link carries, up to 1000; any other rate the link cannot carry is refused",
                            metavar="HZ", parse=float,
                            bounds=(MIN_RATE_HZ, MAX_RATE_HZ))
    calibration: tuple[Path, ...] = option((), "--calibration", "apply the unit's calibration (the \"accel\", "
                                            "\"gyro\", \"magnetometer\" and \"temperature\" sections of this "
                                            "calibration.json) live, logging the calibrated samples beside the raw "
                                            "ones; may be repeated, each section from one file",
                                            parse=Path, metavar="FILE")


DESCRIPTOR = in_folder(
    __package__, ("build", "check", "rebuild", "log_specs"),
    name="record",
    summary="Streaming capture of IMU (FIFO), magnetometer and light sensors into an MCAP log",
    options=RecordOptions,
    key_results=("record.imu_dropped_samples", "record.imu_rate_error_pct"),
    alias="record",
)
