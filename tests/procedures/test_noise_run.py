"""The noise procedure end to end on the emulator: N recovered, calibration.json's keys, replay and re-analysis.

One 120 s capture (virtual clock) is shared by the tests of this module: a capture is what costs the time.
"""

import json

import numpy as np
import pytest

import procedures
from bench.log.capture_samples import CaptureReader, SampleColumns, parse_batch
from bench.log.reanalysis import reanalyze
from bench.log.replay import compare_with_recording, replay_setup
from bench.log.values import LogValueError
from bench.run.records import Outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import DEFAULT_PROFILE
from fixtures.profile import load_profile
from procedures.noise import logged_samples
from procedures.noise.descriptor import NoiseOptions
from tests.logged import messages

DURATION_S = 120.0
RATE_HZ = 1000.0


@pytest.fixture(scope="module")
def noise_run(tmp_path_factory):
    """A 120 s capture of the default emulated unit, with a --calibration file whose sections are carried."""
    root = tmp_path_factory.mktemp("noise")
    given = root / "given.json"
    given.write_text(json.dumps({"magnetometer": {"hard_iron_uT": [1.0, 2.0, 3.0]},
                                 "faces": {"+X": {"responsivity": 1.25}}, "noise": {"stale": True},
                                 "dut": {"serial": "EMU-0001"}, "procedure": "attitude-check",
                                 "created": "2026-01-01T00:00:00.000Z"}))
    setup, _ = emulated_setup(procedures.get("noise"), load_profile(DEFAULT_PROFILE), root / "runs", seed=3,
                              options=NoiseOptions(duration_s=DURATION_S, calibration=(given,)))
    result = execute(setup)
    assert result.outcome is Outcome.PASS, result.result.get("error")
    return root, result


def _values(result) -> dict[str, float]:
    return {m.name: m.value for m in result.record.measurements}


def test_the_capture_recovers_the_profiles_noise_densities(noise_run):
    """The emulated unit's white noise has Allan σ(τ) = N/√τ (fixtures/profiles/README.md). At τ = 1 s a
    120 s capture at 1 kHz gives the overlapping Allan deviation about 1.5·n/m = 180 equivalent degrees of
    freedom for white noise (IEEE Std 952 Annex C; Greenhall's EDF), so a relative standard error of
    1/√(2·180) = 5.3 %: four of them, 21 %, is what this sample count justifies."""
    _, result = noise_run
    profile = load_profile(DEFAULT_PROFILE)
    values = _values(result)
    m = RATE_HZ * 1.0
    tolerance = 4.0 / np.sqrt(2 * 1.5 * DURATION_S * RATE_HZ / m)
    for axis in "xyz":
        gyro_n = values[f"gyro.angle_random_walk.{axis}"]
        accel_n = values[f"accel.velocity_random_walk.{axis}"]
        assert gyro_n == pytest.approx(profile.imu.gyro.noise_density, rel=tolerance)
        assert accel_n == pytest.approx(profile.imu.accel.noise_density * 1e6, rel=tolerance)


def test_calibration_json_has_the_issues_noise_keys_and_carries_the_given_sections(noise_run):
    _, result = noise_run
    doc = json.loads((result.run_dir / "calibration.json").read_text())
    noise = doc["noise"]
    assert set(noise) == {"gyro", "accel", "provenance"}
    assert {"angle_random_walk_dps_per_rthz", "bias_instability_dps",
            "rate_random_walk_dps_per_s_rthz"} <= set(noise["gyro"])
    assert {"velocity_random_walk_ug_per_rthz", "bias_instability_ug"} <= set(noise["accel"])
    assert set(noise["accel"]) - {"velocity_random_walk_ug_per_rthz", "bias_instability_ug"} <= {
        "bias_instability_is_upper_bound", "bias_instability_upper_bound_axes"}  # beside the issue's keys
    for sensor in (noise["gyro"], noise["accel"]):
        for key, value in sensor.items():
            if key.endswith("_is_upper_bound"):
                assert value is True
            elif not key.endswith("_axes"):
                assert len(value) == 3 and all(isinstance(v, float) and v > 0 for v in value)
    values = _values(result)
    assert noise["gyro"]["angle_random_walk_dps_per_rthz"] == [values[f"gyro.angle_random_walk.{a}"] for a in "xyz"]
    # a bound is flagged beside the K list, never passed off as a measured K
    bounds = [result.result["data"]["noise"]["gyro"][a]["rate_random_walk_is_upper_bound"] for a in "xyz"]
    assert noise["gyro"].get("rate_random_walk_is_upper_bound", False) is any(bounds)
    for sensor in ("gyro", "accel"):  # and a B whose floor the capture did not reach, likewise
        unseen = [result.result["data"]["noise"][sensor][a]["bias_instability_is_upper_bound"] for a in "xyz"]
        assert noise[sensor].get("bias_instability_is_upper_bound", False) is any(unseen)
    # carried unchanged, each with the provenance of the file it came from (its run keys: an older file)
    carried = {"procedure": "attitude-check", "run": result.run_dir.parent.parent.name, "log_sha256": None,
               "time": "2026-01-01T00:00:00.000Z", "software_version": None, "temperature_c": None}
    assert doc["magnetometer"] == {"hard_iron_uT": [1.0, 2.0, 3.0], "provenance": carried}
    assert doc["faces"] == {"+X": {"responsivity": 1.25}, "provenance": carried}
    assert "stale" not in noise and noise["provenance"]["procedure"] == "noise"
    assert noise["provenance"]["run"] == result.run_dir.name
    assert noise["provenance"]["temperature_c"] == round(result.result["data"]["capture"]["temperature_c"], 3)
    assert noise["provenance"]["log_sha256"] == doc["log"]["sha256"]


