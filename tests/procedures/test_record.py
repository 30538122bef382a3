"""Streaming capture: every sample accounted for, overflows and drops reported as such."""

import json

import pytest
from mcap.reader import make_reader

import procedures
from bench.run.records import Outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import DEFAULT_PROFILE
from fixtures.profile import load_profile
from procedures.record.descriptor import RecordOptions
from tests.logged import messages


def record(tmp_path, duration_s=3.0, rate_hz=1000.0, tweak=None):
    setup, bench = emulated_setup(procedures.get("record"), load_profile(DEFAULT_PROFILE), tmp_path, seed=2,
                                  options=RecordOptions(duration_s=duration_s, rate_hz=rate_hz))
    if tweak:
        tweak(setup.procedure)
    return execute(setup)


def topic_counts(path):
    with open(path, "rb") as fh:
        summary = make_reader(fh).get_summary()
    return {ch.topic: summary.statistics.channel_message_counts.get(cid, 0) for cid, ch in summary.channels.items()}


@pytest.mark.parametrize("rate_hz", [1000.0, 250.0])
def test_a_clean_recording_passes_with_every_sample_logged(tmp_path, rate_hz):
    result = record(tmp_path, 3.0, rate_hz)
    assert result.outcome is Outcome.PASS
    counts = topic_counts(result.run_dir / "run.mcap")
    assert len(messages(result.run_dir / "run.mcap", "/imu/sample")) == pytest.approx(3.0 * rate_hz,
                                                                                    abs=rate_hz * 0.04)
    assert counts["/imu/samples"] == pytest.approx(3.0 / 0.02, abs=2)  # a message per drain, every 20 ms
    assert counts["/mag/sample"] == pytest.approx(300, abs=5)  # 100 Hz
    # six faces integrating back to back, 153.6 ms each
    assert counts["/light/reading"] == pytest.approx(6 * 3.0 / 0.1536, abs=8)
    data = json.loads((result.run_dir / "result.json").read_text())["data"]
    assert data["imu_dropped_samples"] == 0


def test_magnetometer_samples_carry_the_field_in_the_accel_frame(tmp_path):
    result = record(tmp_path, 1.0)
    with open(result.run_dir / "run.mcap", "rb") as fh:
        samples = [json.loads(m.data) for _, _, m in make_reader(fh).iter_messages(topics=["/mag/sample"])]
    assert all(len(s["field_uT"]) == 3 and not s["overflow"] for s in samples)
    magnitude = sum(v * v for v in samples[10]["field_uT"]) ** 0.5
    assert 40 < magnitude < 70  # the lab's ~51 µT with the profile's hard and soft iron


def test_draining_the_fifo_too_slowly_is_an_error_of_the_bench_not_a_fail_of_the_unit(tmp_path):
    """Overflows mean the bench fell behind (a slow link or a busy host): the run is ERROR naming that, with
    the counts measured and the samples that arrived in the log, never a FAIL of a good unit (issue 10)."""
    def slow(procedure):
        procedure.drain_interval_s = 0.05  # the FIFO holds 36 ms at 1 kHz

    result = record(tmp_path, 2.0, tweak=slow)
    assert result.outcome is Outcome.ERROR
    assert "FIFO overflowed" in result.record.error and "could not keep up" in result.record.error
    assert "says nothing about the unit" in result.record.error
    values = {m.name: m.value for m in result.record.measurements}
    assert values["record.fifo_overflows"] > 10 and values["record.imu_dropped_samples"] > 500


def test_the_command_line_records(tmp_path, capsys):
    import os

    from bench.cli.app import main

    os.chdir(tmp_path)
    assert main(["record", "--duration", "2", "--rate", "500", "--emulate", "--auto", "--quiet"]) == 0
    assert "record.imu_dropped_samples" in capsys.readouterr().out
    assert main(["record", "--duration", "2", "--rate", "2000", "--emulate"]) == 2
    assert "--rate must be between 4 and 1000 Hz" in capsys.readouterr().err


def test_bench_run_record_takes_the_same_options_as_the_alias(tmp_path, capsys):
    import json
    import os

    from bench.cli.app import main

    os.chdir(tmp_path)
    assert main(["run", "record", "--duration", "1", "--rate", "250", "--emulate", "--auto", "--quiet",
                 "--out", "runs"]) == 0
    (folder,) = (tmp_path / "runs").iterdir()
    result = json.loads((folder / "result.json").read_text())
    assert result["procedure"] == "record" and result["data"]["imu_rate_hz"] == 250
    assert 0.9 < result["data"]["duration_s"] < 1.2
    capsys.readouterr()
    assert main(["run", "record", "--duration", "0", "--emulate"]) == 2
    assert "--duration must be above 0 s and at most a day, not 0" in capsys.readouterr().err
    assert main(["record", "--capture-seconds", "1", "--emulate"]) == 2
    assert "--capture-seconds belongs to the six-position procedure" in capsys.readouterr().err
