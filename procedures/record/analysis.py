"""The streaming capture's figures, once: what arrived against what the configured rate promised."""

from __future__ import annotations


def acquisition_values(received: int, in_fifo: int, elapsed_s: float, rate_hz: float, fifo_overflows: int,
                       mag_overflows: int) -> tuple[dict[str, float], int]:
    """The record measurements, and the IMU samples dropped (±1 frame at the edges of the capture).

    ``in_fifo`` samples were made during the last read and are not lost.
    """
    dropped = max(0, round(elapsed_s * rate_hz - received - in_fifo) - 1)
    values = {"record.imu_rate_error_pct": ((received + in_fifo) / elapsed_s / rate_hz - 1.0) * 100.0,
              "record.imu_dropped_samples": float(dropped),
              "record.fifo_overflows": float(fifo_overflows),
              "record.mag_overflow_samples": float(mag_overflows)}
    return values, dropped
