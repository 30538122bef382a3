"""Angular error statistics of the emulated sun-vector test, uncalibrated and calibrated.

For each seed: one run with nominal face responsivities and --calibrate-faces,
then one run (another seed) with the responsivities it fitted. Prints the RMS
and largest lamp error over all lamps and seeds for both, for the default
profile and for one whose faces are off by up to ±15 %, and the wall time of
one emulated run.

    python benchmarks/sun_vector_accuracy.py [--seeds 10]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import procedures  # noqa: E402
from bench.run.runner import execute  # noqa: E402
from bench.run.session import emulated_setup  # noqa: E402
from fixtures import PROFILES_DIR  # noqa: E402
from fixtures.profile import load_profile  # noqa: E402
from procedures.sun_vector.descriptor import SunVectorOptions  # noqa: E402


def lamp_errors(result) -> list[float]:
    return [lamp["error_deg"] for lamp in result.record.data["lamps"] if lamp["error_deg"] is not None]


def run(profile, out: Path, seed: int, options: SunVectorOptions):
    setup, _ = emulated_setup(procedures.get("sun-vector"), profile, out, seed=seed, options=options)
    wall0 = time.perf_counter()
    result = execute(setup)
    return result, time.perf_counter() - wall0


def study(name: str, seeds: int, out: Path) -> None:
    profile = load_profile(PROFILES_DIR / name)
    uncalibrated, calibrated, walls = [], [], []
    for seed in range(seeds):
        first, wall = run(profile, out, seed, SunVectorOptions(calibrate_faces=True))
        walls.append(wall)
        uncalibrated += lamp_errors(first)
        second, wall = run(profile, out, 1000 + seed,
                           SunVectorOptions(calibration=(first.run_dir / "calibration.json",)))
        walls.append(wall)
        calibrated += lamp_errors(second)
    for label, errors in (("uncalibrated", uncalibrated), ("calibrated", calibrated)):
        e = np.array(errors)
        print(f"{name:<20} {label:<13} RMS {np.sqrt(np.mean(e ** 2)):7.3f}°  max {e.max():7.3f}°  "
              f"({len(e)} lamp estimates over {seeds} seeds)")
    print(f"{name:<20} wall time per emulated run: {np.mean(walls):.2f} s (reports included)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for name in ("default.toml", "uneven_faces.toml"):
            study(name, args.seeds, Path(tmp))


if __name__ == "__main__":
    main()
