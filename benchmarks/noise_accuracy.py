"""Recovery of the noise terms N, B and K over many seeds: issue 14's accuracy figures.

    python benchmarks/noise_accuracy.py [--seeds 20] [--seconds 3600] [--rate 100]
    python benchmarks/noise_accuracy.py --cli [--profile FILE] [--seeds 20] [--seconds 3600] [--keep DIR]
    python benchmarks/noise_accuracy.py --reanalyse DIR [--profile FILE]
    python benchmarks/noise_accuracy.py --null-hours 1800 [--seconds 3600]

Default route: synthetic 3-axis series made here (white noise, a bank of Gauss–Markov processes for the
flicker, a rate random walk; tests/analysis/synthetic_noise.py) with known N, B and K, analysed by
bench.analysis.allan and noise_fit exactly as the noise procedure does. Three cases: issue 14's gyro
(N 0.01 °/s/√Hz, B 0.004 °/s, K 2e-5 °/s/√s: its +½ slope would rise only after ~53,000 s, so an hour
must report K as an upper bound), the same gyro with a K whose rise comes at a fortieth of the capture
(K must be measured), and issue 14's accelerometer (300 µg/√Hz, 40 µg). Beside the Allan fit's B, B_best
is a reference no estimator can beat by much: maximum likelihood from each axis's periodogram, told the
generator's own flicker spectrum, N and K (best_bias_instability); its spread is what the hour's samples
hold about B, so it says how much of the Allan fit's spread is the capture's and how much the fit's.

--cli route: `bench run noise --emulate --auto --seed S --duration D` per seed, reading the run's
calibration.json against the profile's [mpu9250.gyro] and [mpu9250.accel] truth (for when the emulator's
noise and the noise procedure are merged; it needs both).

Targets (issue 14): N within ±5 %, B within ±25 %, K within ±30 % when the capture lasts at least ten
times the τ at which its slope rises above the floor, else reported as an upper bound that holds.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.analysis.allan import overlapping_adev  # noqa: E402
from bench.analysis.noise_fit import WALK_EVIDENCE, fit_noise_terms  # noqa: E402
from bench.log.logfile import message_batches  # noqa: E402
from procedures.noise.analysis import logged_analysis  # noqa: E402
from tests.analysis.synthetic_noise import flicker_psd, rate_noise  # noqa: E402

TOLERANCE = {"N": 0.05, "B": 0.25, "K": 0.30}
FLOOR_PER_B = 0.664  # IEEE Std 952: flicker's Allan floor is 0.664·B


def _summary(name: str, truth: dict, found: list[dict]) -> None:
    print(f"{name}: {len(found)} axes")
    for term in ("N", "B", "B_best"):
        if not np.isfinite(found[0].get(term, np.nan)):
            continue
        ratio = np.array([f[term] for f in found]) / truth[term[0]]
        inside = np.mean(np.abs(ratio - 1) <= TOLERANCE[term[0]])
        print(f"  {term}: median {np.median(ratio):.3f} x truth, range {ratio.min():.3f}..{ratio.max():.3f}, "
              f"{inside:.0%} within ±{TOLERANCE[term[0]]:.0%}, 1σ of ln {np.std(np.log(ratio)):.3f}")
    bound = np.array([f["K_bound"] for f in found])
    k = np.array([f["K"] for f in found]) / truth["K"]
    if not k.any():  # no K read (the accelerometer through the CLI)
        return
    if bound.any():
        print(f"  K: {bound.mean():.0%} upper bounds; bounds from {k[bound].min():.2f} to {k[bound].max():.2f} x "
              f"truth, {np.mean(k[bound] >= 1):.0%} at or above it")
    if (~bound).any():
        measured = k[~bound]
        print(f"  K: {np.mean(~bound):.0%} measured; median {np.median(measured):.3f} x truth, range "
              f"{measured.min():.2f}..{measured.max():.2f}, {np.mean(np.abs(measured - 1) <= 0.3):.0%} within ±30 %")


def best_bias_instability(rate: np.ndarray, rate_hz: float, truth: dict) -> list[float]:
    """B of each axis by maximum likelihood (Whittle) from the periodogram, told the generator's exact flicker
    shape, white level and random walk and fitting the flicker's scale alone: more than any estimator from the samples
    could know, so its spread is a floor under what the Allan fit can reach on the same data (B_best). Only
    where the random walk stays below the floor within the capture: a walk that dominates the lowest
    frequencies leaks across the periodogram's bins and biases this reference, not the Allan fit."""
    f = np.fft.rfftfreq(rate.shape[0], 1.0 / rate_hz)[1:-1]
    flicker = flicker_psd(f, truth["B"])  # one-sided PSDs (unit²/Hz); a rate random walk's is K²/(2π²f²)
    white = 2.0 * truth["N"] ** 2 + truth["K"] ** 2 / (2.0 * np.pi ** 2 * f ** 2)
    found = []
    for y in rate.T:
        power = 2.0 * np.abs(np.fft.rfft(y - y.mean())[1:-1]) ** 2 / (rate_hz * y.size)  # one-sided periodogram
        def nll(log_scale, power=power):
            model = white + np.exp(log_scale) * flicker
            return float(np.sum(np.log(model) + power / model))
        found.append(truth["B"] * float(np.exp(0.5 * minimize_scalar(nll, bounds=(-6, 6), method="bounded").x)))
    return found


