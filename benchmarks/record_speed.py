"""How much faster than real time the emulated ``bench record`` runs, every sensor on.

Prints, for the capture step of an emulated ``bench record`` at 1 kHz (IMU
through its FIFO, the AK8963 every 10 ms, the faces of the default profile,
every bus transaction and sample into the MCAP log): the simulated time, the
wall time and their ratio (target: at least 100 times real time), with the
magnetometer polled through the bypass (the default profile's path) and read
through the IMU's I2C master into the FIFO's frames; and the CPU time per
simulated second of the run process and of the log's writer process beside it
(``bench record`` writes its log in a process of its own on a host with two
cores: bench.log.writer_process). The wall time ends once the writer has
written everything the capture sent it; it starts once the writer is up (its
start-up, 0.2 s once per run, overlaps the connect step). Beside them,
measured in the same run as the baseline: the IMU-only loop (FIFO drains
through driver, emulator and an inline MCAP log, no magnetometer, no faces,
as ``six_position_speed.py`` measures it).

With ``--layers``: the microseconds one transaction costs at each layer of the live stack (retrying bus,
recording bus, emulated bus, the chip twin), for the three requests the capture repeats (a magnetometer poll
through the bypass, a face's light reading, the FIFO count), each layer's own cost the difference between
two rows.

With ``--parts``: the CPU milliseconds each part of the capture takes per simulated second (the IMU's drains,
and within them the FIFO read with the emulated chip's samples, the plausibility check and the samples' log
records (their fields queued for the writer process, which makes their JSON); every message's queueing, the
bus transactions' included; the magnetometer's polls and its samples' messages; the faces; the loop's own
rest), each measured by timing that part's calls during one capture (a few per cent of overhead, spread
evenly), in the run process.

With ``--compare CHECKOUT``: the bypass capture of this checkout and of another (an older commit's
worktree, say), each in a fresh process, alternately, ``--repeats`` times: the best wall ms per simulated
second of each, with its CPU ms (the run process's, and the log writer process's where it has one), measured
side by side on the same machine at the same time (its load shared alike).

With ``--against-issue``: the same side by side, the other checkout the code issue 12 was written against
(ISSUE_COMMIT, the 2026-12-15 code: its record at 22x and its IMU-only loop at 57-60x real time on the issue's
machine), extracted from this repository's history with ``git archive`` into a temporary folder, with that
code's IMU-only loop by its own benchmark: the host's speed at the time of the run in the issue's own terms
(each of those ratios here against the issue's), beside this code's. The default run measures the same
baselines too, a round of each kind at a time, when the history is there. Checkouts without this benchmark (as
that one) are timed by a child of their own (ANY_CHECKOUT_CHILD): the capture step of their emulated
``bench record``, through their own procedure and profile.

With ``--instructions`` (and ``--compare CHECKOUT`` for both): the instructions the run process spends per
simulated second of the capture, counted by valgrind's callgrind (a 45 s capture less a 15 s one), which no load
or speed of the host moves: the side-by-side figure for a change of a few per cent, which the wall and CPU times
of a shared machine cannot resolve; and the same for the log's writer process, its requests (the capture's
shipments, kept in a file by a run of its own) replayed to it under callgrind (some 4 minutes per checkout).

    python benchmarks/record_speed.py [--seconds 60] [--repeats 3] [--profile [--path P] | --layers | --parts |
                                      --compare CHECKOUT | --against-issue | --instructions [--compare CHECKOUT]]
"""

from __future__ import annotations

import argparse
import concurrent.futures
import dataclasses
import functools
import io
import json
import os
import shutil
import subprocess
import sys
import tarfile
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
from procedures.record.descriptor import RecordOptions  # noqa: E402


