"""The imu-calibration analysis, once: a capture's raw counts in, the calibration and the measurements out.

The live fit step calls :func:`analyse` on the capture it streamed; :func:`reanalyse` (``bench log
reanalyze``) reads the same counts back from the log and calls it again, so the two cannot drift apart.
The fit is :func:`bench.analysis.imu_calibration.calibrate_imu` (Tedaldi et al. 2014); here its result is
turned into the datasheet's terms the limits judge, as six-position states them
(:func:`bench.analysis.six_position.sensor_figures`): with K = matrix⁻¹ / S (S the nominal sensitivity, K
the dimensionless response, raw = S·(K·x + offset)), K's diagonal gives the sensitivity error, its
off-diagonal terms over the diagonal the cross-axis sensitivity (K taken in the frame nearest the
sensor's own axes, :func:`own_axes`), and −matrix⁻¹·offset / S the zero-rate or
zero-g offset in the sensor's axes.

The accelerometer's frame is the one nearest its sensor axes (its matrix symmetric, see
:mod:`bench.analysis.multi_position`), so its cross-axis pairs read the same both ways (xy = yx, the mean of
the two a jig would tell apart); the gyro's matrix is stated in that frame, and its figures in the frame
nearest its own axes, the rotation between the two a measurement of its own (``gyro.axes_to_accel``).
The uncertainties are the fits' one-sigma.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.linalg import polar

from bench.analysis.gyro_turns import GyroFitError
from bench.analysis.imu_calibration import ImuCalibration, calibrate_imu
from bench.analysis.multi_position import MultiPositionError
from bench.analysis.static_intervals import NeverStillError
from bench.analysis.unit_correction import ACCEL_BASE_RANGE_G, GYRO_BASE_RANGE_DPS
from bench.errors import BenchError
from bench.run.records import MeasurementSpec
from drivers.mpu9250_registers import ACCEL_SENSITIVITY_LSB_PER_G, GYRO_SENSITIVITY_LSB_PER_DPS
from procedures.imu_calibration.logged_samples import logged_capture

AXES = "xyz"
PAIRS = ("xy", "xz", "yx", "yz", "zx", "zy")
WINDOW_S = 1.0  # the detector's window (bench.analysis.static_intervals)
MIN_STATIC_S = 1.0  # the shortest still run the fit counts as an orientation


class CalibrationRefused(BenchError):
    """The capture does not determine the calibration: too few orientations, too alike, never still, or
    turns that do not pin the gyro. Its message is one sentence for the technician."""


@dataclass(frozen=True)
class ImuFigures:
    values: dict[str, float]
    calibration: ImuCalibration

    def calibration_sections(self, accel_range_g: int, gyro_range_dps: int, temperature_c: float
                             ) -> dict[str, Any]:
        """calibration.json's "accel" and "gyro" sections: the issue's {"matrix", "offset"} with, beside them,
        the one-sigma errors and the range the raw counts are at (the accel keys six-position writes), and the
        mean die temperature the runner moves into each section's provenance.

        The issue's formats take raw counts at ±2 g and ±250 °/s whatever range the run used (a perfect gyro has
        matrix = I/131): counts at ±R are R/R₀ times fewer, so the fit's matrix per count at ±R is scaled by
        R₀/R (R₀ the base range) and the ranges written are the base ones."""
        a, g = self.calibration.accel, self.calibration.gyro
        to_accel = ACCEL_BASE_RANGE_G / accel_range_g
        to_gyro = GYRO_BASE_RANGE_DPS / gyro_range_dps
        return {"accel": {"matrix": (a.matrix * to_accel).tolist(), "offset": a.offset.tolist(),
                          "matrix_std_error": (a.matrix_std_error * to_accel).tolist(),
                          "offset_std_error": a.offset_std_error.tolist(), "accel_range_g": int(ACCEL_BASE_RANGE_G),
                          "model": "calibrated_g = matrix · raw_counts + offset", "temperature_c": temperature_c},
                "gyro": {"matrix": (g.matrix * to_gyro).tolist(), "offset": g.offset.tolist(),
                         "matrix_std_error": (g.matrix_std_error * to_gyro).tolist(),
                         "offset_std_error": g.offset_std_error.tolist(), "gyro_range_dps": int(GYRO_BASE_RANGE_DPS),
                         "model": "calibrated_dps = matrix · raw_counts + offset", "temperature_c": temperature_c}}

    def data(self) -> dict[str, Any]:
        """result.json's data: both fits with their uncertainties, and the still intervals used."""
        a, g = self.calibration.accel, self.calibration.gyro
        return {"accel": {"matrix": a.matrix.tolist(), "offset": a.offset.tolist(),
                          "matrix_std_error": a.matrix_std_error.tolist(),
                          "offset_std_error": a.offset_std_error.tolist(), "residual_rms_g": a.residual_rms_g,
                          "orientations": a.orientations},
                "gyro": {"matrix": g.matrix.tolist(), "offset": g.offset.tolist(),
                         "matrix_std_error": g.matrix_std_error.tolist(),
                         "offset_std_error": g.offset_std_error.tolist(), "residual_rms_deg": g.residual_rms_deg,
                         "turns": g.turns},
                "intervals": [list(i) for i in self.calibration.intervals],
                "threshold_multiple": self.calibration.threshold_multiple}