def _synthetic(args) -> None:
    n = int(args.seconds * args.rate)
    floor = FLOOR_PER_B * 0.004
    cases = [("gyro, issue 14's profile (°/s)", {"N": 0.01, "B": 0.004, "K": 2e-5}),
             ("gyro, K rising at a fortieth of the capture", {"N": 0.01, "B": 0.004,
                                                              "K": floor * np.sqrt(3.0 / (args.seconds / 40))}),
             ("accel, issue 14's figures (µg)", {"N": 300.0, "B": 40.0, "K": 0.0})]
    for name, truth in cases:
        t0 = time.perf_counter()
        found = []
        for seed in range(args.seeds):
            rate = rate_noise(n, args.rate, truth["N"], truth["B"], truth["K"], np.random.default_rng(seed))
            walk_seen = truth["K"] > 0 and 3.0 * (FLOOR_PER_B * truth["B"] / truth["K"]) ** 2 < n / args.rate
            best = [np.nan] * 3 if walk_seen else best_bias_instability(rate, args.rate, truth)
            for terms, b_best in zip(fit_noise_terms(overlapping_adev(rate, args.rate), n / args.rate), best,
                                     strict=True):
                found.append({"N": terms.angle_random_walk, "B": terms.bias_instability, "B_best": b_best,
                              "K": terms.rate_random_walk, "K_bound": terms.rate_random_walk_is_upper_bound})
        if truth["K"] == 0:
            truth = {**truth, "K": 1.0}  # no random walk: the K line shows the bound's absolute size
        _summary(name, truth, found)
        print(f"  ({time.perf_counter() - t0:.1f} s for {args.seeds} seeds)")