def record_capture(out: Path, seconds: float, path: str = "bypass") -> tuple[float, float, dict, float, float | None]:
    """(simulated s, wall s, counts, CPU s of the run process, CPU s of the log's writer process or None) of the
    capture step of one emulated ``bench record``, the magnetometer reached by ``path`` ("bypass" or
    "i2c-master"). The wall time ends once the writer has written what the capture sent it (the capture asks
    it for its CPU time at its end, which waits for that)."""
    profile = dataclasses.replace(load_profile(DEFAULT_PROFILE), magnetometer_path=path)
    setup, _ = emulated_setup(procedures.get("record"), profile, out, seed=1, options=RecordOptions(duration_s=seconds))
    procedure = setup.procedure
    timed = {}
    capture = procedure.capture

    def timed_capture(ctx):
        ctx.log.writer_cpu_time_s()  # waits for the log's writer process to be up (its 0.2 s start-up, once per run,
        # overlaps the connect step; at the real bench's pace it is long over before the capture)
        t0, wall0, cpu0 = ctx.clock.now(), time.perf_counter(), time.process_time()
        capture(ctx)
        timed["wall"], timed["simulated"] = time.perf_counter() - wall0, ctx.clock.now() - t0
        timed["cpu"] = time.process_time() - cpu0

    procedure.capture = timed_capture  # steps() binds it when the run starts
    result = execute(setup)
    if result.outcome.value != "PASS":
        raise SystemExit(f"the recording did not pass: {result.outcome.value}")
    data = json.loads(next(Path(out).rglob("result.json")).read_text())["data"]
    writer_s = data["capture_log_writer_cpu_s"] if data["capture_log_writer_cpu_s"] else None
    return timed["simulated"], timed["wall"], dict(procedure.counts), timed["cpu"], writer_s


def imu_only(out: Path, seconds: float) -> tuple[float, float, float]:
    """(simulated s, wall s, CPU s) of the IMU-only loop: FIFO drains every 10 ms into the log, nothing else."""
    bench = build_emulated_bench(load_profile(DEFAULT_PROFILE), seed=1)
    log = RunLog(out / "imu_only.mcap", bench.clock, {})
    bus = RecordingBus(bench.bus, log, bench.clock, "emulated")
    imu = MPU9250(bus, bench.clock)
    imu.reset()
    imu.configure(ImuConfig())  # 1 kHz output
    stream = ImuStream(imu, bench.clock, log, drain_interval_s=0.01)
    stream.start()
    t0, wall0, cpu0 = bench.clock.now(), time.perf_counter(), time.process_time()
    while bench.clock.now() - t0 < seconds:
        stream.read("record")
    wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    log.close()
    return bench.clock.now() - t0, wall, cpu


LAYER_CALLS = 2000  # transactions timed per layer and request (the best of LAYER_REPEATS runs)
LAYER_REPEATS = 5
LAYER_REQUESTS = (("magnetometer poll (ST1..ST2)", 0x0C, bytes([0x02]), 8, 0.01),
                  ("light reading (STATUS..BDATAH)", 0x29, bytes([0xA0 | 0x13]), 9, 0.01),
                  ("FIFO count", 0x68, bytes([0x72]), 2, 0.0001))  # (what, address, write, read, s between)


def per_transaction_us(clock, send, between_s: float) -> float:
    """The best CPU time of ``send()`` in microseconds (CPU time: other processes inflate it less than the wall
    clock), the virtual clock moved on by ``between_s`` before each (so a twin has its next sample to make, as in
    the capture), less the cost of moving the clock."""
    def best(call) -> float:
        runs = []
        for _ in range(LAYER_REPEATS):
            cpu0 = time.process_time()
            for _ in range(LAYER_CALLS):
                clock.advance(between_s)
                call()
            runs.append(time.process_time() - cpu0)
        return min(runs) / LAYER_CALLS * 1e6
    return best(send) - best(lambda: None)


def chip_transaction(chip, clock, write: bytes, read_length: int) -> bytes:
    """What the emulated bus asks of the twin, at the clock's time."""
    return chip.transaction(write, read_length, clock.now())


