"""The IMU's samples as the log holds them since 0.3: one /imu/samples message per FIFO drain, as columns.

Its JSON is made by hand for speed, so it is held here to what ``json.dumps`` makes of the same message;
read back sample by sample it gives exactly the per-sample /imu/sample messages an older log holds; and a
message whose columns do not line up is refused with the column named.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from bench.cli.app import main
from bench.log.imu_samples import BatchEncoder, PackedDrains, batch_length, packed_drain, packed_frames, per_sample
from bench.log.schema import IMU_SAMPLES
from bench.log.values import LogValueError, validate_message
from drivers.mpu9250 import MPU9250, ImuConfig
from tests.conftest import DATA
from tests.logged import drain_samples, messages


def drain(n: int = 30, seed: int = 4):
    rng = np.random.default_rng(seed)
    accel = rng.integers(-32768, 32768, (n, 3))
    accel[:5] = [[0, 0, 16384], [-1, 1, 0], [0, -32768, 32767], [3, 3, 3], [0, 0, 16384]]  # repeats and edges
    gyro = rng.integers(-40, 40, (n, 3))
    temperature = rng.integers(-500, 3000, n)
    times = (1.8e9 + np.arange(n) * 1e-3).tolist()
    return times, accel, gyro, temperature, accel / 16384.0, gyro / 131.0, temperature / 333.87 + 21.0


def as_dict(position, phase, times, accel, gyro, temperature, accel_g, gyro_dps, temperature_c) -> dict:
    def xyz(a):
        return {axis: a[:, i].tolist() for i, axis in enumerate("xyz")}
    return {"source": "fifo", "position": position, "phase": phase, "sample_time": times,
            "accel_counts": xyz(accel), "gyro_counts": xyz(gyro), "temperature_counts": temperature.tolist(),
            "accel_g": xyz(accel_g), "gyro_dps": xyz(gyro_dps), "temperature_c": temperature_c.tolist()}


@pytest.mark.parametrize("position, phase", [("+Z up", "capture"), ("", "record"), ('q"uote\\', "ünï")])
def test_a_drain_s_json_is_what_json_dumps_makes_of_its_message(position, phase):
    columns = drain()
    encoder = BatchEncoder()
    expected = json.dumps(as_dict(position, phase, *columns), separators=(",", ":")).encode()
    assert encoder.encode("fifo", position, phase, *columns) == expected
    assert encoder.encode("fifo", position, phase, *columns) == expected  # every repr from the cache now


def test_a_drain_after_the_range_changed_is_still_what_json_dumps_makes():
    # the texts are cached by count: the same counts scaled for another range must not give the old texts
    times, accel, gyro, temperature, _, _, temperature_c = drain()
    encoder = BatchEncoder()
    for lsb_per_g, lsb_per_dps in ((16384.0, 131.0), (2048.0, 16.4), (16384.0, 131.0)):
        columns = (times, accel, gyro, temperature, accel / lsb_per_g, gyro / lsb_per_dps, temperature_c)
        expected = json.dumps(as_dict("", "record", *columns), separators=(",", ":")).encode()
        assert encoder.encode("fifo", "", "record", *columns) == expected


def test_counts_beyond_sixteen_bits_are_written_as_they_are():
    times, accel, gyro, temperature, accel_g, gyro_dps, temperature_c = drain(6)
    accel[0, 0], gyro[1, 2] = 70000, -40000  # no chip makes them: a reader's validation refuses them, not the writer
    columns = (times, accel, gyro, temperature, accel_g, gyro_dps, temperature_c)
    expected = json.dumps(as_dict("", "record", *columns), separators=(",", ":")).encode()
    assert BatchEncoder().encode("fifo", "", "record", *columns) == expected


def test_a_packed_drain_gives_the_drain_s_message_exactly():
    times, *arrays = drain()
    packed = packed_drain(np.array(times), *arrays)
    assert PackedDrains().encode("fifo", "+X up", "capture", packed) == BatchEncoder().encode(
        "fifo", "+X up", "capture", times, *arrays)


def test_read_back_sample_by_sample_a_drain_is_the_older_logs_per_sample_messages():
    times, accel, gyro, temperature, accel_g, gyro_dps, temperature_c = columns = drain()
    message = json.loads(BatchEncoder().encode("fifo", "-Y up", "capture", *columns))
    older = [{"sample_time": times[i], "source": "fifo", "accel_counts": accel[i].tolist(),
              "gyro_counts": gyro[i].tolist(), "temperature_counts": int(temperature[i]),
              "accel_g": accel_g[i].tolist(), "gyro_dps": gyro_dps[i].tolist(),
              "temperature_c": float(temperature_c[i]), "position": "-Y up", "phase": "capture"}
             for i in range(len(times))]
    samples = per_sample(validate_message("/imu/samples", message, "here"))
    assert samples == older
    assert [json.dumps(s) for s in samples] == [json.dumps(s) for s in older]  # the keys in the same order too
    assert drain_samples(message) == older  # the tests' own reader, written from the schema, agrees
    assert batch_length(message) == len(times)


def test_columns_of_different_lengths_are_refused_naming_the_column():
    message = json.loads(BatchEncoder().encode("fifo", "", "record", *drain(5)))
    message["gyro_dps"]["z"].pop()
    with pytest.raises(LogValueError, match=r"^log\.mcap: message 3 has 4 samples in gyro_dps\.z where sample_time "
                                            r"has 5 \(element i of every column is sample i\): the log is damaged or "
                                            r"was not written by adcs-bench$"):
        validate_message("/imu/samples", message, "log.mcap: message 3")


@pytest.mark.parametrize("change", [lambda m: m["accel_counts"]["x"].__setitem__(0, 40000),
                                    lambda m: m["sample_time"].__setitem__(1, 1e300),
                                    lambda m: m.__setitem__("sample_time", []),
                                    lambda m: m["accel_g"].pop("y"),
                                    lambda m: m.__setitem__("source", "dma")])
def test_a_value_the_chip_cannot_have_made_is_refused(change):
    message = json.loads(BatchEncoder().encode("fifo", "", "record", *drain(5)))
    validate_message("/imu/samples", message, "here")
    change(message)
    with pytest.raises(LogValueError, match="here (has|lacks) .*: the log is damaged"):
        validate_message("/imu/samples", message, "here")


def test_the_schema_describes_the_columns_for_an_independent_reader():
    schema = IMU_SAMPLES.schema
    assert schema["properties"]["accel_g"]["required"] == ["x", "y", "z"]
    assert schema["properties"]["sample_time"]["type"] == "array"
    assert "/imu/samples.accel_g.x[:]" in schema["title"]  # how Foxglove plots it, said where a reader looks


NEW_LOG = DATA / "logs" / "record_emulated_batched.mcap"
OLD_LOG = DATA / "logs" / "six_position_emulated_crc.mcap"


def test_info_says_the_drains_topic_holds_a_message_per_drain_and_how_to_get_its_samples(capsys):
    assert main(["log", "info", str(NEW_LOG)]) == 0
    assert "/imu/samples holds a message per FIFO drain" in capsys.readouterr().out
    assert main(["log", "info", str(OLD_LOG)]) == 0
    assert "per FIFO drain" not in capsys.readouterr().out


def test_export_of_either_imu_topic_gives_a_row_per_sample_with_the_older_columns(tmp_path, capsys):
    rows = {}
    for topic in ("/imu/samples", "/imu/sample"):
        out = tmp_path / f"{topic.count('s')}.csv"
        assert main(["log", "export", str(NEW_LOG), "--topic", topic, "-o", str(out)]) == 0
        rows[topic] = list(csv.DictReader(out.open()))
        assert f"exported {len(rows[topic])} samples of {topic}" in capsys.readouterr().out
    assert rows["/imu/samples"] == rows["/imu/sample"] and len(rows["/imu/sample"]) >= 990  # 1 s at 1 kHz
    old = tmp_path / "old.csv"
    assert main(["log", "export", str(OLD_LOG), "--topic", "/imu/sample", "-o", str(old)]) == 0
    assert list(csv.DictReader(old.open())).pop().keys() == rows["/imu/sample"][0].keys()


def test_a_vector_s_component_is_plotted_by_its_axis_letter_as_by_its_index(tmp_path, capsys):
    for field in ("accel_g.z", "accel_g.2"):
        assert main(["log", "plot", str(NEW_LOG), "--topic", "/imu/samples", "--field", field,
                     "-o", str(tmp_path / f"{field}.png")]) == 0
    said = capsys.readouterr().out
    assert said.count(f"({len(messages(NEW_LOG, '/imu/sample'))} points)") == 2


def test_a_drain_packed_as_the_fifo_s_frames_gives_the_message_of_its_columns():
    # the stream packs the driver's (n, 7) counts and values as they are (FIFO order: accel, temperature, gyro);
    # the message must be the one its columns (views of them) make
    times, accel, gyro, temperature, *_ = drain()
    frames = np.concatenate((accel, temperature[:, None], gyro), axis=1)
    imu = MPU9250(bus=None, clock=None)
    imu.config = ImuConfig(accel_range_g=4, gyro_range_dps=500)
    values = imu.physical_frames(frames)
    columns = (times, frames[:, 0:3], frames[:, 4:7], frames[:, 3], values[:, 0:3], values[:, 4:7], values[:, 3])
    expected = json.dumps(as_dict("", "record", *columns), separators=(",", ":")).encode()
    assert PackedDrains().encode("fifo", "", "record", packed_frames(np.array(times), frames, values)) == expected