def _null_hours(args) -> None:
    """The +½ line's evidence (noise_fit.walk_evidence) on flicker-only hours at 10 Hz: issue 14's gyro, whose
    random walk would rise only after 53,000 s. How often it reaches WALK_EVIDENCE is how often a K the hour
    cannot support would be given as a number."""
    t0, evidence, measured = time.perf_counter(), [], 0
    for seed in range(1000, 1000 + args.null_hours // 3):
        rate = rate_noise(int(args.seconds * 10), 10.0, 0.01, 0.004, 2e-5, np.random.default_rng(seed))
        for terms in fit_noise_terms(overlapping_adev(rate, 10.0), args.seconds):
            evidence.append(terms.rate_random_walk_evidence)
            measured += not terms.rate_random_walk_is_upper_bound
    e = np.array(evidence)
    print(f"flicker-only {args.seconds:g} s at 10 Hz, {e.size} axes: evidence median {np.median(e):.1f}, 99th "
          f"percentile {np.percentile(e, 99):.1f}, 99.9th {np.percentile(e, 99.9):.1f}, max {e.max():.1f}; "
          f"{np.sum(e >= WALK_EVIDENCE)} at or above {WALK_EVIDENCE:g}, K measured on {measured} "
          f"({time.perf_counter() - t0:.0f} s)")


def cli_profile(out: Path, given: str | None) -> Path:
    """The unit of the --cli route: ``given``, else tests/data/thermal_unit.toml (issue 14's N, B and K, and
    tempcos of its own) with its self-heating taken off, written to ``out``. Self-heating warms a die from
    power-on by 6 °C over minutes and its tempcos turn that into drifts of 0.2 °/s and 7 mg, which would be
    measured as noise: the noise procedure does not wait for the warm-up (a capture is judged still, not
    soaked), so this route keeps the die at the air's temperature to measure the estimator, not the warm-up."""
    if given:
        return Path(given)
    text = (ROOT / "tests" / "data" / "thermal_unit.toml").read_text()
    text, count = re.subn(r"^self_heating_c = [0-9.]+", "self_heating_c = 0.0", text, flags=re.MULTILINE)
    if count != 1:
        raise SystemExit("tests/data/thermal_unit.toml has no self_heating_c line: the --cli unit moved")
    path = out / "noise_unit.toml"
    path.write_text(text)
    return path


def _cli_seed(seed: int, seconds: float, profile: Path, out: Path) -> tuple[list[dict], list[dict], float]:
    """One `bench run noise` (gyro axes, accel axes, wall seconds)."""
    where = out / str(seed)
    wall0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "bench", "run", "noise", "--emulate", "--auto", "--seed", str(seed),
                    "--profile", str(profile), "--duration", f"{seconds:g}", "--out", str(where)], check=True,
                   cwd=ROOT, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - wall0
    noise = json.loads(next(where.rglob("calibration.json")).read_text())["noise"]
    g, a = noise["gyro"], noise["accel"]
    bounds = g.get("rate_random_walk_upper_bound_axes", [bool(g.get("rate_random_walk_is_upper_bound"))] * 3)
    gyro = [{"N": g["angle_random_walk_dps_per_rthz"][i], "B": g["bias_instability_dps"][i],
             "K": g["rate_random_walk_dps_per_s_rthz"][i], "K_bound": bool(bounds[i])} for i in range(3)]
    accel = [{"N": a["velocity_random_walk_ug_per_rthz"][i], "B": a["bias_instability_ug"][i], "K": 0.0,
              "K_bound": True} for i in range(3)]
    return gyro, accel, wall


def _truth(profile: Path) -> tuple[dict, dict]:
    unit = tomllib.loads(profile.read_text())["mpu9250"]
    gyro = {"N": unit["gyro"]["noise_density_dps_per_rthz"], "B": unit["gyro"]["bias_instability_dps"],
            "K": unit["gyro"]["rate_random_walk_dps_per_s_rthz"]}
    return gyro, {"N": unit["accel"]["noise_density_ug_per_rthz"], "B": unit["accel"]["bias_instability_ug"], "K": 1.0}


def _print_seed(label: str, g: list[dict], a: list[dict], truth_gyro: dict, truth_accel: dict) -> None:
    print(f"{label}: gyro N/B/K x truth " + "  ".join(
        f"{x['N'] / truth_gyro['N']:.3f}/{x['B'] / truth_gyro['B']:.3f}/"
        f"{'<=' if x['K_bound'] else ''}{x['K'] / truth_gyro['K']:.2f}" for x in g)
          + "; accel N/B " + "  ".join(f"{x['N'] / truth_accel['N']:.3f}/{x['B'] / truth_accel['B']:.3f}"
                                       for x in a), flush=True)