def print_layers(out: Path) -> None:
    """The us per transaction at each layer, timed on the stack of an emulated ``bench record`` once connected."""
    profile = dataclasses.replace(load_profile(DEFAULT_PROFILE), magnetometer_path="bypass")
    setup, _ = emulated_setup(procedures.get("record"), profile, out, seed=1, options=RecordOptions(duration_s=1))
    procedure = setup.procedure
    capture = procedure.capture

    def timed_layers(ctx):
        for _, sensor in procedure.sensors:
            sensor.start()  # integrating, as in the capture
        retrying = ctx.bus
        recording = retrying.inner
        emulated = recording.inner
        face_bus = procedure.sensors[0][1].bus  # the face's multiplexer channel, in front of the retrying bus
        for what, address, write, read, between_s in LAYER_REQUESTS:
            layers = [("multiplexer channel", face_bus)] if address == 0x29 else []
            layers += [("retrying bus", retrying), ("recording bus", recording), ("emulated bus", emulated)]
            print(what)
            for name, bus in layers:
                us = per_transaction_us(ctx.clock, functools.partial(bus.transfer, address, write, read), between_s)
                print(f"  {name:22s} {us:6.1f} us")
            chip = emulated.find(address)  # (a face's: the one whose channel the multiplexer row selected)
            us = per_transaction_us(ctx.clock, functools.partial(chip_transaction, chip, ctx.clock, write, read),
                                    between_s)
            print(f"  {'chip twin':22s} {us:6.1f} us")
        capture(ctx)

    procedure.capture = timed_layers
    execute(setup)


# (what, owner, attribute): the calls timed by --parts, the first three the capture's whole parts
PARTS = (("IMU drains", "procedures.imu_stream:ImuStream", "read_now"),
         ("magnetometer polls", "procedures.record.procedure:RecordCapture", "_magnetometer"),
         ("faces", "procedures.record.procedure:RecordCapture", "_light"),
         ("  drains: FIFO read, chip twin's samples included", "drivers.mpu9250:MPU9250", "read_fifo"),
         ("  drains: plausibility check", "procedures.imu_stream", "check_samples"),
         ("  drains: samples' log records", "procedures.imu_stream:ImuStream", "_log"),
         ("  every part: queueing each message (write_later)", "bench.log.runlog:RunLog", "write_later"),
         ("  polls: the samples' messages", "procedures.record.procedure:RecordCapture", "_mag_sample"))


def _timed(spent: dict, what: str, call):
    """``call``, adding the CPU time of each call to ``spent[what]``."""
    @functools.wraps(call)
    def timed(*args, **kwargs):
        cpu0 = time.process_time()
        try:
            return call(*args, **kwargs)
        finally:
            spent[what] += time.process_time() - cpu0
    return timed


def print_parts(out: Path, seconds: float, path: str) -> None:
    """CPU ms per simulated second of each of PARTS during one capture, and the capture's whole."""
    import importlib  # deferred: only for --parts

    spent = dict.fromkeys([what for what, _, _ in PARTS], 0.0)
    originals = []
    for what, owner, name in PARTS:
        module, _, cls = owner.partition(":")
        holder = getattr(importlib.import_module(module), cls) if cls else importlib.import_module(module)
        originals.append((holder, name, holder.__dict__[name]))
        setattr(holder, name, _timed(spent, what, getattr(holder, name)))
    try:
        simulated, _, _, cpu, _ = record_capture(out, seconds, path)
    finally:
        for holder, name, original in originals:
            setattr(holder, name, original)
    per_s = {what: ms / simulated * 1e3 for what, ms in spent.items()}
    rest = cpu / simulated * 1e3 - sum(per_s[what] for what, _, _ in PARTS[:3])
    print(f"CPU ms per simulated second, magnetometer through the {path} ({simulated / cpu:.0f}x real time by CPU):")
    for what, ms in [*per_s.items(), ("the loop's own rest", rest), ("the whole capture", cpu / simulated * 1e3)]:
        print(f"  {what:55s} {ms:6.2f}")