def measurement_specs() -> tuple[MeasurementSpec, ...]:
    specs = [MeasurementSpec("imu.orientations", "count", "still orientations the fit used (the initial hold "
                             "included)", resolution=1)]
    for sensor, name, offset, unit, step in (("accel", "accelerometer", "zero_g_offset", "mg", 0.001),
                                             ("gyro", "gyro", "zero_rate_offset", "dps", 1e-5)):
        for a in AXES:
            specs += [MeasurementSpec(f"{sensor}.{offset}.{a}", unit, f"{name} {a.upper()}: offset at rest, "
                                      f"{unit}, sensor axes", resolution=0.01),
                      MeasurementSpec(f"{sensor}.sensitivity_error.{a}", "%", f"{name} {a.upper()}: sensitivity "
                                      "error, %", resolution=0.001),
                      MeasurementSpec(f"{sensor}.offset_uncertainty.{a}", unit, f"{name} {a.upper()}: the "
                                      f"offset's one-sigma uncertainty, {unit}", resolution=step),
                      MeasurementSpec(f"{sensor}.sensitivity_uncertainty.{a}", "%", f"{name} {a.upper()}: the "
                                      "sensitivity's one-sigma uncertainty, %", resolution=0.0001)]
        specs += [MeasurementSpec(f"{sensor}.cross_axis.{p}", "%", f"{name}: axis {p[0].upper()}'s response to "
                                  f"{p[1].upper()}, % of its own", resolution=0.001) for p in PAIRS]
    specs += [MeasurementSpec("gyro.axes_to_accel", "deg", "the angle between the gyro's axes and the "
                              "accelerometer's frame", resolution=0.001),
              MeasurementSpec("accel.residual_rms", "mg", "rms of |calibrated| − 1 g over the still orientations",
                              resolution=0.001),
              MeasurementSpec("gyro.residual_rms", "deg", "rms angle between gravity carried over each turn by the "
                              "calibrated gyro and the calibrated accelerometer's after it", resolution=0.0001)]
    return tuple(specs)


def own_axes(response: np.ndarray) -> np.ndarray:
    """The response K (raw / S = K · x) in the frame nearest the sensor's own axes: P of K = P · U (the left
    polar decomposition, P symmetric, U a rotation). The accelerometer's is symmetric already; the gyro's,
    stated in the accelerometer's frame, also holds the rotation U between the two sensors' axes, which is no
    cross-axis sensitivity of the gyro's (its angle is a measurement of its own)."""
    _, p = polar(response, side="left")  # scipy returns (U, P) on either side
    return p


def axes_angle_deg(response: np.ndarray) -> float:
    """The angle (deg) of U in K = P · U: how far the sensor's axes are turned from the frame K is stated in."""
    u, _ = polar(response, side="left")
    return float(np.degrees(np.arccos(np.clip((np.trace(u) - 1.0) / 2.0, -1.0, 1.0))))


