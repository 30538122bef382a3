"""Recovery of the temperature coefficients over many seeds, through the CLI: issue 14's thermal accuracy figures.

    python benchmarks/thermal_accuracy.py [--seeds 20] [--setpoints -20,0,20,40,60] [--jobs 1] [--six-position]

Per seed, an emulated unit with temperature coefficients of its own is drawn (:func:`draw_unit`) and written as a
profile (tests/data/thermal_unit.toml with its three tempco keys replaced: its noise is issue 14's, N 0.01 °/s/√Hz,
B 0.004 °/s, K 2e-5 °/s/√s; accelerometer 300 µg/√Hz and 40 µg; magnetometer 0.3 µT), characterised by
`bench run thermal --emulate --auto --seed S --profile P` in a subprocess (default set points −20..60 °C in 10 °C
steps and back down: 17 captures), and the run's result.json and calibration.json compared with the drawn truth:

- the gyro polynomial's order per axis (issue 14: equal to the profile's in at least 18 of 20 seeds);
- the gyro residual after compensation (result.json's ``data.fit.gyro.<axis>.residual_rms``) against the noise
  floor 0.664·B, and against the scatter the noise alone gives the set points' means (their measured mean minus
  the true bias at their die temperature, its own mean taken off): a residual above that scatter means the
  polynomial left some of the temperature dependence in. Also the compensation error, the RMS over the set
  points of the fitted polynomial minus the true one (the constant taken off: c0 is the bias at 25 °C, which
  is the profile's ``bias_dps`` plus the flicker's slowest wander, not a temperature term);
- the accelerometer's and the magnetometer's tempcos (calibration.json ``temperature``), within ±10 %.

With ``--six-position`` each run takes the six-position calibration at every set point on the emulated automated
jig (`bench run thermal --six-position`), and each drawn unit's accelerometer also has a sensitivity tempco
(``scale_tempco_ppm_per_c``, ±(50..260) ppm/°C per axis: PS-MPU-9250A-01 table 2's ±0.026 %/°C class), which
one fixed pose reads into the up axis's offset tempco; the accelerometer's figures are then printed for the six
positions, for the fixed pose of the same runs (``data.fit.accel_fixed_pose``), and for the sensitivity tempco
(``data.fit.accel_scale``).

The drawn units: each gyro axis's order uniformly 0..3; every term up to it nonzero, with a swing |c_k|·40^k
(its size at ΔT = ±40 °C) log-uniform in 0.1..1 °/s and a random sign (the MPU-9250 Product Specification gives
only the ZRO's ±30 °/s over −40..85 °C; these are quieter parts, and the smallest still swings 30 times the
noise of a set point's mean); accelerometer tempcos ±(0.2..1.5) mg/°C (the specification's ±1.5 mg/°C class);
magnetometer tempcos ±(0.02..0.1) µT/°C.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
BASE_PROFILE = ROOT / "tests" / "data" / "thermal_unit.toml"
REFERENCE_C = 25.0
SWING_AT_C = 40.0  # a term's swing is its size at ΔT = ±40 °C
FLOOR_PER_B = 0.664  # IEEE Std 952: the Allan floor of bias instability B
GYRO_B_DPS = 0.004  # the base profile's gyro bias instability
TEMPCO_TOLERANCE = 0.10
AXES = "xyz"


@dataclass(frozen=True)
class Unit:
    """One drawn unit's truth, per axis of the sensor frame."""

    gyro_tempco: list[list[float]]  # per axis c1, c2, c3 (°/s/°C^k), ΔT = T_die − 25 °C
    accel_mg_per_c: list[float]
    mag_uT_per_c: list[float]
    accel_scale_ppm_per_c: list[float] | None = None  # the sensitivity's drift (--six-position's units only)

    @property
    def orders(self) -> list[int]:
        return [max([k + 1 for k, c in enumerate(row) if c != 0.0], default=0) for row in self.gyro_tempco]


def _signed(rng: np.random.Generator, low: float, high: float, log: bool = False) -> float:
    size = float(np.exp(rng.uniform(np.log(low), np.log(high))) if log else rng.uniform(low, high))
    return size if rng.random() < 0.5 else -size


def draw_unit(seed: int, scale: bool = False) -> Unit:
    """The unit of ``seed`` (its own generator, apart from the emulator's noise seed); with ``scale`` its
    accelerometer's sensitivity drifts too (drawn after the rest, so the other terms are the same unit's)."""
    rng = np.random.default_rng([seed, 14])
    gyro = []
    for _ in AXES:
        order = int(rng.integers(0, 4))
        gyro.append([_signed(rng, 0.1, 1.0, log=True) / SWING_AT_C ** k if k <= order else 0.0 for k in (1, 2, 3)])
    unit = Unit(gyro, [_signed(rng, 0.2, 1.5) for _ in AXES], [_signed(rng, 0.02, 0.1) for _ in AXES])
    if not scale:
        return unit
    return Unit(unit.gyro_tempco, unit.accel_mg_per_c, unit.mag_uT_per_c, [_signed(rng, 50.0, 260.0) for _ in AXES])