# run by --compare in a fresh process, with the checkout to measure first on the path
COMPARE_CHILD = """
import json, sys, tempfile
from pathlib import Path
sys.path[:0] = [sys.argv[1], sys.argv[1] + "/benchmarks"]
import record_speed
with tempfile.TemporaryDirectory() as tmp:
    simulated, wall, _, cpu, *writer = record_speed.record_capture(Path(tmp) / "run", float(sys.argv[2]), "bypass")
writer_s = writer[0] if writer and writer[0] else 0.0  # (a checkout before the writer process returns four)
print(json.dumps({"cpu_ms_per_s": cpu / simulated * 1e3, "wall_ms_per_s": wall / simulated * 1e3,
                  "writer_cpu_ms_per_s": writer_s / simulated * 1e3}))
"""


# run by --compare for a checkout without this benchmark (older than it: the code issue 12 measured), with the
# checkout first on the path: its emulated bench record's capture step timed as record_capture times it (from
# the capture's start to its end, a log writer process, where there is one, caught up before and after), through
# that checkout's own procedure and profile: its set-up as this code has it, or as the issue's code had it
ANY_CHECKOUT_CHILD = """
import json, sys, tempfile, time
from pathlib import Path
sys.path[:0] = [sys.argv[1]]
from fixtures import DEFAULT_PROFILE
from fixtures.profile import load_profile
seconds, out = float(sys.argv[2]), Path(tempfile.mkdtemp()) / "run"
try:
    import procedures
    from bench.run.runner import execute
    from bench.run.session import emulated_setup
    from procedures.record.descriptor import RecordOptions
    setup, _ = emulated_setup(procedures.get("record"), load_profile(DEFAULT_PROFILE), out, seed=1,
                              options=RecordOptions(duration_s=seconds))
except ImportError:  # the modules as they were before the restructuring of issue 11
    from bench.runner import execute
    from bench.session import ProcedureOptions, emulated_setup
    setup, _ = emulated_setup("record", load_profile(DEFAULT_PROFILE), out, seed=1,
                              options=ProcedureOptions(duration_s=seconds))
capture, spent = setup.procedure.capture, {}
def timed_capture(ctx):
    caught_up = getattr(ctx.log, "writer_cpu_time_s", lambda: 0.0)
    writer0 = caught_up() or 0.0
    t0, wall0, cpu0 = ctx.clock.now(), time.perf_counter(), time.process_time()
    capture(ctx)
    writer = (caught_up() or 0.0) - writer0
    spent.update(wall=time.perf_counter() - wall0, cpu=time.process_time() - cpu0, writer=writer,
                 simulated=ctx.clock.now() - t0)
setup.procedure.capture = timed_capture
if execute(setup).outcome.value != "PASS":
    raise SystemExit("the recording did not pass")
simulated = spent["simulated"]
print(json.dumps({"cpu_ms_per_s": spent["cpu"] / simulated * 1e3, "wall_ms_per_s": spent["wall"] / simulated * 1e3,
                  "writer_cpu_ms_per_s": spent["writer"] / simulated * 1e3}))
"""
# The code issue 12 was written against (the 2026-12-15 code, before issues 10 and 11), and what the issue measured
# of it on its own machine: its emulated bench record at 22x real time, its IMU-only loop at 57-60x
# (benchmarks/six_position_speed.py's acquisition). The same code run here in the same minutes says how fast this
# host is against that machine.
ISSUE_COMMIT = "6d50451"
ISSUE_RECORD_X = 22.0
ISSUE_IMU_ONLY_X = (57.0, 60.0)


