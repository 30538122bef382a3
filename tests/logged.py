"""A run log's messages read with the ``mcap`` package alone (not the bench's own reader), for tests.

The IMU's samples are in one /imu/samples message per FIFO drain (columns: element i of every array is sample
i, vectors as {"x": [...], "y": [...], "z": [...]}), as the schema in bench.log.schema describes them; a test
asks for ``"/imu/sample"`` and gets them one by one in the older per-sample shape, written here from that
description, not with bench.log.imu_samples, so that the bench's own expansion is checked against it.
"""

from __future__ import annotations

import json

from mcap.reader import make_reader

AXES = ("x", "y", "z")
VECTORS = ("accel_counts", "gyro_counts", "accel_g", "gyro_dps")
SCALARS = ("sample_time", "temperature_counts", "temperature_c")


def drain_samples(batch: dict) -> list[dict]:
    """The samples of one /imu/samples message, each as an /imu/sample message of an older log."""
    n = len(batch["sample_time"])
    assert all(len(batch[k]) == n for k in SCALARS) and all(len(batch[k][a]) == n for k in VECTORS for a in AXES)
    return [{"sample_time": batch["sample_time"][i], "source": batch["source"],
             **{k: [batch[k][a][i] for a in AXES] for k in ("accel_counts", "gyro_counts")},
             "temperature_counts": batch["temperature_counts"][i],
             **{k: [batch[k][a][i] for a in AXES] for k in ("accel_g", "gyro_dps")},
             "temperature_c": batch["temperature_c"][i], "position": batch["position"], "phase": batch["phase"]}
            for i in range(n)]


def timed_messages(path, topic: str) -> list[tuple[int, int, dict]]:
    """(log time ns, publish time ns, message) of ``topic`` in log-time order; ``"/imu/sample"``: every IMU
    sample, from /imu/samples, each published at its own sample time (rounded to the ns)."""
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        if topic != "/imu/sample":
            return [(m.log_time, m.publish_time, json.loads(m.data))
                    for _, _, m in reader.iter_messages(topics=[topic])]
        return [(m.log_time, round(sample["sample_time"] * 1e9), sample)
                for _, _, m in reader.iter_messages(topics=["/imu/samples"])
                for sample in drain_samples(json.loads(m.data))]


def messages(path, topic: str) -> list[dict]:
    """The messages of ``topic`` in log-time order (``"/imu/sample"``: every IMU sample, see timed_messages)."""
    return [message for _, _, message in timed_messages(path, topic)]