def _replace_once(text: str, pattern: str, value: str) -> str:
    new, count = re.subn(pattern, value, text, count=1, flags=re.DOTALL | re.MULTILINE)
    if count != 1:
        raise SystemExit(f"{BASE_PROFILE} has no line matching {pattern!r}: the benchmark's profile template moved")
    return new


def profile_text(unit: Unit) -> str:
    """The base profile with the unit's tempcos in place of its own."""
    text = BASE_PROFILE.read_text()
    rows = ", ".join("[" + ", ".join(f"{c:.9e}" for c in row) + "]" for row in unit.gyro_tempco)
    text = _replace_once(text, r"^bias_tempco_dps = \[\[.*?\]\]", f"bias_tempco_dps = [{rows}]")
    vector = "[" + ", ".join(f"{v:.9e}" for v in unit.accel_mg_per_c) + "]"
    line = f"offset_tempco_mg_per_c = {vector}"
    if unit.accel_scale_ppm_per_c is not None:
        line += "\nscale_tempco_ppm_per_c = [" + ", ".join(f"{v:.9e}" for v in unit.accel_scale_ppm_per_c) + "]"
    text = _replace_once(text, r"^offset_tempco_mg_per_c = \[[^\]]*\]", line)
    vector = "[" + ", ".join(f"{v:.9e}" for v in unit.mag_uT_per_c) + "]"
    return _replace_once(text, r"^offset_tempco_uT_per_c = \[[^\]]*\]", f"offset_tempco_uT_per_c = {vector}")


def run_seed(seed: int, out: Path, setpoints: str | None,
             six_position: bool = False) -> tuple[Unit, dict, dict, float]:
    """One `bench run thermal` of the unit of ``seed``: (truth, result.json, calibration.json, wall seconds)."""
    unit = draw_unit(seed, scale=six_position)
    where = out / f"seed{seed}"
    where.mkdir()
    profile = where / "unit.toml"
    profile.write_text(profile_text(unit))
    command = [sys.executable, "-m", "bench", "run", "thermal", "--emulate", "--auto", "--seed", str(seed),
               "--profile", str(profile), "--out", str(where / "runs")]
    if setpoints:
        command += [f"--setpoints={setpoints}"]  # one word: a value beginning with "-" is no flag
    if six_position:
        command += ["--six-position"]
    wall0 = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - wall0
    results = list((where / "runs").rglob("result.json"))
    if not results:
        raise SystemExit(f"seed {seed}: the run wrote no result.json (exit {done.returncode}): {done.stderr[-500:]}")
    run_dir = results[0].parent
    return unit, json.loads(results[0].read_text()), json.loads((run_dir / "calibration.json").read_text()), wall


def _true_drift(row: list[float], die_c: np.ndarray) -> np.ndarray:
    dt = die_c - REFERENCE_C
    return sum(c * dt ** (k + 1) for k, c in enumerate(row))


def gyro_figures(unit: Unit, result: dict) -> list[dict]:
    """Per axis: true and fitted order, residual, the noise-only scatter and the compensation error (°/s)."""
    points = result["data"]["setpoints"]
    die_c = np.array([p["die_c"] for p in points])
    figures = []
    for i, axis in enumerate(AXES):
        fit = result["data"]["fit"]["gyro"][axis]
        measured = np.array([p["gyro_dps"][i] for p in points])
        truth = _true_drift(unit.gyro_tempco[i], die_c)
        noise = measured - truth
        fitted = np.polyval(np.asarray(fit["coefficients"])[::-1], die_c - REFERENCE_C)
        error = fitted - truth
        figures.append({"true_order": unit.orders[i], "order": fit["order"], "residual": fit["residual_rms"],
                        "scatter": float(np.std(noise)), "error": float(np.std(error))})
    return figures


def tempco_ratios(unit: Unit, calibration: dict) -> dict[str, list[float]]:
    section = calibration["temperature"]
    return {"accel": [f / t for f, t in zip(section["accel_offset_mg_per_c"], unit.accel_mg_per_c, strict=True)],
            "mag": [f / t for f, t in zip(section["mag_offset_uT_per_c"], unit.mag_uT_per_c, strict=True)]}


def _ratio_line(name: str, unit_name: str, ratio: np.ndarray) -> str:
    return (f"{name} ({unit_name}): found/true median {np.median(ratio):.4f}, range {ratio.min():.4f}.."
            f"{ratio.max():.4f}, {np.mean(np.abs(ratio - 1) <= TEMPCO_TOLERANCE):.0%} within ±10 %")


