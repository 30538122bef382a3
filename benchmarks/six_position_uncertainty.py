"""Whether six-position's stated standard errors are honest: its errors against the truth, in stated σ.

Runs the emulated six-position calibration (`--emulate --auto`, the default unit, a square jig) over many
seeds and divides each of the 12 parameters' error against the profile's truth by the σ the run states
(data.calibration.matrix_std_error / offset_std_error). The truth follows the profile's error model
(fixtures/profiles/README.md): raw = S · (gain · f + offset), so matrix = (S · gain)⁻¹ and offset =
−gain⁻¹ · offset. Honest σ give a spread of these ratios near 1. Beside it, from the same captures, the
spread the standard errors of the samples taken as independent (before session 21) would give: the
emulated noise passes a one-pole DLPF at 44.8 Hz and 1 kHz, so that spread is about √(1000/44.8) ≈ 4.7.

    python benchmarks/six_position_uncertainty.py [--seeds 40] [--capture-seconds 2]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import procedures  # noqa: E402
from bench.run.runner import execute  # noqa: E402
from bench.run.session import emulated_setup  # noqa: E402
from fixtures import DEFAULT_PROFILE  # noqa: E402
from fixtures.profile import load_profile  # noqa: E402
from procedures.six_position.descriptor import SixPositionOptions  # noqa: E402


def independent_std(raw: np.ndarray, expected: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(4, 3) standard errors with every sample independent: diag((wᵀw)⁻¹) times the residual variance."""
    w = np.hstack([raw, np.ones((len(raw), 1))])
    residual = expected - w @ x
    return np.sqrt(np.outer(np.diag(np.linalg.inv(w.T @ w)), (residual ** 2).sum(axis=0) / (len(raw) - 4)))


def one_run(out: Path, seed: int, capture_seconds: float, truth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(errors / stated σ, errors / independent σ), each (12,): the matrix's 9 then the offsets' 3."""
    setup, _ = emulated_setup(procedures.get("six-position"), load_profile(DEFAULT_PROFILE), out, seed=seed,
                              options=SixPositionOptions(capture_seconds=capture_seconds))
    result = execute(setup)
    cal = result.result["data"]["calibration"]
    fitted = np.concatenate([np.ravel(cal["matrix"]), cal["offset"]])
    stated = np.concatenate([np.ravel(cal["matrix_std_error"]), cal["offset_std_error"]])
    captures = setup.procedure.captures
    raw = np.vstack([c.samples.accel_counts for c in captures]).astype(float)
    expected = np.vstack([np.tile(c.position.expected_g, (len(c.samples.accel_counts), 1)) for c in captures])
    x = np.vstack([np.array(cal["matrix"]).T, cal["offset"]])
    naive = independent_std(raw, expected, x)
    naive = np.concatenate([naive[:3].T.ravel(), naive[3]])
    return (fitted - truth) / stated, (fitted - truth) / naive


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=40)
    parser.add_argument("--capture-seconds", type=float, default=2.0)
    args = parser.parse_args()
    accel = load_profile(DEFAULT_PROFILE).imu.accel
    truth = np.concatenate([np.linalg.inv(16384.0 * accel.gain).ravel(), -np.linalg.solve(accel.gain, accel.offset)])
    stated, naive = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.seeds):
            z, z_naive = one_run(Path(tmp) / str(seed), seed, args.capture_seconds, truth)
            stated.append(z)
            naive.append(z_naive)
    stated, naive = np.array(stated), np.array(naive)
    print(f"{args.seeds} emulated six-position runs, {args.capture_seconds:g} s per position, default unit")
    print("spread (RMS) of error / σ      matrix (9)   offsets (3)   all 12")
    for label, z in (("stated by the run", stated), ("samples as independent", naive)):
        print(f"  {label:<28} {np.sqrt(np.mean(z[:, :9] ** 2)):10.2f} {np.sqrt(np.mean(z[:, 9:] ** 2)):12.2f} "
              f"{np.sqrt(np.mean(z ** 2)):9.2f}")
    print(f"  |error| > 3 stated σ: {int(np.sum(np.abs(stated) > 3))} of {stated.size}")


if __name__ == "__main__":
    main()