def issue_checkout(into: Path, required: bool = True) -> Path | None:
    """The code issue 12 measured, extracted from this repository's history (``git archive``: no worktree made);
    without that history, an exit naming it, or None when not ``required``."""
    root = Path(__file__).resolve().parents[1]
    try:
        archive = subprocess.run(["git", "-C", str(root), "archive", ISSUE_COMMIT], capture_output=True)
    except FileNotFoundError:  # no git
        archive = None
    if archive is None or archive.returncode:
        if not required:
            return None
        why = "git is not installed" if archive is None else archive.stderr.decode(errors="replace").strip()
        raise SystemExit(f"--against-issue needs this repository's history (commit {ISSUE_COMMIT}): {why}")
    into.mkdir(parents=True, exist_ok=True)
    with tarfile.open(fileobj=io.BytesIO(archive.stdout)) as files:  # our own history: its paths stay inside
        files.extractall(into, **({"filter": "data"} if hasattr(tarfile, "data_filter") else {}))
    return into


def fresh_capture(checkout: Path, seconds: float) -> dict:
    """The bypass capture of ``checkout`` in a fresh process: its wall and CPU ms per simulated second."""
    child = COMPARE_CHILD if (checkout / "benchmarks" / "record_speed.py").exists() else ANY_CHECKOUT_CHILD
    done = subprocess.run([sys.executable, "-c", child, str(checkout), str(seconds)], cwd=checkout,
                          capture_output=True, text=True)
    if done.returncode:
        raise SystemExit(f"{checkout}: the capture failed: {done.stderr.strip().splitlines()[-1:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def issue_imu_only(checkout: Path, seconds: float) -> float:
    """The x real time of the IMU-only loop of the issue's code, by its own benchmark (six_position_speed.py's
    acquisition, as the issue measured it), in a fresh process."""
    done = subprocess.run([sys.executable, "benchmarks/six_position_speed.py", "--seconds", f"{seconds:g}"],
                          cwd=checkout, capture_output=True, text=True)
    line = next((line for line in done.stdout.splitlines() if line.startswith("acquisition")), None)
    if done.returncode or line is None:
        raise SystemExit(f"{checkout}: its IMU-only loop failed: {done.stderr.strip().splitlines()[-1:]}")
    return float(line.split("x real time")[0].rsplit(" ", 1)[-1])


def compare(checkouts: list[Path], seconds: float, repeats: int) -> dict[Path, dict]:
    """The bypass capture of each checkout in a fresh process, alternately; the best of ``repeats`` each (printed
    and returned)."""
    runs: dict[Path, list[dict]] = {c: [] for c in checkouts}
    for _ in range(repeats):
        for checkout in checkouts:
            runs[checkout].append(fresh_capture(checkout, seconds))
    for checkout, measured in runs.items():
        best = min(measured, key=lambda m: m["wall_ms_per_s"])
        writer = (f", the log's writer process {best['writer_cpu_ms_per_s']:.2f} ms beside it"
                  if best.get("writer_cpu_ms_per_s") else "")
        print(f"{checkout}: {best['wall_ms_per_s']:.2f} ms of wall time per simulated second, "
              f"{1e3 / best['wall_ms_per_s']:.0f}x real time; CPU {best['cpu_ms_per_s']:.2f} ms in the run process"
              f"{writer} (best of {repeats} by wall time, {seconds:g} s captures, bypass, run alternately)")
    return {checkout: min(measured, key=lambda m: m["wall_ms_per_s"]) for checkout, measured in runs.items()}


def against_issue(seconds: float, repeats: int) -> None:
    """This code beside the code issue 12 measured (its record and its IMU-only loop), run alternately, and what
    they say of the host (:func:`host_line`)."""
    with tempfile.TemporaryDirectory() as tmp:
        here, issue = Path(__file__).resolve().parents[1], issue_checkout(Path(tmp) / ISSUE_COMMIT)
        best = compare([here, issue], seconds, repeats)
        imu_only_x = max(issue_imu_only(issue, seconds) for _ in range(repeats))
    print(f"{issue}: its IMU-only loop {imu_only_x:.0f}x real time (best of {repeats}, its own six_position_speed.py)")
    print(host_line(1e3 / best[here]["wall_ms_per_s"], 1e3 / best[issue]["wall_ms_per_s"], imu_only_x))


def host_line(ours_x: float, issue_x: float, issue_imu_only_x: float) -> str:
    """What the issue's code measured here says of this host: the issue measured its record at ISSUE_RECORD_X and its
    IMU-only loop at ISSUE_IMU_ONLY_X on its own machine, so each one's ratio here (measured in the same minutes as
    ``ours_x``) is this host's speed against that machine's."""
    low, high = ISSUE_IMU_ONLY_X
    return (f"the issue's code: its record {issue_x:.1f}x here against {ISSUE_RECORD_X:g}x on the issue's machine, "
            f"its IMU-only loop {issue_imu_only_x:.0f}x against {low:g}-{high:g}x: this host runs at "
            f"{issue_x / ISSUE_RECORD_X:.0%} ({issue_imu_only_x / high:.0%}-{issue_imu_only_x / low:.0%}) of that "
            f"machine's speed; this code's record is {ours_x / issue_x:.1f} times the issue's, {ours_x:.0f}x here "
            f"(target >= 100x)")


# run by --instructions under callgrind, with the checkout to measure first on the path: the set-up and the
# capture of an emulated bench record, the process ended the moment the capture returns (nothing after it)
INSTRUCTIONS_CHILD = """
import dataclasses, os, sys, tempfile
from pathlib import Path
sys.path[:0] = [sys.argv[1]]
import procedures
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import DEFAULT_PROFILE
from fixtures.profile import load_profile
from procedures.record.descriptor import RecordOptions
profile = dataclasses.replace(load_profile(DEFAULT_PROFILE), magnetometer_path="bypass")
setup, _ = emulated_setup(procedures.get("record"), profile, Path(tempfile.mkdtemp()) / "run", seed=1,
                          options=RecordOptions(duration_s=float(sys.argv[2])))
capture = setup.procedure.capture
def capture_then_exit(ctx):
    ctx.log.writer_cpu_time_s()  # the writer process up first, as in the timed capture
    capture(ctx)
    os._exit(0)
setup.procedure.capture = capture_then_exit
execute(setup)
"""
INSTRUCTION_SPANS_S = (15.0, 45.0)  # simulated seconds of the two captures whose difference is counted

# run by --instructions in a fresh process (not under callgrind), with the checkout first on the path: the
# capture of an emulated bench record whose shipments to the log's writer process are also kept in a file, for
# the writer's own count (WRITER_CHILD replays them under callgrind)
SHIPMENTS_CHILD = """
import sys, tempfile
from pathlib import Path
sys.path[:0] = [sys.argv[1], sys.argv[1] + "/benchmarks"]
import bench.log.writer_process as writer_process
kept = open(sys.argv[3], "wb")
send = writer_process._Pipes.send
def send_and_keep(self, data):
    kept.write(data)
    return send(self, data)
writer_process._Pipes.send = send_and_keep
import record_speed
with tempfile.TemporaryDirectory() as tmp:
    record_speed.record_capture(Path(tmp) / "run", float(sys.argv[2]), "bypass")
kept.close()
"""
# the log's writer process as bench.log.writer_process starts it, its requests read from a file, its file /dev/null
WRITER_CHILD = ("import sys; sys.path[:0] = [sys.argv[1]]; from bench.log.writer_child import main; "
                "from bench.log.runlog import CHUNK_BYTES; sys.exit(main([sys.argv[2], str(CHUNK_BYTES)]))")


def _instructions(checkout: Path, seconds: float) -> int:
    """The instructions callgrind counts in the run process of an emulated ``bench record`` of ``seconds`` up to
    the end of its capture (its log's writer process, a child, is not counted)."""
    done = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable, "-c",
                           INSTRUCTIONS_CHILD, str(checkout), str(seconds)], cwd=checkout, capture_output=True,
                          text=True, env={**os.environ, "PYTHONHASHSEED": "0"})
    counted = [line for line in done.stderr.splitlines() if "Collected :" in line]
    if not counted:
        raise SystemExit(f"{checkout}: callgrind counted nothing: {done.stderr.strip().splitlines()[-1:]}")
    return int(counted[-1].split(":")[-1].strip())