def six_position_summary(rows: list[tuple[Unit, dict, dict, float]]) -> None:
    """The accelerometer from six positions, against the one pose of the same runs, and the sensitivity's drift."""
    fixed, fixed_error, scale, error = [], [], [], []
    for unit, result, cal, _ in rows:
        fit = result["data"]["fit"]
        one_pose = [fit["accel_fixed_pose"][a]["slope_mg_per_c"] for a in AXES]
        fixed += [f / t for f, t in zip(one_pose, unit.accel_mg_per_c, strict=True)]
        fixed_error += [f - t for f, t in zip(one_pose, unit.accel_mg_per_c, strict=True)]
        scale += [fit["accel_scale"][a]["slope_ppm_per_c"] / t for a, t in zip(AXES, unit.accel_scale_ppm_per_c,
                                                                               strict=True)]
        error += [f - t for f, t in zip(cal["temperature"]["accel_offset_mg_per_c"], unit.accel_mg_per_c,
                                        strict=True)]
    error = np.abs(np.array(error))
    print(f"  six positions: |found − true| accel tempco median {np.median(error):.4f} mg/°C, largest "
          f"{error.max():.4f} mg/°C")
    fixed_error = np.abs(np.array(fixed_error))
    print("  " + _ratio_line("one fixed pose, same runs: accel tempco", "mg/°C", np.array(fixed)) +
          f"; |found − true| median {np.median(fixed_error):.4f}, largest {fixed_error.max():.4f} mg/°C")
    print("  " + _ratio_line("accel sensitivity tempco, six positions", "ppm/°C", np.array(scale)))


def summary(rows: list[tuple[Unit, dict, dict, float]]) -> None:
    gyro = [gyro_figures(unit, result) for unit, result, _, _ in rows]
    seeds_right = sum(all(a["order"] == a["true_order"] for a in axes) for axes in gyro)
    flat = [a for axes in gyro for a in axes]
    print(f"gyro polynomial order equal to the profile's: {seeds_right} of {len(rows)} seeds (all three axes), "
          f"{sum(a['order'] == a['true_order'] for a in flat)} of {len(flat)} axes")
    for a in flat:
        if a["order"] != a["true_order"]:
            print(f"  missed: true order {a['true_order']}, fitted {a['order']} "
                  f"(residual {a['residual'] * 1e3:.2f} m°/s)")
    floor = FLOOR_PER_B * GYRO_B_DPS
    residual = np.array([a["residual"] for a in flat])
    scatter = np.array([a["scatter"] for a in flat])
    error = np.array([a["error"] for a in flat])
    print(f"gyro residual after compensation: median {np.median(residual) * 1e3:.2f} m°/s, largest "
          f"{residual.max() * 1e3:.2f}; the noise floor 0.664·B = {floor * 1e3:.2f} m°/s: "
          f"{np.mean(residual < floor):.0%} of axes below it")
    print(f"  the noise-only scatter of the set points' means: median {np.median(scatter) * 1e3:.2f} m°/s; "
          f"residual at or below it in {np.mean(residual <= scatter * (1 + 1e-9)):.0%} of axes")
    print(f"  compensation error (fitted − true polynomial, RMS over the set points): median "
          f"{np.median(error) * 1e3:.2f} m°/s, largest {error.max() * 1e3:.2f}; "
          f"{np.mean(error < floor):.0%} of axes below the noise floor")
    for sensor, unit_name in (("accel", "mg/°C"), ("mag", "µT/°C")):
        ratio = np.array([r for unit, _, cal, _ in rows for r in tempco_ratios(unit, cal)[sensor]])
        print(_ratio_line(f"{sensor} tempco", unit_name, ratio))
        if sensor == "accel" and rows[0][0].accel_scale_ppm_per_c is not None:
            six_position_summary(rows)
    walls = [w for *_, w in rows]
    print(f"({len(rows)} runs, {np.median(walls):.0f} s of wall time each, median)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--setpoints", help="as `bench run thermal --setpoints` (default its own: −20..60 °C)")
    parser.add_argument("--jobs", type=int, default=1, help="runs at once (each is one process)")
    parser.add_argument("--six-position", action="store_true", help="the automated jig's route: six positions at "
                        "every set point, on units whose accelerometer sensitivity drifts too")
    args = parser.parse_args()
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    with tempfile.TemporaryDirectory() as out, ThreadPoolExecutor(max(1, args.jobs)) as pool:
        rows = list(pool.map(lambda s: run_seed(s, Path(out), args.setpoints, args.six_position), seeds))
    route = " --six-position" if args.six_position else ""
    print(f"thermal: {len(rows)} emulated units through `bench run thermal --emulate --auto{route}`, set points "
          f"{args.setpoints or 'the default (-20..60 °C by 10, and back down)'}")
    summary(rows)


if __name__ == "__main__":
    main()