def _figures(sensor: str, offset_name: str, matrix: np.ndarray, offset: np.ndarray, matrix_std: np.ndarray,
             offset_std: np.ndarray, nominal: float, unit_scale: float) -> dict[str, float]:
    """The datasheet terms of calibrated = matrix · raw + offset (``nominal`` counts per unit; ``unit_scale``
    turns the calibrated unit into the figure's: 1000 for g to mg)."""
    k = own_axes(np.linalg.inv(matrix) / nominal)
    diag = np.diag(k)
    rest = -np.linalg.solve(matrix, offset) / nominal * unit_scale
    values: dict[str, float] = {}
    for i, a in enumerate(AXES):
        values[f"{sensor}.{offset_name}.{a}"] = float(rest[i])
        values[f"{sensor}.sensitivity_error.{a}"] = float((diag[i] - 1.0) * 100.0)
        values[f"{sensor}.offset_uncertainty.{a}"] = float(offset_std[i] * unit_scale)
        values[f"{sensor}.sensitivity_uncertainty.{a}"] = float(matrix_std[i, i] / abs(matrix[i, i]) * 100.0)
    for p in PAIRS:
        i, j = AXES.index(p[0]), AXES.index(p[1])
        values[f"{sensor}.cross_axis.{p}"] = float(k[i, j] / diag[i] * 100.0)
    return values


def analyse(accel_counts: np.ndarray, gyro_counts: np.ndarray, rate_hz: float, init_s: float,
            accel_range_g: int = 2, gyro_range_dps: int = 250) -> ImuFigures:
    """The calibration of one capture: raw counts (n, 3) of each sensor, sensor frame, at ``rate_hz`` with no
    gap, beginning with ``init_s`` held still. Raises CalibrationRefused with the fit's one sentence."""
    lsb_per_g = ACCEL_SENSITIVITY_LSB_PER_G[accel_range_g]
    lsb_per_dps = GYRO_SENSITIVITY_LSB_PER_DPS[gyro_range_dps]
    try:
        cal = calibrate_imu(accel_counts, gyro_counts, rate_hz, init_s, window_s=WINDOW_S, min_static_s=MIN_STATIC_S,
                            lsb_per_g=lsb_per_g, lsb_per_dps=lsb_per_dps)
    except (NeverStillError, MultiPositionError, GyroFitError) as exc:
        raise CalibrationRefused(_sentence(exc)) from exc
    a, g = cal.accel, cal.gyro
    values = {"imu.orientations": float(a.orientations)}
    values.update(_figures("accel", "zero_g_offset", a.matrix, a.offset, a.matrix_std_error, a.offset_std_error,
                           lsb_per_g, 1000.0))
    values.update(_figures("gyro", "zero_rate_offset", g.matrix, g.offset, g.matrix_std_error, g.offset_std_error,
                           lsb_per_dps, 1.0))
    values["gyro.axes_to_accel"] = axes_angle_deg(np.linalg.inv(g.matrix) / lsb_per_dps)
    values["accel.residual_rms"] = float(a.residual_rms_g * 1000.0)
    values["gyro.residual_rms"] = float(g.residual_rms_deg)
    return ImuFigures(values, cal)


def _sentence(exc: Exception) -> str:
    text = str(exc)
    return text[:1].upper() + text[1:] + ("" if text.endswith(".") else ".")


def reanalyse(messages: dict[str, Any], path: Path) -> dict[str, float]:
    """The measurements again from the capture streamed back from the log. A run that ended before its fit
    has none: the KeyError lets re-analysis say so in its own sentence."""
    done = [e for e in messages["/procedure/event"] if e["event"] == "capture_done"]
    if not done:
        raise KeyError("no capture_done event: the run ended before its fit")
    fields = done[-1]["fields"]
    data = messages["/result"][-1]["data"]
    if "accel" not in data:
        raise KeyError("no fit: the run's calibration was refused")
    capture = data["capture"]
    accel, gyro = logged_capture(path, fields["first_sample_time"], fields["samples"])
    return analyse(accel, gyro, capture["sample_rate_hz"], fields["init_s"], capture["accel_range_g"],
                   capture["gyro_range_dps"]).values
