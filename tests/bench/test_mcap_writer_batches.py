"""The MCAP writer's queue-at-once path (``add_batches``, what the run log drains its queue through) writes the
file that one ``add_messages`` call per batch writes: the same records, sequence numbers, message indexes,
chunk boundaries and time spans, byte for byte; and the mcap package's own reader reads every message back."""

from __future__ import annotations

import io

from mcap.reader import make_reader

from bench.log.mcap_writer import McapWriter


def _batches() -> list[tuple[int, list[int], list[int], list[bytes]]]:
    """Three channels interleaved: many one-message batches (bus transactions), some of 20 (a FIFO drain)
    published before they were logged, and an empty one."""
    out = []
    for i in range(400):
        t = 1_800_000_000_000_000_000 + i * 10_000_000
        out.append((1, [t], [t], [b'{"seq":%d}' % i]))
        if i % 3 == 0:
            times = [t + k for k in range(20)]
            out.append((2, times, [x - 20_000_000 for x in times], [b'{"sample":%d}' % k * 5 for k in range(20)]))
        if i % 7 == 0:
            out.append((3, [t - 5_000_000], [t - 5_000_000], [b"{}"]))
        if i == 13:
            out.append((3, [], [], []))
    return out


def _writer(stream) -> McapWriter:
    writer = McapWriter(stream, chunk_size=4096)  # small chunks: the batches cross many chunk boundaries
    writer.start("adcs-bench", "test")
    schema = writer.register_schema("s", "jsonschema", b"{}")
    for topic in ("/a", "/b", "/c"):
        writer.register_channel(topic, "json", schema)
    return writer


def test_the_queue_at_once_writes_the_file_one_call_per_batch_writes():
    one_by_one, at_once = io.BytesIO(), io.BytesIO()
    writer = _writer(one_by_one)
    sequences = {1: 0, 2: 0, 3: 0}
    for channel, log_ns, publish_ns, payloads in _batches():
        writer.add_messages(channel, sequences[channel], log_ns, payloads, publish_ns)
        sequences[channel] += len(payloads)
    writer.finish()
    writer = _writer(at_once)
    moved = {1: 0, 2: 0, 3: 0}
    batches = _batches()
    writer.add_batches(batches[:250], moved)
    writer.add_batches(batches[250:], moved)
    writer.finish()
    assert moved == sequences == {1: 400, 2: 134 * 20, 3: 58}
    assert at_once.getvalue() == one_by_one.getvalue()
    at_once.seek(0)
    read = [(c.topic, m.sequence, m.log_time, m.publish_time, m.data)
            for _, c, m in make_reader(at_once).iter_messages(log_time_order=False)]
    sent = [(f"/{'abc'[ch - 1]}", t, p, d) for ch, ts, ps, ds in batches for t, p, d in zip(ts, ps, ds, strict=True)]
    assert [(topic, t, p, d) for topic, _, t, p, d in read] == sent
    assert [seq for topic, seq, *_ in read if topic == "/b"] == list(range(134 * 20))


def test_a_lone_message_entry_writes_what_a_batch_of_one_writes():
    """The run log queues a lone message (a bus transaction) as ``(channel, log ns, publish ns, payload)``, not
    as a batch of one: the file is the same, byte for byte, chunk boundaries and counts included, with lone
    messages and batches interleaved."""
    as_batches, as_entries = io.BytesIO(), io.BytesIO()
    batches = _batches()
    entries = [(ch, ts[0], ps[0], ds[0]) if len(ds) == 1 else (ch, ts, ps, ds) for ch, ts, ps, ds in batches]
    assert sum(type(e[1]) is int for e in entries) > 400  # most entries are lone messages
    for stream, queue in ((as_batches, batches), (as_entries, entries)):
        writer = _writer(stream)
        moved = {1: 0, 2: 0, 3: 0}
        for start in range(0, len(queue), 37):  # drained a few dozen entries at a time, as the run log does
            writer.add_batches(queue[start:start + 37], moved)
        writer.finish()
        assert moved == {1: 400, 2: 134 * 20, 3: 58}
    assert as_entries.getvalue() == as_batches.getvalue()
    as_entries.seek(0)
    assert len(make_reader(as_entries).get_summary().chunk_indexes) > 10