def _writer_instructions(checkout: Path, seconds: float) -> int:
    """The instructions callgrind counts in the log's writer process of an emulated ``bench record`` of ``seconds``
    (start-up included): the capture's shipments kept in a file by a fresh run, then replayed to a writer
    process under callgrind (its replies and its file go to /dev/null)."""
    with tempfile.TemporaryDirectory() as tmp:
        shipments = Path(tmp) / "shipments"
        done = subprocess.run([sys.executable, "-c", SHIPMENTS_CHILD, str(checkout), str(seconds), str(shipments)],
                              cwd=checkout, capture_output=True, text=True)
        if done.returncode:
            raise SystemExit(f"{checkout}: the capture failed: {done.stderr.strip().splitlines()[-1:]}")
        with open(shipments, "rb") as requests, open(os.devnull, "wb") as sink:
            done = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable,
                                   "-c", WRITER_CHILD, str(checkout), str(sink.fileno())], cwd=checkout,
                                  stdin=requests, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                                  pass_fds=(sink.fileno(),), env={**os.environ, "PYTHONHASHSEED": "0"})
    counted = [line for line in done.stderr.splitlines() if "Collected :" in line]
    if not counted:
        raise SystemExit(f"{checkout}: callgrind counted nothing in the writer: "
                         f"{done.stderr.strip().splitlines()[-1:]}")
    return int(counted[-1].split(":")[-1].strip())


