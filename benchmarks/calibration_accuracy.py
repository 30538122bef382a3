"""Issue 15's accuracy targets for the multi-position IMU and the magnetometer calibration, on synthetic units.

    python benchmarks/calibration_accuracy.py [--units 10] [--orientations 25] [--rate 100] [--jig-tilt-deg 0.25]

Each unit has random errors at the datasheet's sizes (tests/analysis/synthetic_tumble.py: scale ±3 %, cross-axis
±2 %, offsets ±60 mg and ±5 °/s, soft iron a rotation of a few degrees times a symmetric matrix within ±5 %) and
the datasheet's noise (gyro 0.01 °/s/√Hz, accelerometer 300 µg/√Hz, AK8963 0.6 µT rms at 16 bit). It is
turned by hand through ``--orientations`` still orientations, and the capture calibrated by
:func:`bench.analysis.imu_calibration.calibrate_imu` and :func:`bench.analysis.mag_calibration.calibrate_magnetometer`.

The accelerometer defines the body frame, and |a| = 1 g cannot see a rotation of it (see
bench/analysis/multi_position.py): the figures are stated in the accelerometer's calibrated frame, i.e. after
the one rotation that carries our frame onto the truth's (printed, it is the rotation part of the
accelerometer's misalignment, which only a jig can measure; the baseline's accelerometer is judged after the
same kind of rotation, its gyro in the jig's frame, which is the body's). Judged on noise-free fresh readings in 2,000
random orientations, so that the figure is the calibration's error and not the test samples' noise.

Baselines on the same unit: imucal's Ferraris method (Ferraris et al. 1995: the accelerometer from six faces
of a jig, the gyro from one 360° turn about each of the jig's axes on a turntable), on a jig whose faces and
turntable axes are tilted by ``--jig-tilt-deg`` rms; and a plain sphere fit (hard iron only) of the
magnetometer on the same capture.

    python benchmarks/calibration_accuracy.py --cli [--units 10] [--orientations 25] [--keep DIR]

The route the issue's check takes: held-out emulated units (tests/analysis/held_out_unit.py: default.toml with
random gyro and accelerometer scale errors, general misalignments and offsets, an AK8963 hard iron and a soft
iron that is a rotation times a symmetric matrix, a six-position jig tilted ``--jig-tilt-deg`` rms), each
calibrated by subprocesses `bench run imu-calibration --emulate --auto --profile P --seed S` (``--orientations``
still orientations counting the first hold) and `bench run mag-calibration ... --calibration` its file (so the
unit's file is built in turn), and once more by mag-calibration alone. The unit's calibration.json is applied to
fresh noise-free chip outputs in 2,000 random orientations by held_out_unit.judge, written from the issue's
Formats, in the body frame and after the accelerometer's unseen frame rotation (see held_out_unit.py).
Baselines on the same unit: the accelerometer from `bench run six-position` on the tilted jig (run, through the
CLI), the gyro from turntable turns (SIMULATED as below: no emulated turntable exists) and a sphere fit of the
mag-calibration run's own logged field samples (read from its run.mcap).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.analysis import six_position  # noqa: E402
from bench.analysis.imu_calibration import calibrate_imu, interval_means  # noqa: E402
from bench.analysis.mag_calibration import calibrate_magnetometer  # noqa: E402
from bench.analysis.multi_position import AccelCalibration  # noqa: E402
from procedures.mag_calibration.logged_samples import logged_capture  # noqa: E402
from tests.analysis.held_out_unit import (  # noqa: E402
    GYRO_NOISE_DPS,
    Fresh,
    HeldOutUnit,
    judge,
    write_profile,
)
from tests.analysis.synthetic_tumble import (  # noqa: E402
    ACCEL_DENSITY_G,
    ACCEL_LSB_PER_G,
    FIELD_WORLD_UT,
    GYRO_DENSITY_DPS,
    GYRO_LSB_PER_DPS,
    MAG_NOISE_UT,
    random_unit,
    spread_attitudes,
    tumble,
)

TARGETS = {"gyro scale (%)": 0.1, "gyro misalignment (deg)": 0.05, "accel error (mg)": 1.0,
           "mag direction (deg)": 0.5, "mag scatter / noise": 1.5, "mag direction, run alone (deg)": 0.5}


def _gyro_errors(matrix_body: np.ndarray, unit) -> tuple[float, float]:
    """Largest scale error (%) and misalignment (deg) of a gyro matrix (°/s per count) against the truth."""
    e = matrix_body * GYRO_LSB_PER_DPS @ unit.gyro_response - np.eye(3)
    off = e - np.diag(np.diag(e))
    return float(np.max(np.abs(np.diag(e))) * 100), float(np.degrees(np.max(np.abs(off))))


def _accel_error_mg(matrix: np.ndarray, offset: np.ndarray, unit, up: np.ndarray) -> float:
    raw = ACCEL_LSB_PER_G * (up @ unit.accel_response.T + unit.accel_offset_g)
    return float(np.max(np.linalg.norm(raw @ matrix.T + offset - up, axis=1)) * 1000)


def _direction_error_deg(calibrated: np.ndarray, truth: np.ndarray) -> float:
    c = np.sum(calibrated * truth, 1) / np.linalg.norm(calibrated, axis=1) / np.linalg.norm(truth, axis=1)
    return float(np.degrees(np.max(np.arccos(np.clip(c, -1, 1)))))


def _ferraris(unit, rng: np.random.Generator, tilt_deg: float, rate_hz: float) -> tuple[np.ndarray, ...]:
    """Six faces of a tilted jig (5 s each) and 360° turns about its tilted axes (10 s each)."""
    tilts = Rotation.from_rotvec(rng.normal(0, np.radians(tilt_deg), (6, 3))).as_matrix()
    up = np.array([t @ p.expected_g for t, p in zip(tilts, six_position.POSITIONS, strict=True)])
    n = int(5 * rate_hz)
    sigma = ACCEL_DENSITY_G * np.sqrt(rate_hz / 2) / np.sqrt(n)  # of a face's mean
    means = ACCEL_LSB_PER_G * (up @ unit.accel_response.T + unit.accel_offset_g + rng.normal(0, sigma, (6, 3)))
    accel = six_position.fit(means, np.array([p.expected_g for p in six_position.POSITIONS]))
    turns = Rotation.from_rotvec(rng.normal(0, np.radians(tilt_deg), (3, 3))).as_matrix()
    axes = np.stack([turns[j][:, j] for j in range(3)], axis=1)  # column j: the turntable's axis for body j
    angle_noise_deg = GYRO_DENSITY_DPS * np.sqrt(10.0)  # white rate noise integrated over a 10 s turn
    integrated = GYRO_LSB_PER_DPS * (360.0 * axes.T @ unit.gyro_response.T + rng.normal(0, angle_noise_deg, (3, 3)))
    gyro = np.linalg.inv(integrated.T / 360.0)  # columns: counts·s per degree about each turntable axis
    return accel.matrix, accel.offset, gyro


def _one_unit(seed: int, args: argparse.Namespace) -> dict[str, tuple[float, float]]:
    rng = np.random.default_rng(seed)
    unit = random_unit(rng)
    cap = tumble(spread_attitudes(args.orientations, rng), unit, rng, rate_hz=args.rate)
    imu = calibrate_imu(cap.accel_counts, cap.gyro_counts, cap.rate_hz, init_s=8.0)
    true_accel = np.linalg.inv(unit.accel_response) / ACCEL_LSB_PER_G
    frame = imu.accel.in_frame_of(true_accel).matrix @ np.linalg.inv(imu.accel.matrix)  # ours → body
    fresh = Rotation.random(2000, random_state=seed).as_matrix()
    up = fresh[:, :, 2]
    still_m = interval_means(cap.mag_uT, imu.intervals)
    mag = calibrate_magnetometer(cap.mag_uT, still_m, imu.accel.apply(interval_means(cap.accel_counts,
                                                                                     imu.intervals)))
    b = fresh @ FIELD_WORLD_UT
    m_fresh = b @ unit.soft_iron.T + unit.hard_iron_uT
    f_accel_m, f_accel_o, f_gyro = _ferraris(unit, rng, args.jig_tilt_deg, args.rate)
    jig = AccelCalibration(f_accel_m, f_accel_o, np.zeros((3, 3)), np.zeros(3), 0.0, 6).in_frame_of(true_accel)
    scale, mis = _gyro_errors(frame @ imu.gyro.matrix, unit)
    f_scale, f_mis = _gyro_errors(f_gyro, unit)
    sphere_scatter = mag.sphere_magnitude_scatter_uT / MAG_NOISE_UT
    return {
        "gyro scale (%)": (scale, f_scale),
        "gyro misalignment (deg)": (mis, f_mis),
        "accel error (mg)": (_accel_error_mg(frame @ imu.accel.matrix, frame @ imu.accel.offset, unit, up),
                             _accel_error_mg(jig.matrix, jig.offset, unit, up)),
        "mag direction (deg)": (_direction_error_deg(mag.apply(m_fresh) @ frame.T, b),
                                _direction_error_deg(m_fresh - mag.sphere.hard_iron_uT, b)),
        "mag scatter / noise": (mag.magnitude_scatter_uT / MAG_NOISE_UT, sphere_scatter),
        "frame rotation (deg)": (float(np.degrees(np.arccos(np.clip((np.trace(frame) - 1) / 2, -1, 1)))),
                                 float("nan")),
    }


# --- the --cli route: held-out emulated units calibrated through `bench run` ----------------------------------

def _bench(procedure: str, profile: Path, seed: int, out: Path, *extra: str) -> tuple[int, dict | None, Path | None]:
    """(exit code, the run's calibration.json, its run folder) of one `bench run PROCEDURE --emulate --auto`."""
    done = subprocess.run([sys.executable, "-m", "bench", "run", procedure, "--emulate", "--auto", "--quiet",
                           "--profile", str(profile), "--seed", str(seed), "-o", str(out), *extra],
                          cwd=ROOT, capture_output=True, text=True)
    folders = sorted(out.glob(f"*_{procedure}_*"))
    if not folders or not (folders[-1] / "calibration.json").exists():
        tail = (done.stdout + done.stderr).strip().splitlines()[-1:] or ["no output"]
        print(f"  {procedure} (exit {done.returncode}) wrote no calibration: {tail[0]}")
        return done.returncode, None, folders[-1] if folders else None
    return done.returncode, json.loads((folders[-1] / "calibration.json").read_text()), folders[-1]


def _turntable_gyro(unit: HeldOutUnit, rng: np.random.Generator, tilt_deg: float) -> dict:
    """SIMULATED, not run: Ferraris' gyro from one 360° turn (10 s) about each of a turntable's axes, each
    tilted from the body's by ``tilt_deg`` rms, the angle's noise the white rate noise integrated over the turn.
    The turn's integral is 131 · gain · axis · 360° counts·s; the matrix inverts the three of them."""
    turns = Rotation.from_rotvec(rng.normal(0, np.radians(tilt_deg), (3, 3))).as_matrix()
    axes = np.stack([turns[j][:, j] for j in range(3)], axis=1)  # column j: the turntable's axis for body j
    noise_deg = GYRO_NOISE_DPS * np.sqrt(10.0)
    integrated = GYRO_LSB_PER_DPS * (360.0 * unit.gyro_gain @ axes + rng.normal(0, noise_deg, (3, 3)))
    matrix = np.linalg.inv(integrated / 360.0)
    return {"matrix": matrix.tolist(), "offset": (-matrix @ (GYRO_LSB_PER_DPS * unit.gyro_bias_dps)).tolist()}


def _sphere_section(mag_run: Path) -> dict:
    """The plain sphere fit (hard iron only) of the mag-calibration run's own logged field samples:
    |m|² = 2·m·c + (r² − |c|²), linear least squares for the centre c."""
    m = logged_capture(mag_run / "run.mcap", ACCEL_LSB_PER_G, 100.0).fields_uT
    solution = np.linalg.lstsq(np.column_stack([2 * m, np.ones(len(m))]), np.sum(m * m, 1), rcond=None)[0]
    return {"matrix": np.eye(3).tolist(), "hard_iron_uT": solution[:3].tolist()}


def _cli_unit(seed: int, args: argparse.Namespace, out: Path) -> dict[str, tuple[float, ...]] | None:
    unit, profile = write_profile(seed, out, args.jig_tilt_deg)
    where = out / unit.serial
    code, imu, imu_run = _bench("imu-calibration", profile, seed, where, "--orientations", str(args.orientations - 1))
    if imu is None:
        return None
    code, ours, mag_run = _bench("mag-calibration", profile, seed, where, "--calibration",
                                 str(imu_run / "calibration.json"))
    _, six, _ = _bench("six-position", profile, seed, where)
    if ours is None or six is None:
        return None
    baseline = {"accel": six["accel"], "gyro": _turntable_gyro(unit, np.random.default_rng(seed), args.jig_tilt_deg),
                "magnetometer": _sphere_section(mag_run)}
    fresh = Fresh.draw(20_000 + seed)
    mine, base = judge(ours, unit, fresh, seed), judge(baseline, unit, fresh, seed)
    row = {key: (mine[key][1], mine[key][0], base[key][1], base[key][0]) for key in mine}
    _, solo, _ = _bench("mag-calibration", profile, seed, where / "alone")  # given no --calibration
    if solo is not None:  # judged in the frame of the imu-calibration's accelerometer, the same unit's
        alone = judge({"accel": ours["accel"], "magnetometer": solo["magnetometer"]}, unit, fresh, seed)
        row["mag direction, run alone (deg)"] = (*alone["mag direction (deg)"][::-1], np.nan, np.nan)
    return row


def cli_route(args: argparse.Namespace) -> None:
    with tempfile.TemporaryDirectory(prefix="calibration_cli_") as scratch:
        out = Path(args.keep or scratch)
        out.mkdir(parents=True, exist_ok=True)
        rows = []
        for seed in range(args.units):
            row = _cli_unit(seed, args, out)
            if row is None:
                print(f"unit {seed}: not calibrated (see above)")
            else:
                rows.append(row)
    if rows:
        _print_table(f"{len(rows)} held-out units through `bench run` ({args.orientations} orientations, the first "
                     f"hold included); worst unit (median); own = after the accelerometer's unseen frame "
                     f"rotation; baseline: six-position on a jig tilted {args.jig_tilt_deg:g}° rms, a simulated "
                     "turntable, a sphere fit of the mag run's log", rows,
                     ("ours, own frame", "ours, body frame", "baseline, own", "baseline, body"))



def _print_table(title: str, rows: list[dict], columns: tuple[str, ...]) -> None:
    """One line per figure: the target, then the worst unit (the median) of each column."""
    print(title)
    print(f"{'figure':28s} {'target':>7s} " + " ".join(f"{c:>19s}" for c in columns) + "  met")
    for key in rows[0]:
        target = TARGETS.get(key)
        cells, met = [], []
        for col in range(len(columns)):
            v = np.array([r[key][col] for r in rows], dtype=float)
            cells.append("" if np.all(np.isnan(v)) else f"{np.nanmax(v):8.4f} ({np.nanmedian(v):7.4f})")
            if col < len(columns) // 2 and target is not None:  # our columns: the first half
                met.append("yes" if np.nanmax(v) <= target else "NO")
        print(f"{key:28s} {'' if target is None else f'{target:7g}':>7s} " + " ".join(f"{c:>19s}" for c in cells)
              + f"  {'/'.join(met)}")


def _synthetic(args: argparse.Namespace) -> None:
    rows = []
    for seed in range(args.units):
        try:
            rows.append(_one_unit(seed, args))
        except ValueError as exc:  # the analysis' refusals (thin coverage, too few orientations) are ValueErrors
            print(f"unit {seed} refused: {exc}")
    if rows:
        _print_table(f"{len(rows)} units, {args.orientations} orientations at {args.rate:g} Hz; worst unit (median) "
                     f"of each figure; baselines: Ferraris on a jig tilted {args.jig_tilt_deg:g}° rms, plain sphere "
                     "fit", rows, ("ours", "baseline"))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--units", type=int, default=10)
    parser.add_argument("--orientations", type=int, default=25, help="still orientations, the first hold included")
    parser.add_argument("--rate", type=float, default=100.0, help="sample rate (Hz) of the synthetic route")
    parser.add_argument("--jig-tilt-deg", type=float, default=0.25, help="rms tilt of the baseline's jig")
    parser.add_argument("--cli", action="store_true", help="calibrate emulated units through `bench run`")
    parser.add_argument("--keep", metavar="DIR", help="--cli: keep the profiles and run folders here")
    args = parser.parse_args()
    if args.cli:
        cli_route(args)
    else:
        _synthetic(args)


if __name__ == "__main__":
    main()
