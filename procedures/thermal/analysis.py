"""The thermal analysis, once: the set points' captured means in, the fits and the measurements out.

:func:`analyse` is pure. The live run calls it on the means of the captures it took; :func:`reanalyse` calls it
on the same means read back from the log's ``setpoint_done`` events (``bench log reanalyze``), so the two
cannot drift apart. Per axis of the sensor frame:

- gyro bias (°/s) against the die temperature (the unit's TEMP_OUT, °C): a polynomial of cross-validated order
  ≤ 3 in ΔT = T − 25 °C (:func:`bench.analysis.thermal_fit.fit_bias_polynomial`);
- accelerometer zero-g offset (mg), the mean minus the fixed pose's expected gravity, linear in ΔT; with an
  automated jig, the zero-g offsets of the six-position calibration at each set point instead (one pose cannot
  tell the up axis's sensitivity drift from its offset drift; six positions can), and the sensitivity's
  drift beside them in ``data.fit.accel_scale`` (ppm/°C of the sensitivity at 25 °C; reported, not a
  measurement: a fixed-pose run cannot have it, and both routes judge the same measurements). The fixed
  pose's figures are then kept in ``data.fit.accel_fixed_pose`` for comparison;
- magnetometer reading (µT) in the fixed pose, linear in ΔT: the unknown field inside the chamber is constant
  and falls into the intercept, so the slope is the offset's tempco.

The residual after compensation is the RMS of what the fit leaves; the hysteresis the largest up − down
difference at the same temperature (:func:`bench.analysis.thermal_fit.hysteresis`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bench.analysis.six_position import fit as fit_six_positions
from bench.analysis.six_position import position_residuals_mg, sensor_figures
from bench.analysis.thermal_fit import fit_bias_polynomial, fit_linear_tempco, hysteresis
from bench.log.values import LogValueError

AXES = "xyz"
REFERENCE_C = 25.0
MG_PER_G = 1000.0
MIN_POINTS = 3
PPM_PER_PCT = 1e4


@dataclass(frozen=True)
class ThermalAnalysis:
    values: dict[str, float]  # the measurements, by name
    fit: dict[str, Any]  # result.json's data.fit: coefficients with their standard errors, orders, residuals
    section: dict[str, Any]  # calibration.json's "temperature" section, the keys exactly


def _columns(points: list[dict[str, Any]], key: str) -> np.ndarray:
    return np.array([p[key] for p in points], dtype=float)


def _hysteresis(temperature: np.ndarray, values: np.ndarray, up: np.ndarray) -> float:
    """The hysteresis, or nan when the plan has no way down to compare (a passive warm-up): not a number, it
    fails its limit rather than pass as zero."""
    if (~up).sum() < 1 or up.sum() < 2:
        return float("nan")
    try:
        return hysteresis(temperature, values, up)
    except ValueError:  # no point of the way down within the way up's temperatures: nothing to compare
        return float("nan")


def _linear(name: str, unit_key: str, temperature: np.ndarray, values: np.ndarray,
            up: np.ndarray, quantity: str = "offset") -> tuple[dict[str, float], dict[str, Any]]:
    measured, fits = {}, {}
    for i, axis in enumerate(AXES):
        fit = fit_linear_tempco(temperature, values[:, i], REFERENCE_C)
        measured[f"{name}.{quantity}_tempco.{axis}"] = fit.slope
        measured[f"{name}.{quantity}_residual.{axis}"] = fit.residual_rms
        measured[f"{name}.{quantity}_hysteresis.{axis}"] = _hysteresis(temperature, values[:, i], up)
        fits[axis] = {f"slope_{unit_key}": fit.slope, "slope_sigma": fit.slope_sigma,
                      "intercept": fit.intercept, "intercept_sigma": fit.intercept_sigma,
                      "residual_rms": fit.residual_rms}
    return measured, fits


def _gyro(temperature: np.ndarray, bias: np.ndarray,
          up: np.ndarray) -> tuple[dict[str, float], dict[str, Any], list[list[float]]]:
    measured, fits, rows = {}, {}, []
    for i, axis in enumerate(AXES):
        fit = fit_bias_polynomial(temperature, bias[:, i], REFERENCE_C)
        for k in range(4):
            measured[f"gyro.bias_c{k}.{axis}"] = float(fit.coefficients[k])
        measured[f"gyro.bias_residual.{axis}"] = fit.residual_rms
        measured[f"gyro.bias_hysteresis.{axis}"] = _hysteresis(temperature, bias[:, i], up)
        fits[axis] = {"order": fit.order, "coefficients": fit.coefficients.tolist(),
                      "standard_errors": fit.standard_errors.tolist(), "residual_rms": fit.residual_rms,
                      "cv_scores": fit.cv_scores.tolist()}
        rows.append([float(c) for c in fit.coefficients])
    return measured, fits, rows


def six_position_result(positions: list[dict[str, Any]], lsb_per_g: float) -> dict[str, Any]:
    """The seed's six-position calibration of one set point's positions (each with its mean raw ``accel_counts``
    and ``expected_g``): the zero-g offsets (mg), the sensitivity errors (% of nominal) and the largest position
    residual (mg)."""
    counts = np.array([q["accel_counts"] for q in positions], dtype=float)
    expected = np.array([q["expected_g"] for q in positions], dtype=float)
    calibration = fit_six_positions(counts, expected)
    figures = sensor_figures(calibration, lsb_per_g)
    return {"zero_g_offset_mg": figures.zero_g_offset_mg.tolist(),
            "sensitivity_error_pct": figures.sensitivity_error_pct.tolist(),
            "max_position_residual_mg": float(position_residuals_mg(calibration, counts, expected).max())}


def _route(points: list[dict[str, Any]]) -> bool:
    """True when every set point has its six-position round; a mixture is no run this procedure makes."""
    rounds = [p.get("six_position") is not None for p in points]
    if any(rounds) and not all(rounds):
        raise ValueError("some set points have a six-position round and some have not: the accelerometer's "
                         "offsets cannot be fitted from a mixture")
    return all(rounds)


def _six_position_accel(points: list[dict[str, Any]], up: np.ndarray) -> tuple[dict[str, float], dict[str, Any]]:
    """The zero-g offsets' and the sensitivities' tempcos from the six positions of each set point, against
    the die's mean temperature over the round. The sensitivity's slope is relative to its value at 25 °C
    (ppm/°C), as the datasheet's "Sensitivity Change vs. Temperature" is."""
    rounds = [p["six_position"] for p in points]
    results = [six_position_result(r["positions"], r["lsb_per_g"]) for r in rounds]
    temperature = np.array([r["die_c"] for r in rounds], dtype=float)
    offsets = np.array([r["zero_g_offset_mg"] for r in results])
    values, fits = _linear("accel", "mg_per_c", temperature, offsets, up)
    sensitivity_ppm = np.array([r["sensitivity_error_pct"] for r in results]) * PPM_PER_PCT  # of nominal
    _, scale_fits = _linear("accel", "ppm_per_c", temperature, sensitivity_ppm, up, quantity="scale")
    for axis in AXES:
        f = scale_fits[axis]
        relative = 1.0 + f["intercept"] * 1e-6  # the sensitivity at 25 °C, in nominals
        f["slope_ppm_per_c"] /= relative
        f["slope_sigma"] /= relative
    return values, {"accel": fits, "accel_scale": scale_fits}


