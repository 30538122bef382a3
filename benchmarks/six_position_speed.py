"""How much faster than real time the emulated bench runs.

Prints, for a whole emulated six-position run: the simulated duration, the
wall time and their ratio; and, for sustained acquisition alone (FIFO at
1 kHz through driver, emulator and MCAP log, as the procedure captures), the
samples per second and the ratio to real time. Target: acquisition at least
50 times faster than real time at 1 kHz.

    python benchmarks/six_position_speed.py [--seconds 60]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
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
from procedures.imu_stream import ImuStream  # noqa: E402


def whole_run(out: Path) -> None:
    setup, _ = emulated_setup(procedures.get("six-position"), load_profile(DEFAULT_PROFILE), out, seed=1)
    wall0 = time.perf_counter()
    result = execute(setup)
    wall = time.perf_counter() - wall0
    simulated = result.record.ended - result.record.started
    print(f"six-position run: outcome {result.outcome.value}, simulated {simulated:.1f} s, wall {wall:.2f} s, "
          f"{simulated / wall:.0f}x real time (reports included)")


def acquisition(out: Path, seconds: float) -> None:
    profile = load_profile(DEFAULT_PROFILE)
    bench = build_emulated_bench(profile, seed=1)
    log = RunLog(out / "acq.mcap", bench.clock, {})
    bus = RecordingBus(bench.bus, log, bench.clock, "emulated")
    imu = MPU9250(bus, bench.clock)
    imu.reset()
    imu.configure(ImuConfig())  # 1 kHz output
    stream = ImuStream(imu, bench.clock, log)
    stream.start()
    t0, wall0 = bench.clock.now(), time.perf_counter()
    while bench.clock.now() - t0 < seconds:
        stream.read("capture", "+Z up")
    wall = time.perf_counter() - wall0
    log.close()
    simulated = bench.clock.now() - t0
    print(f"acquisition at {imu.config.sample_rate_hz:g} Hz: {stream.samples} samples, simulated {simulated:.1f} s, "
          f"wall {wall:.2f} s, {stream.samples / wall:,.0f} samples/s, {simulated / wall:.0f}x real time "
          f"(target >= 50x), {bus.transactions} transactions, {stream.overflows} overflows")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="simulated acquisition time (s)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        whole_run(Path(tmp))
        acquisition(Path(tmp), args.seconds)


if __name__ == "__main__":
    main()