def _cli(args) -> None:
    gyro, accel = [], []
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(args.keep) if args.keep else Path(scratch)
        out.mkdir(parents=True, exist_ok=True)
        profile = cli_profile(out, args.profile)
        truth_gyro, truth_accel = _truth(profile)
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            g, a, wall = _cli_seed(seed, args.seconds, profile, out)
            gyro += g
            accel += a
            _print_seed(f"seed {seed} ({wall:.0f} s)", g, a, truth_gyro, truth_accel)
    print(f"through the CLI: {args.seeds} seeds of `bench run noise --emulate --auto --duration {args.seconds:g}`")
    _summary("gyro through the CLI", truth_gyro, gyro)
    _summary("accel through the CLI", truth_accel, accel)


def _reanalysed(log: Path) -> tuple[list[dict], list[dict]]:
    """The accepted capture of a noise run's log analysed again by this checkout (procedures/noise/analysis.py
    as `bench log reanalyze` runs it), with each axis's K flagged as a bound or not."""
    messages: dict[str, list] = {"/procedure/event": [], "/result": []}
    for topics, batch in message_batches(log, set(messages)):
        for channel, _, _, _, data in batch.messages:
            messages[topics[channel]].append(json.loads(data))
    analysis = logged_analysis(messages, log)
    gyro = [{"N": t.angle_random_walk, "B": t.bias_instability, "K": t.rate_random_walk,
             "K_bound": t.rate_random_walk_is_upper_bound} for t in analysis.gyro.terms]
    accel = [{"N": t.angle_random_walk, "B": t.bias_instability, "K": 0.0, "K_bound": True}
             for t in analysis.accel.terms]
    return gyro, accel


def _reanalyse(args) -> None:
    """Every finished run (its calibration.json written) under --reanalyse DIR, e.g. a --keep DIR of --cli."""
    logs = sorted(p.parent / "run.mcap" for p in Path(args.reanalyse).rglob("calibration.json"))
    if not logs:
        raise SystemExit(f"{args.reanalyse} holds no finished noise run (no calibration.json)")
    profile = Path(args.profile) if args.profile else ROOT / "tests" / "data" / "thermal_unit.toml"
    truth_gyro, truth_accel = _truth(profile)
    gyro, accel = [], []
    for log in logs:
        g, a = _reanalysed(log)
        gyro += g
        accel += a
        _print_seed(f"{log.parent.parent.name}/{log.parent.name}", g, a, truth_gyro, truth_accel)
    print(f"re-analysed by this checkout: {len(logs)} runs under {args.reanalyse}")
    _summary("gyro, re-analysed", truth_gyro, gyro)
    _summary("accel, re-analysed", truth_accel, accel)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--seconds", type=float, default=3600.0, help="capture length (s)")
    parser.add_argument("--rate", type=float, default=100.0, help="synthetic sample rate (Hz)")
    parser.add_argument("--first-seed", type=int, default=0, help="--cli: the first emulator seed")
    parser.add_argument("--cli", action="store_true", help="characterise emulated units through `bench run noise`")
    parser.add_argument("--profile", help="the emulated unit for --cli (default: see cli_profile)")
    parser.add_argument("--keep", metavar="DIR", help="--cli: keep the run folders in DIR (default: a temporary one)")
    parser.add_argument("--reanalyse", metavar="DIR", help="analyse again, with this checkout, every finished noise "
                        "run under DIR (a --keep DIR): the emulation is the slow part, the analysis 16 s a run")
    parser.add_argument("--null-hours", type=int, metavar="AXES", help="instead: the +½ line's evidence on AXES "
                        "flicker-only captures of --seconds at 10 Hz (how often K would be a number it cannot be)")
    args = parser.parse_args()
    if args.null_hours:
        _null_hours(args)
    elif args.reanalyse:
        _reanalyse(args)
    else:
        _cli(args) if args.cli else _synthetic(args)


if __name__ == "__main__":
    main()
