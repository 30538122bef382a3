"""bench log figures: info on a small and a large log (the ratio shows it does not scan),
re-analysis speed in multiples of real time, export messages per second, campaign runs per second, and
re-analysis speed and peak memory against the log's size (six-position runs with 2 s to 60 s captures).

Baselines measured in the same run: the ``mcap`` package's own reader on the same files (its summary and
metadata for info, its message iterator for export). It checks no summary CRC, no data-section CRC and no
bounds, so the difference is what the bench's checks cost. For re-analysis against the log's size, the
baseline is the way it read captures before issue 12, kept here: every capture sample decoded to a dict and
held until the end. Each is run in a fresh process, whose peak resident memory is printed. ``--compare`` runs
the same re-analyses with another checkout's code too, timed by this script, so that a change is measured
against what it changes in the same run.

    python benchmarks/log_review.py [--large-minutes 10] [--campaign-runs 200] [--captures 2,20,60]
                                    [--compare CHECKOUT]
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np
from mcap.reader import make_reader

# the code measured: this checkout's, or with --code (a child of --compare) another checkout's, timed by this script
CODE = Path(sys.argv[sys.argv.index("--code") + 1]) if "--code" in sys.argv else Path(__file__).resolve().parents[1]
sys.path.insert(0, str(CODE))

import procedures  # noqa: E402
from bench.analysis.six_position import POSITIONS  # noqa: E402
from bench.log.campaign import campaign  # noqa: E402
from bench.log.imu_samples import BatchEncoder, per_sample  # noqa: E402
from bench.log.logfile import fast_messages, iter_topic, summarise  # noqa: E402
from bench.log.reanalysis import reanalyze  # noqa: E402
from bench.log.runlog import RunLog  # noqa: E402
from bench.log.schema import IMU_SAMPLES  # noqa: E402
from bench.run.clock import VirtualClock  # noqa: E402
from bench.run.runner import execute  # noqa: E402
from bench.run.session import emulated_setup  # noqa: E402
from drivers.mpu9250_registers import ACCEL_SENSITIVITY_LSB_PER_G  # noqa: E402
from fixtures import DEFAULT_PROFILE  # noqa: E402
from fixtures.profile import load_profile  # noqa: E402
from procedures.six_position.analysis import _discarded_position, solve  # noqa: E402
from procedures.six_position.descriptor import SixPositionOptions  # noqa: E402


def mcap_summary(path: Path) -> None:
    with path.open("rb") as fh:
        reader = make_reader(fh)
        reader.get_summary()
        list(reader.iter_metadata())


def best_of(fn, repeats: int = 5) -> float:
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def large_log(path: Path, minutes: float) -> None:
    """A recording's worth of IMU samples at 1 kHz, as the bench logs them: one /imu/samples message of 20
    samples per 20 ms drain."""
    clock = VirtualClock(1.8e9)
    log = RunLog(path, clock, {"procedure": "record", "serial": "BIG"})
    encoder, n = BatchEncoder(), 20
    rng = np.random.default_rng(1)
    accel = rng.integers(-20, 20, (n, 3)) + np.array([0, 0, 16384])
    gyro, temperature = rng.integers(-30, 30, (n, 3)), np.full(n, 1002)
    for _ in range(int(minutes * 60 * 1000 / n)):
        clock.sleep(n / 1000)
        times = (clock.now() - (n - 1 - np.arange(n)) / 1000).tolist()
        payload = encoder.encode("fifo", "", "record", times, accel, gyro, temperature, accel / 16384.0,
                                 gyro / 131.0, temperature / 333.87 + 21.0)
        log.write_encoded(IMU_SAMPLES, times[:1], [payload])
    log.close({"outcome": "PASS", "measurements": "[]"})


def old_reanalyse(path: Path) -> dict[str, float]:
    """The six-position re-analysis as it read the log before issue 12 (the baseline): every capture sample
    decoded to a dict and kept in a list until the end, then grouped by position (today's drains decoded and
    taken apart into those samples)."""
    samples, events, result = [], [], None
    for topic, _, data in fast_messages(path, {"/imu/samples", "/procedure/event", "/result"}):
        if topic == "/imu/samples":
            if b'"phase":"capture"' in data:
                samples += per_sample(json.loads(data))
        elif topic == "/procedure/event":
            events.append(json.loads(data))
        else:
            result = json.loads(data)
    done = {e["fields"]["position"]: e["fields"]["samples"] for e in events if e["event"] == "capture_done"}
    discarded = {_discarded_position(e, path): e["time"] for e in events
                 if e["event"] == "capture_discarded" and e["step"].startswith("position_")}
    captures = []
    for position in POSITIONS:
        if position.key in done:
            after = discarded.get(position.key, -np.inf)
            accepted = [s["accel_counts"] for s in samples
                        if s["position"] == position.key and s["sample_time"] > after]
            captures.append((np.array(accepted[:done[position.key]], dtype=float), position.expected_g))
    return solve(captures, ACCEL_SENSITIVITY_LSB_PER_G[result["data"]["imu"]["accel_range_g"]]).values


REPEATS = 3


def child(kind: str, path: Path) -> None:
    """Re-analysis in this fresh process, after a first run that imports what it needs: its wall and CPU time
    (the best of REPEATS runs: on a shared machine one run's time is mostly the neighbours' load), the
    peak of the Python heap while it runs (tracemalloc, one more run: it slows the run) and the process's peak
    resident memory, as JSON."""
    run = (lambda: {r.name: r.recomputed for r in reanalyze(path, procedures.find).rows}) if kind == "new" \
        else (lambda: old_reanalyse(path))
    values = run()
    walls, cpus = [], []
    for _ in range(REPEATS):
        t0, cpu0 = time.perf_counter(), time.process_time()
        run()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - cpu0)
    wall, cpu = min(walls), min(cpus)
    tracemalloc.start()
    run()
    heap_mb = tracemalloc.get_traced_memory()[1] / 1e6
    tracemalloc.stop()
    print(json.dumps({"wall": wall, "cpu": cpu, "heap_mb": heap_mb, "values": values,
                      "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))


def in_child(kind: str, path: Path, checkout: Path | None = None) -> dict:
    """One re-analysis in a fresh process: this checkout's code, or another's timed the same way."""
    code = [] if checkout is None else ["--code", str(checkout)]
    out = subprocess.run([sys.executable, __file__, "--child", kind, str(path), *code], capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.splitlines()[-1])


def reanalysis_by_size(tmp: Path, captures_s: list[float], compare: Path | None = None) -> None:
    print("re-analysis against the log's size (each in a fresh process, timed after a first run; heap: the peak "
          "of Python's allocations during the run, numpy's included; RSS: the process's peak):")
    for seconds in captures_s:
        setup, _ = emulated_setup(procedures.get("six-position"), load_profile(DEFAULT_PROFILE), tmp / "sizes",
                                  seed=1, options=SixPositionOptions(capture_seconds=seconds))
        result = execute(setup)
        path = result.run_dir / "run.mcap"
        duration = result.record.ended - result.record.started
        size_mb = path.stat().st_size / 1e6
        new, old = in_child("new", path), in_child("old", path)
        same = all(new["values"][k] == v for k, v in old["values"].items())
        print(f"  {seconds:g} s captures, {size_mb:.1f} MB log, {duration:.0f} s of run: "
              f"{_figures(new, duration, size_mb)}; baseline, captures as dicts: "
              f"{_figures(old, duration, size_mb)}; same values: {same}")
        if compare is not None:
            before = in_child("new", path, compare)
            same = all(before["values"][k] == v for k, v in new["values"].items())
            print(f"    the same log through {compare}: {_figures(before, duration, size_mb)}; same values: {same}")


def _figures(run: dict, duration_s: float, size_mb: float) -> str:
    return (f"{duration_s / run['wall']:.0f}x real time ({duration_s / run['cpu']:.0f}x by CPU time), heap "
            f"{run['heap_mb']:.0f} MB ({run['heap_mb'] / size_mb:.1f}x the log), RSS {run['peak_mb']:.0f} MB")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--large-minutes", type=float, default=10.0, help="1 kHz samples in the large log")
    parser.add_argument("--campaign-runs", type=int, default=200)
    parser.add_argument("--captures", default="2,20,60", help="capture lengths (s) of the runs re-analysed by size")
    parser.add_argument("--compare", type=Path, metavar="CHECKOUT",
                        help="re-analyse the logs by size with another checkout's code too (e.g. main before a change)")
    parser.add_argument("--child", nargs=2, metavar=("KIND", "PATH"), help=argparse.SUPPRESS)
    parser.add_argument("--code", type=Path, help=argparse.SUPPRESS)  # read before the imports, above
    args = parser.parse_args()
    if args.child:
        child(args.child[0], Path(args.child[1]))
        return
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        setup, _ = emulated_setup(procedures.get("six-position"), load_profile(DEFAULT_PROFILE), tmp / "runs", seed=1,
                                  options=SixPositionOptions(capture_seconds=2.0))
        result = execute(setup)
        small = result.run_dir / "run.mcap"
        big = tmp / "big.mcap"
        large_log(big, args.large_minutes)
        t_small, t_big = best_of(lambda: summarise(small)), best_of(lambda: summarise(big))
        b_small, b_big = best_of(lambda: mcap_summary(small)), best_of(lambda: mcap_summary(big))
        print(f"bench log info: {small.stat().st_size / 1e6:.1f} MB in {t_small * 1e3:.2f} ms, "
              f"{big.stat().st_size / 1e6:.0f} MB in {t_big * 1e3:.2f} ms (ratio {t_big / t_small:.1f} for "
              f"{big.stat().st_size / small.stat().st_size:.0f}x the size); baseline, mcap's unchecked summary "
              f"and metadata: {b_small * 1e3:.2f} ms and {b_big * 1e3:.2f} ms")
        duration = result.record.ended - result.record.started
        t = best_of(lambda: reanalyze(small, procedures.find), 3)
        print(f"bench log reanalyze (six-position, {duration:.1f} s of run): {t:.2f} s, "
              f"{duration / t:.0f}x real time (target >= 200x)")
        sun_setup, _ = emulated_setup(procedures.get("sun-vector"), load_profile(DEFAULT_PROFILE), tmp / "runs", seed=1)
        sun = execute(sun_setup)
        sun_duration = sun.record.ended - sun.record.started
        t = best_of(lambda: reanalyze(sun.run_dir / "run.mcap", procedures.find), 3)
        print(f"bench log reanalyze (sun-vector, {sun_duration:.1f} s of run): {t:.2f} s, "
              f"{sun_duration / t:.0f}x real time")
        t0 = time.perf_counter()
        n = sum(1 for _ in iter_topic(big, "/imu/samples"))
        rate = n / (time.perf_counter() - t0)
        t0 = time.perf_counter()
        with big.open("rb") as fh:
            b = sum(len(json.loads(m.data)["sample_time"]) for _, _, m in make_reader(fh).iter_messages(
                topics=["/imu/samples"]))
        print(f"export read-out: {rate:,.0f} samples/s (/imu/samples of the large log, every CRC and value "
              f"checked, a row per sample); baseline, mcap's reader with the same JSON decoding: "
              f"{b / (time.perf_counter() - t0):,.0f}/s")
        folder = tmp / "campaign"
        folder.mkdir()
        for i in range(args.campaign_runs):
            (folder / f"run{i:05d}").mkdir()
            shutil.copy(small, folder / f"run{i:05d}" / "run.mcap")
        t0 = time.perf_counter()
        rows = campaign(folder, procedures.key_results)
        dt = time.perf_counter() - t0
        print(f"bench log campaign: {len(rows)} runs in {dt:.2f} s, {len(rows) / dt:,.0f} runs/s (all cores)")
        reanalysis_by_size(tmp, [float(c) for c in args.captures.split(",")], args.compare)


if __name__ == "__main__":
    main()