def analyse(points: list[dict[str, Any]]) -> ThermalAnalysis:
    """The fits of the captured set points (each with ``die_c``, ``leg``, ``gyro_dps``, ``accel_g``,
    ``expected_g``, ``mag_uT``, and ``six_position`` when an automated jig took the six positions)."""
    if len(points) < MIN_POINTS:
        raise ValueError(f"the thermal fits need at least {MIN_POINTS} set points, not {len(points)}")
    temperature = _columns(points, "die_c")
    up = np.array([p["leg"] != "down" for p in points])
    gyro_values, gyro_fits, rows = _gyro(temperature, _columns(points, "gyro_dps"), up)
    accel_mg = (_columns(points, "accel_g") - _columns(points, "expected_g")) * MG_PER_G
    accel_values, accel_fits = _linear("accel", "mg_per_c", temperature, accel_mg, up)
    extra: dict[str, Any] = {}
    if _route(points):
        extra["accel_fixed_pose"] = accel_fits
        accel_values, six = _six_position_accel(points, up)
        accel_fits, extra["accel_scale"] = six["accel"], six["accel_scale"]
        extra["accel_route"] = "six-position"
    mag_values, mag_fits = _linear("mag", "uT_per_c", temperature, _columns(points, "mag_uT"), up)
    values = {**gyro_values, **accel_values, **mag_values,
              "thermal.die_span": float(temperature.max() - temperature.min())}
    section = {"reference_c": REFERENCE_C, "gyro_bias_dps": rows,
               "accel_offset_mg_per_c": [accel_fits[a]["slope_mg_per_c"] for a in AXES],
               "mag_offset_uT_per_c": [mag_fits[a]["slope_uT_per_c"] for a in AXES],
               "accel_offset_mg": [accel_fits[a]["intercept"] for a in AXES]}
    fit = {"reference_c": REFERENCE_C, "gyro": gyro_fits, "accel": accel_fits, "mag": mag_fits, **extra}
    return ThermalAnalysis(values, fit, section)


def logged_points(messages: dict[str, list[dict[str, Any]]], path: Path) -> list[dict[str, Any]]:
    """The set points' means as the run logged them, one ``setpoint_done`` event each (checked by log_specs)."""
    points = [m["fields"] for m in messages.get("/procedure/event", []) if m.get("event") == "setpoint_done"]
    if len(points) < MIN_POINTS:
        raise LogValueError(f"{path}: the log holds {len(points)} completed set points, too few to fit "
                            f"(at least {MIN_POINTS})")
    return points


def reanalyse(messages: dict[str, list[dict[str, Any]]], path: Path) -> dict[str, float]:
    return analyse(logged_points(messages, path)).values
