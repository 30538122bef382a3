"""How much faster than real time the emulated bench runs, and what a long capture costs.

Prints, for a whole emulated six-position run: the simulated duration, the
wall time and their ratio; for sustained acquisition alone (FIFO at 1 kHz
through driver, emulator and MCAP log, as the procedure captures), the samples
per second and the ratio to real time (target: at least 50 times real time);
and for six-position runs with 20 s and 200 s captures, the wall time of the
six captures and the peak memory of the process, each run in a fresh process
(the capture must be linear in its length: ten times the capture, about ten
times the time, and memory proportional to the samples kept). Beside the
captures, measured in the same run as the baseline: the accumulation the
capture used before issue 12 (every batch kept in a list and the whole joined
at the end, with the unjudged tail re-joined on every drain), driven by the
same FIFO drains; for them the peak of the Python heap (tracemalloc, numpy's
arrays included) is printed, for whole runs the process's peak resident memory.

    python benchmarks/six_position_speed.py [--seconds 60] [--long 200]
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import procedures  # noqa: E402
from bench.log.runlog import RunLog  # noqa: E402
from bench.run.recording_bus import RecordingBus  # noqa: E402
from bench.run.runner import execute  # noqa: E402
from bench.run.session import emulated_setup  # noqa: E402
from drivers.mpu9250 import MPU9250, ImuConfig  # noqa: E402
from fixtures import DEFAULT_PROFILE  # noqa: E402
from fixtures.emulated_bench import build_emulated_bench  # noqa: E402
from fixtures.profile import load_profile  # noqa: E402
from procedures.imu_stream import ImuAccumulator, ImuBatch, ImuStream  # noqa: E402
from procedures.six_position.descriptor import SixPositionOptions  # noqa: E402


def whole_run(out: Path, capture_seconds: float = 2.0) -> tuple[float, float, float]:
    """(simulated s, wall s of the whole run, wall s of the six capture steps) of one emulated run."""
    setup, _ = emulated_setup(procedures.get("six-position"), load_profile(DEFAULT_PROFILE), out, seed=1,
                              options=SixPositionOptions(capture_seconds=capture_seconds))
    procedure = setup.procedure
    captured = {"wall": 0.0}
    capture = procedure._capture

    def timed_capture(ctx, position):
        wall0 = time.perf_counter()
        try:
            return capture(ctx, position)
        finally:
            captured["wall"] += time.perf_counter() - wall0

    procedure._capture = timed_capture
    wall0 = time.perf_counter()
    result = execute(setup)
    wall = time.perf_counter() - wall0
    if result.outcome.value != "PASS":
        raise SystemExit(f"the six-position run did not pass: {result.outcome.value}")
    return result.record.ended - result.record.started, wall, captured["wall"]


def _stream(out: Path) -> tuple[ImuStream, object, RunLog]:
    bench = build_emulated_bench(load_profile(DEFAULT_PROFILE), seed=1)
    log = RunLog(out, bench.clock, {})
    imu = MPU9250(RecordingBus(bench.bus, log, bench.clock, "emulated"), bench.clock)
    imu.reset()
    imu.configure(ImuConfig())  # 1 kHz output
    stream = ImuStream(imu, bench.clock, log)
    stream.start()
    return stream, bench, log


def accumulate(out: Path, seconds: float, old: bool) -> float:
    """Wall s to capture ``seconds`` of 1 kHz samples, judging each 0.5 s window as the capture does:
    with the ImuAccumulator, or (``old``) as before issue 12 (see the module's docstring)."""
    stream, bench, log = _stream(out)
    need, window = int(seconds * 1000), 500
    wall0 = time.perf_counter()
    if old:
        batches, have, checked, unjudged = [], 0, 0, None
        while have < need:
            batch = stream.read("capture", "+Z up")
            batches.append(batch)
            have += len(batch)
            unjudged = batch if unjudged is None else ImuBatch.join([unjudged, batch])
            while checked + window <= min(have, need):
                unjudged.slice(0, window).accel_g.std(axis=0)
                unjudged = unjudged.slice(window, None)
                checked += window
        ImuBatch.join(batches).slice(0, need)
    else:
        kept, checked = ImuAccumulator(need + 64), 0  # as the capture makes it
        while len(kept) < need:
            kept.append(stream.read("capture", "+Z up"))
            while checked + window <= min(len(kept), need):
                kept.view(checked, checked + window).accel_g.std(axis=0)
                checked += window
        kept.view(0, need)
    wall = time.perf_counter() - wall0
    log.close()
    return wall


def child(kind: str, seconds: float) -> None:
    """One measurement in this fresh process; prints it as JSON with the process's peak memory."""
    heap_mb = None
    with tempfile.TemporaryDirectory() as tmp:
        if kind == "run":
            _, _, wall = whole_run(Path(tmp), seconds)
        else:
            wall = accumulate(Path(tmp) / "timed.mcap", seconds, old=kind == "old")
            tracemalloc.start()  # a second capture for its heap peak (tracemalloc slows it)
            accumulate(Path(tmp) / "traced.mcap", seconds, old=kind == "old")
            heap_mb = tracemalloc.get_traced_memory()[1] / 1e6
            tracemalloc.stop()
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps({"wall": wall, "peak_mb": peak_mb, "heap_mb": heap_mb}))


