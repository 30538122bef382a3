"""The noise analysis, once: a capture's raw counts in, the Allan deviations, the fitted terms and the
measurements out.

The counts go through one :class:`CaptureAllan` (a :class:`bench.analysis.allan_stream.StreamingAllan` of
the six axes, gyro then accelerometer), which keeps none of them: the live run feeds it each block it
accepts; :func:`reanalyse` (``bench log reanalyze``) streams the same counts back from the log into
another, and since the accumulator's sums do not depend on how the samples were handed in, the two cannot
drift apart. :func:`analyse` is the same on counts already in memory. It works from counts (integers, exact
in the log and in the accumulator's phase) and the full-scale ranges, never from the scaled floats.

Units: the gyro in °/s (N in (°/s)/√Hz, B in °/s, K in (°/s)/√s), the accelerometer in g inside the fit and µg
in every figure it gives out (velocity random walk in µg/√Hz, B in µg).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from bench.analysis.allan import AllanDeviation
from bench.analysis.allan_stream import StreamingAllan
from bench.analysis.noise_fit import NoiseTerms, fit_noise_terms
from bench.analysis.six_position import AXES
from drivers.mpu9250_registers import (
    ACCEL_SENSITIVITY_LSB_PER_G,
    GYRO_SENSITIVITY_LSB_PER_DPS,
    accel_bandwidth_hz,
    gyro_bandwidth_hz,
)
from procedures.noise.logged_samples import stream_logged_capture

UG_PER_G = 1e6


@dataclass(frozen=True)
class SensorNoise:
    """One sensor's Allan deviation and the terms fitted to each axis, in the units :data:`SENSORS` names."""

    adev: AllanDeviation
    terms: list[NoiseTerms]


@dataclass(frozen=True)
class NoiseAnalysis:
    gyro: SensorNoise  # °/s
    accel: SensorNoise  # µg
    values: dict[str, float]  # the measurements, by name

    def calibration_section(self) -> dict[str, Any]:
        """calibration.json's "noise" section, with the issue's keys exactly (per axis x, y, z)."""
        gyro = {"angle_random_walk_dps_per_rthz": [t.angle_random_walk for t in self.gyro.terms],
                "bias_instability_dps": [t.bias_instability for t in self.gyro.terms],
                "rate_random_walk_dps_per_s_rthz": [t.rate_random_walk for t in self.gyro.terms]}
        if any(t.rate_random_walk_is_upper_bound for t in self.gyro.terms):
            gyro["rate_random_walk_is_upper_bound"] = True
            gyro["rate_random_walk_upper_bound_axes"] = [t.rate_random_walk_is_upper_bound for t in self.gyro.terms]
        accel = {"velocity_random_walk_ug_per_rthz": [t.angle_random_walk for t in self.accel.terms],
                 "bias_instability_ug": [t.bias_instability for t in self.accel.terms]}
        for figures, sensor in ((gyro, self.gyro), (accel, self.accel)):  # beside the keys, as K's flag
            if any(t.bias_instability_is_upper_bound for t in sensor.terms):
                figures["bias_instability_is_upper_bound"] = True
                figures["bias_instability_upper_bound_axes"] = [t.bias_instability_is_upper_bound
                                                                for t in sensor.terms]
        return {"gyro": gyro, "accel": accel}

    def allan_data(self) -> dict[str, Any]:
        """result.json's ``data.allan``: per sensor and axis the τ values, the deviations and their bounds, and
        the phase stride each estimate used (1: every overlapping difference; see bench/analysis/allan_stream)."""
        return {name: {"unit": unit, "axes": {axis: {"tau_s": sensor.adev.tau_s.tolist(),
                                                     "adev": sensor.adev.adev[:, i].tolist(),
                                                     "lower": sensor.adev.lower[:, i].tolist(),
                                                     "upper": sensor.adev.upper[:, i].tolist(),
                                                     "stride": _strides(sensor.adev)}
                                              for i, axis in enumerate(AXES)}}
                for name, unit, sensor in (("gyro", "dps", self.gyro), ("accel", "ug", self.accel))}

    def terms_data(self) -> dict[str, Any]:
        """The fitted terms with their 1σ, per sensor and axis (the report's table and the plot's lines)."""
        return {name: {axis: _terms_dict(t) for axis, t in zip(AXES, sensor.terms, strict=True)}
                for name, sensor in (("gyro", self.gyro), ("accel", self.accel))}


def _strides(adev: AllanDeviation) -> list[int]:
    return [int(d) for d in (adev.stride if adev.stride is not None else np.ones(adev.tau_s.shape))]


def _terms_dict(t: NoiseTerms) -> dict[str, Any]:
    return {"random_walk": t.angle_random_walk, "random_walk_sigma": t.angle_random_walk_sigma,
            "bias_instability": t.bias_instability, "bias_instability_sigma": t.bias_instability_sigma,
            "floor_tau_s": t.floor_tau_s, "rate_random_walk": t.rate_random_walk,
            "rate_random_walk_sigma": t.rate_random_walk_sigma,
            "rate_random_walk_is_upper_bound": bool(t.rate_random_walk_is_upper_bound),
            "bias_instability_is_upper_bound": bool(t.bias_instability_is_upper_bound)}


