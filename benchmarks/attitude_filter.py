"""The MEKF's cost per step and the attitude study's error statistics (seed section 4).

    python benchmarks/attitude_filter.py [--duration 600] [--runs 50]

Prints the wall time of one filter step (propagation, and each kind of update) for a single filter and
per member of a batch, then the study's statistics for both TabletSat sensor sets over the Monte Carlo
runs: EKF and QUEST attitude errors, rate errors, the share inside ±3σ and the NEES against its band.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.analysis import rotations  # noqa: E402
from bench.analysis.mekf import GyroNoise, MultiplicativeEKF  # noqa: E402
from bench.simulation.attitude_study import StudyOptions, run  # noqa: E402
from bench.simulation.statistics import study_statistics  # noqa: E402

DEG = np.pi / 180


def time_per_call(fn, repeat: int) -> float:
    fn()
    t0 = time.perf_counter()
    for _ in range(repeat):
        fn()
    return (time.perf_counter() - t0) / repeat


def step_costs(batch: int, repeat: int) -> dict[str, float]:
    rng = np.random.default_rng(0)
    shape = () if batch == 1 else (batch,)
    q = rotations.normalize(rng.normal(size=shape + (4,)))
    ekf = MultiplicativeEKF(q, 0.0, np.eye(6) * 1e-6, GyroNoise(1e-5, 1e-7))
    gyro = rng.normal(0, 0.05, shape + (3,))
    sun = rotations.rotate(ekf.quaternion, [0.6, -0.64, 0.48])
    mag = rotations.rotate(ekf.quaternion, [20000.0, 3000.0, -40000.0])
    return {
        "propagate": time_per_call(lambda: ekf.propagate(gyro, 0.1), repeat),
        "sun update": time_per_call(lambda: ekf.update_vector(sun, [0.6, -0.64, 0.48], 0.1 * DEG), repeat),
        "field update": time_per_call(lambda: ekf.update_vector(mag, [20000.0, 3000.0, -40000.0], 250.0), repeat),
        "star tracker update": time_per_call(lambda: ekf.update_quaternion(ekf.quaternion, 0.001 * DEG), repeat),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=600.0, help="simulated seconds per study")
    parser.add_argument("--runs", type=int, default=50, help="Monte Carlo runs per sensor set")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print("MEKF cost per call (µs): single filter / per member of a batch of 50")
    single, batch = step_costs(1, 2000), step_costs(50, 400)
    for name in single:
        print(f"  {name:<20} {single[name] * 1e6:8.1f} / {batch[name] / 50 * 1e6:6.2f}")
    for suite in ("tabletsat", "tabletsat-no-star-tracker"):
        t0 = time.perf_counter()
        study = run(StudyOptions(duration_s=args.duration, suite=suite, runs=args.runs, seed=args.seed))
        s = study_statistics(study)
        elapsed = time.perf_counter() - t0
        print(f"\n{suite}: {args.runs} runs of {args.duration:g} s in {elapsed:.1f} s "
              f"({args.runs * args.duration / elapsed:.0f}× real time); settled after {s['settled_after_s']:g} s")
        print("  EKF attitude RMS x/y/z (°)     " + " / ".join(f"{v:.5f}" for v in s["ekf_attitude_rms_deg"]))
        print(f"  EKF attitude largest (°)       {s['ekf_attitude_max_deg']:.5f}")
        print(f"  EKF attitude inside ±3σ        {100 * s['ekf_attitude_within_3_sigma']:.2f} %")
        print("  EKF rate RMS x/y/z (°/s)       " + " / ".join(f"{v:.5f}" for v in s["ekf_rate_rms_deg_s"]))
        print(f"  EKF rate inside ±3σ            {100 * s['ekf_rate_within_3_sigma']:.2f} %")
        print("  QUEST attitude RMS x/y/z (°)   " + " / ".join(f"{v:.4f}" for v in s["quest_attitude_rms_deg"]))
        print(f"  QUEST inside its ±3σ           {100 * s['quest_attitude_within_3_sigma']:.2f} %")
        print("  final bias error RMS (°/s)     " + " / ".join(f"{v:.6f}" for v in s["final_bias_error_deg_s"]))
        lo, hi = s["nees_band_95"]
        print(f"  mean NEES {s['mean_nees']:.3f} (6 if consistent); steps with the runs' mean NEES inside "
              f"[{lo:.2f}, {hi:.2f}]: {100 * s['nees_steps_in_band']:.1f} %")


if __name__ == "__main__":
    main()