def instructions(checkouts: list[Path]) -> None:
    """Instructions per simulated second of the capture, each checkout's: the difference between a 45 s and a 15 s
    capture (the set-up and the imports cancel out), counted by callgrind, so the host's load and speed do not
    enter (the wall and CPU figures of this machine move by a fifth within the hour)."""
    if shutil.which("valgrind") is None:
        raise SystemExit("--instructions needs valgrind (apt install valgrind): it counts the instructions")
    jobs = [(count, checkout, seconds) for checkout in checkouts for seconds in INSTRUCTION_SPANS_S
            for count in (_instructions, _writer_instructions)]
    with concurrent.futures.ThreadPoolExecutor(max_workers=2) as pool:  # each a process; their counts are exact
        counts = dict(zip(jobs, pool.map(lambda job: job[0](*job[1:]), jobs), strict=True))
    span = INSTRUCTION_SPANS_S[1] - INSTRUCTION_SPANS_S[0]
    for checkout in checkouts:
        run, writer = ((counts[count, checkout, INSTRUCTION_SPANS_S[1]] - counts[count, checkout,
                                                                                 INSTRUCTION_SPANS_S[0]]) / span
                       for count in (_instructions, _writer_instructions))
        print(f"{checkout}: {run / 1e6:.2f} M instructions per simulated second in the run process's capture, "
              f"{writer / 1e6:.2f} M in the log's writer process (bypass; callgrind, a {INSTRUCTION_SPANS_S[1]:g} s "
              f"capture less a {INSTRUCTION_SPANS_S[0]:g} s one)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="simulated recording time (s)")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each; the best is printed")
    parser.add_argument("--profile", action="store_true", help="print where the recording's time goes (cProfile)")
    parser.add_argument("--sort", default="cumulative", help="with --profile: cProfile sort key")
    parser.add_argument("--path", default="bypass", choices=("bypass", "i2c-master"),
                        help="with --profile or --parts: the magnetometer path")
    parser.add_argument("--parts", action="store_true", help="print the CPU ms per simulated second of each part")
    parser.add_argument("--layers", action="store_true", help="print the us per transaction at each layer")
    parser.add_argument("--against-issue", action="store_true",
                        help=f"side by side with the code issue 12 measured (commit {ISSUE_COMMIT}, from git history)")
    parser.add_argument("--compare", type=Path, metavar="CHECKOUT",
                        help="the bypass capture of this checkout and of CHECKOUT, alternately, side by side")
    parser.add_argument("--instructions", action="store_true",
                        help="the capture's instructions per simulated second (callgrind; with --compare, both)")
    args = parser.parse_args()
    if args.instructions:
        here = [Path(__file__).resolve().parents[1]]
        instructions(here + ([args.compare.resolve()] if args.compare else []))
        return
    if args.compare:
        compare([Path(__file__).resolve().parents[1], args.compare.resolve()], args.seconds, args.repeats)
        return
    if args.against_issue:
        against_issue(args.seconds, args.repeats)
        return
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        if args.layers:
            print_layers(tmp / "layers")
            return
        if args.parts:
            print_parts(tmp / "parts", args.seconds, args.path)
            return
        if args.profile:
            import cProfile  # deferred: only for --profile
            import pstats

            with cProfile.Profile() as prof:
                record_capture(tmp / "profiled", args.seconds, args.path)
            pstats.Stats(prof).sort_stats(args.sort).print_stats(45)
            return
        records: dict[str, list] = {"bypass": [], "i2c-master": []}
        baselines, issue_runs, issue_imu_only_x = [], [], []
        issue = issue_checkout(tmp / ISSUE_COMMIT, required=False)
        for i in range(args.repeats):  # each kind once a round: the host's speed, which drifts, shared alike
            for path, runs in records.items():
                runs.append(record_capture(tmp / f"{path}{i}", args.seconds, path))
            baselines.append(imu_only(tmp, args.seconds))
            if issue is not None:
                issue_runs.append(fresh_capture(issue, args.seconds))
                issue_imu_only_x.append(issue_imu_only(issue, args.seconds))
    for path, runs in records.items():
        simulated, wall, counts, cpu, writer_s = min(runs, key=lambda r: r[1] / r[0])
        writer = ("; the log's writer process, on the other core, "
                  f"{writer_s / simulated * 1e3:.1f} ms" if writer_s else "; the log written in the run process")
        print(f"bench record --emulate, every sensor, magnetometer through the {path}: simulated {simulated:.1f} s "
              f"in {wall:.2f} s of wall time, {simulated / wall:.0f}x real time (target >= 100x); CPU per "
              f"simulated second: the run process {cpu / simulated * 1e3:.1f} ms ({simulated / cpu:.0f}x by "
              f"it, which a loaded machine inflates less){writer}; {counts['imu']} IMU samples, "
              f"{counts['mag']} magnetometer samples, {counts['light']} light readings, "
              f"{counts['fifo_overflows']} overflows")
    b_sim, b_wall, b_cpu = min(baselines, key=lambda r: r[1] / r[0])
    print(f"baseline, the IMU-only loop (FIFO into the log every 10 ms, nothing else): simulated {b_sim:.1f} s in "
          f"{b_wall:.2f} s, {b_sim / b_wall:.0f}x real time ({b_sim / b_cpu:.0f}x by CPU time, "
          f"{b_cpu / b_sim * 1e3:.1f} ms of CPU per simulated second)")
    if issue_runs:
        best = min(issue_runs, key=lambda m: m["wall_ms_per_s"])
        simulated, wall, *_ = min(records["bypass"], key=lambda r: r[1] / r[0])
        print(f"baseline, the code issue 12 measured ({ISSUE_COMMIT}, in fresh processes): its bench record "
              f"{1e3 / best['wall_ms_per_s']:.1f}x real time, its IMU-only loop {max(issue_imu_only_x):.0f}x")
        print(host_line(simulated / wall, 1e3 / best["wall_ms_per_s"], max(issue_imu_only_x)))
    else:
        print(f"(the code issue 12 measured, commit {ISSUE_COMMIT}, is not in this checkout's history: not run)")


if __name__ == "__main__":
    main()