def test_result_json_holds_the_allan_curves_per_sensor_and_axis(noise_run):
    _, result = noise_run
    allan = json.loads((result.run_dir / "result.json").read_text())["data"]["allan"]
    for sensor in ("gyro", "accel"):
        for axis in "xyz":
            curve = allan[sensor]["axes"][axis]
            tau, dev = np.array(curve["tau_s"]), np.array(curve["adev"])
            assert len(tau) == len(dev) == len(curve["lower"]) == len(curve["upper"]) > 10
            assert np.all(np.diff(tau) > 0) and tau[0] == pytest.approx(1 / RATE_HZ)
            assert np.all(np.array(curve["lower"]) <= dev) and np.all(dev <= np.array(curve["upper"]))
            # the streaming estimator's phase stride: every difference at short τ, a power of two at long τ,
            # always a whole number of strides per τ
            stride = np.array(curve["stride"])
            assert stride[0] == 1 and stride[-1] > 1 and np.all(np.round(tau * RATE_HZ) % stride == 0)
    report = (result.run_dir / "report.md").read_text()
    figures = sorted(p.name for p in result.run_dir.glob("*.png"))
    assert len(figures) == 1 and f"({figures[0]})" in report and "Noise (Allan deviation)" in report


def test_reanalysis_and_replay_reproduce_the_measurements(noise_run):
    root, result = noise_run
    path = result.run_dir / "run.mcap"
    again = reanalyze(path, procedures.find)
    assert len(again.rows) == 15 and all(row.identical for row in again.rows)
    setup, recording = replay_setup(path, procedures.get("noise"), root / "replays")
    replayed = execute(setup)
    assert replayed.outcome is Outcome.PASS and compare_with_recording(replayed.result, recording) == []


class Collected:
    """A sink that keeps what the capture reader hands over."""

    def __init__(self):
        self.parts = []

    def add_columns(self, publish_times_ns, columns):
        self.parts.append(columns)

    def column(self, name):
        return np.concatenate([getattr(c, name) for c in self.parts])


def test_the_logged_capture_reads_any_json_layout_alike_and_refuses_a_short_one(noise_run):
    """The fast reader takes only the bench's own layout; the same messages written any other way are decoded in
    full to the same counts, and a capture_done that counts more samples than the log holds is one sentence."""
    _, result = noise_run
    path = result.run_dir / "run.mcap"
    # the samples as adcs-bench 0.2 logged them, one /imu/sample message each (json.dumps of the same dict)
    payloads = [json.dumps(s, separators=(",", ":")).encode() for s in messages(path, "/imu/sample")
                if s["phase"] == "noise"][:50]
    fast = parse_batch(payloads, logged_samples.PHASE)
    # the keys in reverse order: not the bench's layout (the phase still written as the bench writes it)
    other = [json.dumps(dict(reversed(json.loads(p).items())), separators=(",", ":")).encode() for p in payloads]
    assert fast is not None and parse_batch(other, logged_samples.PHASE) is None
    sink = Collected()
    reader = CaptureReader(path, logged_samples.PHASE, sink, gyro=True)
    reader.add_many(list(range(len(other))), other, 1)
    reader.finish()
    for name in ("times", "accel", "gyro"):
        assert np.array_equal(sink.column(name), getattr(fast, name))
    first = result.result["data"]["capture"]["first_sample_time"]
    with pytest.raises(LogValueError, match="the log is damaged"):
        logged_samples.stream_logged_capture(path, first, 10 ** 9, lambda: None, lambda g, a: None)


def test_the_accepted_capture_is_the_last_one_starting_at_its_time_and_only_its_samples():
    """Fed batch by batch, the sink starts again wherever the first sample's time appears and stops after the
    counted samples, whatever the batches' edges."""
    times = 1.8e9 + np.array([0, 1, 2, 3, 4, 5, 2, 3, 4, 5, 6, 7], dtype=float) * 1e-3
    gyro = np.arange(36, dtype=np.int16).reshape(12, 3)
    fed, starts = [], []
    sink = logged_samples.AcceptedCapture(float(times[2]), 3, lambda: (starts.append(1), fed.clear()),
                                          lambda g, a: fed.append(g[:, 0].copy()))
    for lo, hi in ((0, 4), (4, 7), (7, 8), (8, 12)):
        sink.add_columns([], SampleColumns(times[lo:hi], -gyro[lo:hi], gyro[lo:hi], ["+Z up"],
                                           np.zeros(hi - lo, dtype=np.intp)))
    assert len(starts) == 2 and np.concatenate(fed).tolist() == [18, 21, 24] and sink.fed == 3
