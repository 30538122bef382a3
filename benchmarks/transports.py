"""Transactions per second and mean latency of a 14-byte register read on each transport,
and the software's CPU cost of ``bench record`` at 1 kHz over the Bus Pirate path.

    python benchmarks/transports.py [--reads 2000] [--record-seconds 10]

The Bus Pirate and slcan paths run against ``bench emulate`` in another
process on a pseudo-terminal, as a real adapter would be; CAN "virtual" is
python-can's in-process bus with the emulated bridge node on a notifier.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.run.clock import RealClock  # noqa: E402
from drivers.emulated.bus import EmulatedI2CBus  # noqa: E402
from drivers.emulated.mpu9250 import EmulatedMPU9250  # noqa: E402
from fixtures.profile import parse_profile  # noqa: E402
from fixtures.world import EmulatedWorld  # noqa: E402

ENV = {**os.environ, "PYTHONPATH": str(ROOT)}


def time_reads(bus, reads: int) -> tuple[float, float]:
    bus.transfer(0x68, b"\x3b", 14)
    latencies = []
    t0 = time.perf_counter()
    for _ in range(reads):
        t = time.perf_counter()
        bus.transfer(0x68, b"\x3b", 14)
        latencies.append(time.perf_counter() - t)
    total = time.perf_counter() - t0
    return reads / total, float(np.mean(latencies)) * 1e3


def in_process_bus():
    bus = EmulatedI2CBus(RealClock())
    bus.attach(0x68, EmulatedMPU9250(EmulatedWorld(), parse_profile({}, "b").imu, np.random.default_rng(0)))
    return bus


class ServedEmulator:
    def __init__(self, serve: str):
        self.proc = subprocess.Popen([sys.executable, "-m", "bench", "emulate", "--serve", serve],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=ENV)
        self.path = ""
        for line in self.proc.stdout:
            if line.startswith(f"{serve}: "):
                self.path = line.split(": ", 1)[1].strip()
            if line.strip() == "ready":
                break

    def stop(self):
        self.proc.stdin.write("quit\n")
        self.proc.stdin.flush()
        self.proc.wait(10)


def bench_transports(reads: int) -> None:
    print(f"{'transport':<28} {'reads/s':>10} {'mean latency':>14}")
    rate, latency = time_reads(in_process_bus(), reads)
    print(f"{'in-process emulated':<28} {rate:>10,.0f} {latency:>11.3f} ms")

    from drivers.transports.buspirate import BusPirateI2C

    emu = ServedEmulator("buspirate")
    try:
        bp = BusPirateI2C.open(emu.path)
        rate, latency = time_reads(bp, reads)
        bp.close()
    finally:
        emu.stop()
    print(f"{'Bus Pirate over pty':<28} {rate:>10,.0f} {latency:>11.3f} ms   (two 0x08 commands per read)")

    import can

    from drivers.emulated.can_bridge_node import CanBridgeNode, attach_to_python_can
    from drivers.transports.can_bridge import CanBridgeI2C

    node_bus = can.Bus(interface="virtual", channel="bench-benchmark")
    host_bus = can.Bus(interface="virtual", channel="bench-benchmark")
    notifier = attach_to_python_can(CanBridgeNode(in_process_bus(), 16), node_bus)
    try:
        rate, latency = time_reads(CanBridgeI2C(host_bus, 16, owns_bus=False), reads)
    finally:
        notifier.stop()
        node_bus.shutdown()
        host_bus.shutdown()
    print(f"{'CAN bridge, virtual bus':<28} {rate:>10,.0f} {latency:>11.3f} ms   (5 CAN frames per read)")

    emu = ServedEmulator("slcan")
    try:
        bridge = CanBridgeI2C.open("slcan", emu.path, 500_000, 16, sleep_after_open=0)
        rate, latency = time_reads(bridge, max(200, reads // 4))
        bridge.close()
    finally:
        emu.stop()
    print(f"{'CAN bridge, slcan over pty':<28} {rate:>10,.0f} {latency:>11.3f} ms")


def bench_record(seconds: float) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        station = Path(tmp) / "station.toml"
        emu = subprocess.Popen([sys.executable, "-m", "bench", "emulate", "--serve", "buspirate",
                                "--station-out", str(station)], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                               text=True, env=ENV)
        for line in emu.stdout:
            if line.strip() == "ready":
                break
        try:
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            wall0 = time.perf_counter()
            proc = subprocess.run([sys.executable, "-m", "bench", "record", "--duration", str(seconds), "--station",
                                   str(station), "--serial", "BENCH", "--out", tmp, "--quiet"],
                                  capture_output=True, text=True, env=ENV)
            wall = time.perf_counter() - wall0
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
        finally:
            emu.stdin.write("quit\n")
            emu.stdin.flush()
            emu.wait(10)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        runs = sorted(p for p in Path(tmp).iterdir() if p.is_dir())
        import json
        data = json.loads((runs[-1] / "result.json").read_text())["data"] if runs else {}
        capture = data.get("capture_cpu_fraction_of_one_core", float("nan"))
        print(f"bench record {seconds:g} s at 1 kHz over the Bus Pirate pty: exit {proc.returncode}, "
              f"wall {wall:.1f} s, whole process CPU {cpu:.2f} s (start-up and reports included); during the "
              f"capture {100 * capture:.1f} % of one core, {1e6 * capture / 1000:.0f} µs per IMU sample "
              "(target < 10 % of one core)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reads", type=int, default=2000)
    parser.add_argument("--record-seconds", type=float, default=10.0)
    args = parser.parse_args()
    bench_transports(args.reads)
    bench_record(args.record_seconds)


if __name__ == "__main__":
    main()
