"""Issue 13's MCAP time contract, read side: a log whose log_time is when the bench received each message
(monotonic per file, later than the sample) and whose publish_time is the sensor's sample time reads, re-analyses,
replays, plots and exports as the same log written before, where both times are the sample's time.

The copy below is what such a log looks like: the sample topics received 1 to 40 ms after their sample time
(so within a topic, the receive order is not the sample order), the other messages 0.5 ms after they were
logged, and the file in receive order. Every reader that wants a sample's time uses publish_time.
"""

from __future__ import annotations

import csv
import io
import json
import random
from pathlib import Path

import matplotlib.axes
import numpy as np
import pytest
from mcap.writer import CompressionType, Writer

import procedures
from bench.cli.app import main
from bench.log.logfile import iter_topic_times, read_metadata
from bench.log.mcap_reader import McapFile
from bench.log.reanalysis import _read, reanalyze
from bench.log.replay import compare_with_recording, replay_setup
from bench.run.records import Outcome
from bench.run.runner import execute
from tests.conftest import DATA

LOGS = DATA / "logs"
SAMPLE_TOPICS = {"/imu/sample", "/mag/sample", "/light/reading", "/bus/transaction"}
RECORDED = [("six-position", "six_position_emulated_crc.mcap"), ("sun-vector", "sun_vector_emulated_crc.mcap"),
            ("attitude-check", "attitude_check_emulated_crc.mcap")]


def received_copy(src: Path, dst: Path, seed: int = 0) -> Path:
    """``src`` written again as a log written since issue 13 would be: log_time the receive time, publish_time
    the logged (sample) time, messages in receive order."""
    rng = random.Random(seed)
    with McapFile(src) as mcap:
        summary = mcap.summary()
        messages = list(mcap.messages(summary, summary.channels, log_time_order=False))
        schemas, channels = summary.schemas, summary.channels
    received = []
    for m in messages:
        delay_ns = rng.randint(1_000_000, 40_000_000) if channels[m.channel_id].topic in SAMPLE_TOPICS else 500_000
        received.append((m.log_time + delay_ns, m))
    received.sort(key=lambda item: item[0])  # stable: ties stay in file order
    with dst.open("wb") as fh:
        writer = Writer(fh, compression=CompressionType.ZSTD, enable_crcs=True, enable_data_crcs=True)
        writer.start("", "adcs-bench test: receive-time copy")
        schema_ids = {sid: writer.register_schema(s.name, s.encoding, s.data) for sid, s in schemas.items()}
        channel_ids = {cid: writer.register_channel(c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0),
                                                    dict(c.metadata)) for cid, c in channels.items()}
        for log_time, m in received:
            writer.add_message(channel_ids[m.channel_id], log_time, m.data, m.log_time, m.sequence)
        for name, metadata in read_metadata(src).items():
            writer.add_metadata(name, metadata)
        writer.finish()
    return dst


@pytest.fixture(scope="module")
def copies(tmp_path_factory):
    folder = tmp_path_factory.mktemp("received")
    return {name: received_copy(LOGS / name, folder / name, seed) for seed, (_, name) in enumerate(RECORDED)}


def _times(path: Path, topic: str) -> list[tuple[int, int]]:
    return [(log, publish) for log, publish, _ in iter_topic_times(path, topic)]


@pytest.mark.parametrize("name", [n for _, n in RECORDED])
def test_the_copy_is_a_receive_time_log(copies, name):
    with McapFile(copies[name]) as mcap:
        summary = mcap.summary()
        log_times = [m.log_time for m in mcap.messages(summary, summary.channels, log_time_order=False)]
    assert log_times == sorted(log_times)  # monotonic per file, as the writer now writes it
    samples = _times(copies[name], "/bus/transaction")
    assert all(log > publish for log, publish in samples)
    publish = [p for _, p in samples]
    assert publish != sorted(publish)  # received out of sample order: the readers must sort by publish time
    assert sorted(publish) == sorted(log for log, _ in _times(LOGS / name, "/bus/transaction"))


@pytest.mark.parametrize("name", [n for _, n in RECORDED])
def test_a_receive_time_log_reanalyses_to_the_same_measurements(copies, name):
    before, after = reanalyze(LOGS / name, procedures.find), reanalyze(copies[name], procedures.find)
    assert [(r.name, r.recomputed, r.recomputed_outcome) for r in after.rows] == \
        [(r.name, r.recomputed, r.recomputed_outcome) for r in before.rows]
    assert after.rows and all(r.identical for r in after.rows) and not after.outcome_changed


def test_the_captures_come_in_sample_order_whatever_the_receive_order(copies):
    name = "six_position_emulated_crc.mcap"
    before, after = _read(LOGS / name, procedures.find), _read(copies[name], procedures.find)
    for position in ("+Z up", "-Z up", "+X up"):
        (t0, a0), (t1, a1) = before["/imu/sample"].at(position), after["/imu/sample"].at(position)
        assert len(t0) > 100 and np.array_equal(t0, t1) and np.array_equal(a0, a1)
        assert np.all(np.diff(t1) > 0)
    for topic in ("/procedure/event", "/measurement", "/result"):
        assert after[topic] == before[topic]


@pytest.mark.parametrize("procedure, name", RECORDED, ids=[n for _, n in RECORDED])
def test_a_receive_time_log_replays_to_the_same_result(copies, tmp_path, procedure, name):
    setup, recording = replay_setup(copies[name], procedures.get(procedure), tmp_path)
    result = execute(setup)
    assert result.outcome is Outcome.PASS
    assert compare_with_recording(result.result, recording) == []


def _export(path: Path, fmt: str, folder: Path) -> str:
    folder.mkdir(exist_ok=True)
    out = folder / f"{path.stem}.{fmt}"
    assert main(["log", "export", str(path), "--topic", "/imu/sample", "--format", fmt, "-o", str(out)]) == 0
    return out.read_text()


def test_export_gives_the_publish_time_beside_the_log_time(copies, tmp_path):
    name = "six_position_emulated_crc.mcap"
    old = [json.loads(line) for line in _export(LOGS / name, "jsonl", tmp_path / "old").splitlines()]
    assert old and all(r["publish_time_ns"] == r["log_time_ns"] == round(r["sample_time"] * 1e9) for r in old)
    new = [json.loads(line) for line in _export(copies[name], "jsonl", tmp_path / "new").splitlines()]
    assert all(r["log_time_ns"] > r["publish_time_ns"] == round(r["sample_time"] * 1e9) for r in new)
    rows = list(csv.DictReader(io.StringIO(_export(copies[name], "csv", tmp_path / "csv"))))
    assert list(rows[0])[:2] == ["log_time_ns", "publish_time_ns"]
    assert [int(r["publish_time_ns"]) for r in rows] == [r["publish_time_ns"] for r in new]


def test_plot_draws_samples_at_their_sample_time_in_sample_order(copies, tmp_path, monkeypatch):
    drawn = []
    real = matplotlib.axes.Axes.plot
    monkeypatch.setattr(matplotlib.axes.Axes, "plot",
                        lambda ax, x, *a, **k: drawn.append(list(x)) or real(ax, x, *a, **k))
    name = "six_position_emulated_crc.mcap"
    for path in (LOGS / name, copies[name]):
        assert main(["log", "plot", str(path), "--topic", "/imu/sample", "--field", "temperature_c",
                     "-o", str(tmp_path / f"{len(drawn)}.png")]) == 0
    assert len(drawn) == 2 and len(drawn[0]) > 1000
    assert drawn[1] == drawn[0] and drawn[0] == sorted(drawn[0])