def in_child(kind: str, seconds: float) -> dict:
    out = subprocess.run([sys.executable, __file__, "--child", kind, str(seconds)], capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.splitlines()[-1])


def acquisition(out: Path, seconds: float) -> None:
    stream, bench, log = _stream(out / "acq.mcap")
    t0, wall0, cpu0 = bench.clock.now(), time.perf_counter(), time.process_time()
    while bench.clock.now() - t0 < seconds:
        stream.read("capture", "+Z up")
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    log.close()
    simulated = bench.clock.now() - t0
    print(f"acquisition at {stream.imu.config.sample_rate_hz:g} Hz: {stream.samples} samples, simulated "
          f"{simulated:.1f} s, wall {wall:.2f} s, {stream.samples / wall:,.0f} samples/s, {simulated / wall:.0f}x "
          f"real time (target >= 50x; {simulated / cpu:.0f}x by CPU time, which a loaded machine inflates less), "
          f"{stream.overflows} overflows")


def long_captures(long_s: float) -> None:
    short_s = long_s / 10
    for seconds in (short_s, long_s):
        run = in_child("run", seconds)
        print(f"six-position run with {seconds:g} s captures: the six captures took {run['wall']:.1f} s of wall "
              f"time ({6 * seconds / run['wall']:.0f}x real time), peak memory {run['peak_mb']:.0f} MB")
    for seconds in (short_s, long_s):
        new, old = in_child("new", seconds), in_child("old", seconds)
        print(f"one {seconds:g} s capture, FIFO drains into the log: ImuAccumulator {new['wall']:.2f} s, heap peak "
              f"{new['heap_mb']:.0f} MB; baseline, the accumulation before issue 12: {old['wall']:.2f} s, heap peak "
              f"{old['heap_mb']:.0f} MB")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="simulated acquisition time (s)")
    parser.add_argument("--long", type=float, default=200.0, help="the long capture (s); the short is a tenth")
    parser.add_argument("--child", nargs=2, metavar=("KIND", "SECONDS"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.child[0], float(args.child[1]))
        return
    with tempfile.TemporaryDirectory() as tmp:
        simulated, wall, _ = whole_run(Path(tmp))
        print(f"six-position run: simulated {simulated:.1f} s, wall {wall:.2f} s, {simulated / wall:.0f}x real "
              "time (reports included)")
        acquisition(Path(tmp), args.seconds)
    long_captures(args.long)


if __name__ == "__main__":
    main()
