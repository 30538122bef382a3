"""Wahba solvers: agreement with scipy and time per epoch against a Python loop over scipy's align_vectors.

    python benchmarks/wahba_speed.py [--epochs 100000]

Target: the batch solvers at least 30 times faster per epoch than the scipy loop, on two-vector epochs,
single-threaded (run with OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 for a single thread).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.analysis.wahba import solve  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--epochs", type=int, default=100_000)
    parser.add_argument("--scipy-epochs", type=int, default=5_000, help="epochs timed in the scipy loop")
    parser.add_argument("--repeat", type=int, default=3, help="timed runs per method (the best is shown)")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    rots = Rotation.random(args.epochs, random_state=1)
    reference = rng.normal(size=(args.epochs, 2, 3))
    body = np.einsum("kij,knj->kni", rots.as_matrix(), reference) + rng.normal(0, 0.01, (args.epochs, 2, 3))
    b = body / np.linalg.norm(body, axis=-1, keepdims=True)
    r = reference / np.linalg.norm(reference, axis=-1, keepdims=True)
    n = min(args.scipy_epochs, args.epochs)
    scipy_times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        scipy_matrices = np.array([Rotation.align_vectors(b[i], r[i])[0].as_matrix() for i in range(n)])
        scipy_times.append(time.perf_counter() - t0)
    scipy_us = min(scipy_times) / n * 1e6
    print(f"scipy align_vectors loop: {scipy_us:.1f} µs per epoch ({n} epochs)")
    for method in ("triad", "q-method", "quest", "svd"):
        times = []
        for _ in range(args.repeat):  # the best of a few runs: the machine's other load only ever adds
            t0 = time.perf_counter()
            sol = solve(body, reference, method=method)
            times.append(time.perf_counter() - t0)
        us = min(times) / args.epochs * 1e6
        err = np.linalg.norm(Rotation.from_matrix(np.swapaxes(sol.matrix[:n], -1, -2) @ scipy_matrices)
                             .as_rotvec(), axis=-1)
        print(f"{method:<9} {us:7.2f} µs per epoch, {scipy_us / us:6.0f}x the scipy loop (target >= 30x); "
              f"largest difference from scipy {err.max():.1e} rad, median {np.median(err):.1e}")


if __name__ == "__main__":
    main()
