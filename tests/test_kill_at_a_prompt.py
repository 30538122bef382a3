"""A run killed while it waits for the technician keeps everything it logged before the question: the log is
flushed before the bench waits, so the README's "a SIGKILL loses at most the last second" holds at a prompt too
(no message comes to trigger the once-a-second flush while the bench waits)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from mcap.reader import make_reader

from bench.log.recover import recover
from tests.stdout_wait import read_until

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "COLUMNS": "200", "PYTHONPATH": str(ROOT)}


def test_a_run_killed_at_its_first_prompt_keeps_what_came_before(tmp_path):
    proc = subprocess.Popen([sys.executable, "-m", "bench", "run", "six-position", "--emulate", "--seed", "1",
                             "--out", "runs"], cwd=tmp_path, env=ENV, stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        read_until(proc, "Enter", timeout_s=120)  # the first placement prompt
        time.sleep(1.5)  # waiting at the prompt longer than the flush interval
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    finally:
        proc.kill()
        proc.stdin.close()
        proc.stdout.close()
        proc.stderr.close()
    (log,) = (tmp_path / "runs").glob("*/run.mcap")
    recover(log, tmp_path / "saved.mcap")
    with open(tmp_path / "saved.mcap", "rb") as fh:
        saved = [(ch.topic, json.loads(m.data)) for _, ch, m in make_reader(fh).iter_messages()]
    events = [m["event"] for topic, m in saved if topic == "/procedure/event"]
    # the steps before the first placement: the chips identified over the bus, the first position's step begun
    assert {"step_started", "identified", "step_ended"} <= set(events)
    assert sum(topic == "/bus/transaction" for topic, _ in saved) > 10
