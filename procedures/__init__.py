"""Scripted procedures, one module each, listed by the name typed on the command line."""

from __future__ import annotations

from collections.abc import Callable

from bench.procedure import Procedure


def _six_position(**options) -> Procedure:
    from procedures.six_position import SixPositionCalibration

    return SixPositionCalibration(**options)


# name -> (one-line summary, factory taking the procedure's options)
REGISTRY: dict[str, tuple[str, Callable[..., Procedure]]] = {
    "six-position": ("Six-position accelerometer calibration of the MPU-9250 (seed Table 1, 12 parameters "
                     "by least squares)", _six_position),
}