@dataclass(frozen=True)
class ImuSettings:
    """What the analysis needs of the IMU's configuration (as ``data.capture`` logs it)."""

    sample_rate_hz: float
    gyro_range_dps: int
    accel_range_g: int
    dlpf_cfg: int
    accel_dlpf_cfg: int


class CaptureAllan:
    """The Allan deviation of one still capture of ``samples`` samples, fed block by block (memory independent
    of the capture's length; see :mod:`bench.analysis.allan_stream`)."""

    def __init__(self, samples: int, settings: ImuSettings):
        self.settings = settings
        self.allan = StreamingAllan(samples, settings.sample_rate_hz, 6)

    def add(self, gyro_counts: np.ndarray, accel_counts: np.ndarray) -> None:
        """Counts (k, 3) of each sensor, sensor frame, the next k samples with no gap."""
        self.allan.add(np.concatenate([gyro_counts, accel_counts], axis=1))

    def analyse(self) -> NoiseAnalysis:
        s = self.settings
        scale = np.array([1.0 / GYRO_SENSITIVITY_LSB_PER_DPS[s.gyro_range_dps]] * 3
                         + [UG_PER_G / ACCEL_SENSITIVITY_LSB_PER_G[s.accel_range_g]] * 3)
        both = self.allan.result(scale)
        duration_s = both.n_samples / s.sample_rate_hz
        gyro = _sensor(_axes(both, slice(0, 3)), s.sample_rate_hz, duration_s, gyro_bandwidth_hz(s.dlpf_cfg, 0))
        accel = _sensor(_axes(both, slice(3, 6)), s.sample_rate_hz, duration_s,
                        accel_bandwidth_hz(s.accel_dlpf_cfg, 0))
        return NoiseAnalysis(gyro, accel, measurement_values(gyro, accel))


def _axes(adev: AllanDeviation, columns: slice) -> AllanDeviation:
    return replace(adev, adev=adev.adev[:, columns], lower=adev.lower[:, columns], upper=adev.upper[:, columns],
                   edf=adev.edf[:, columns], alpha=adev.alpha[:, columns])


def _sensor(adev: AllanDeviation, sample_rate_hz: float, duration_s: float, bandwidth_hz: float) -> SensorNoise:
    """The sensor's terms; the DLPF's bandwidth keeps its memory out of the fit (a filter wider than half the
    sample rate leaves no memory a sample apart, so none is named then)."""
    filter_hz = bandwidth_hz if bandwidth_hz < sample_rate_hz / 2 else None
    return SensorNoise(adev, fit_noise_terms(adev, duration_s, filter_hz))


def measurement_values(gyro: SensorNoise, accel: SensorNoise) -> dict[str, float]:
    values: dict[str, float] = {}
    for i, axis in enumerate(AXES):
        g, a = gyro.terms[i], accel.terms[i]
        values[f"gyro.angle_random_walk.{axis}"] = float(g.angle_random_walk)
        values[f"gyro.bias_instability.{axis}"] = float(g.bias_instability)
        values[f"gyro.rate_random_walk.{axis}"] = float(g.rate_random_walk)
        values[f"accel.velocity_random_walk.{axis}"] = float(a.angle_random_walk)
        values[f"accel.bias_instability.{axis}"] = float(a.bias_instability)
    return values


def analyse(gyro_counts: np.ndarray, accel_counts: np.ndarray, sample_rate_hz: float, gyro_range_dps: int,
            accel_range_g: int, dlpf_cfg: int, accel_dlpf_cfg: int) -> NoiseAnalysis:
    """The analysis of one still capture: counts (n, 3) of each sensor, sensor frame, at ``sample_rate_hz``
    with no gap (a capture that lost samples is restarted, never analysed), at the given full-scale ranges."""
    capture = CaptureAllan(len(gyro_counts), ImuSettings(sample_rate_hz, gyro_range_dps, accel_range_g, dlpf_cfg,
                                                         accel_dlpf_cfg))
    capture.add(np.asarray(gyro_counts), np.asarray(accel_counts))
    return capture.analyse()


def reanalyse(messages: dict[str, Any], path: Path) -> dict[str, float]:
    """The measurements again from the capture the run accepted, streamed back from the log. A run that ended
    before a capture was accepted has none: the KeyError lets re-analysis say so in its own sentence (a run
    that ended ERROR logged no measurement to compare)."""
    return logged_analysis(messages, path).values


def logged_analysis(messages: dict[str, Any], path: Path):
    """The analysis of the capture the run accepted, streamed back from the log at ``path`` (``messages`` its
    /procedure/event and /result messages); KeyError when no capture was accepted."""
    done = [e for e in messages["/procedure/event"] if e["event"] == "capture_done"]
    if not done:
        raise KeyError("no capture_done event: no capture was accepted")
    c = messages["/result"][-1]["data"]["capture"]
    fields = done[-1]["fields"]
    settings = ImuSettings(c["sample_rate_hz"], c["gyro_range_dps"], c["accel_range_g"], c["dlpf_cfg"],
                           c["accel_dlpf_cfg"])
    captures: list[CaptureAllan] = []
    stream_logged_capture(path, fields["first_sample_time"], fields["samples"],
                          lambda: captures.append(CaptureAllan(fields["samples"], settings)),
                          lambda gyro, accel: captures[-1].add(gyro, accel))
    return captures[-1].analyse()
