"""The six-position procedure end to end on the emulated bench: the procedure's specification."""

import json

import numpy as np
import pytest
from mcap.reader import make_reader

from bench.run.operator import ScriptedOperator
from bench.run.records import Outcome
from fixtures import PROFILES_DIR
from fixtures.jig import OperatorScript
from fixtures.profile import load_profile
from tests.conftest import emulated_run
from tests.logged import messages


@pytest.fixture(scope="module")
def passing_run(tmp_path_factory):
    result, bench = emulated_run(tmp_path_factory.mktemp("runs"), seed=1, capture_seconds=2.0)
    return result


def test_an_in_spec_unit_passes(passing_run):
    assert passing_run.outcome is Outcome.PASS
    assert [s.outcome for s in passing_run.record.steps] == [Outcome.PASS] * 8


def test_the_calibration_recovers_the_profile_within_the_noise(passing_run):
    profile = load_profile(PROFILES_DIR / "default.toml").imu.accel
    values = {m.name: m.value for m in passing_run.record.measurements}
    offsets = [values[f"accel.zero_g_offset.{a}"] for a in "xyz"]
    assert offsets == pytest.approx(profile.offset * 1000, abs=0.3)  # mg; noise of the mean is ~0.05 mg
    sens = [values[f"accel.sensitivity_error.{a}"] for a in "xyz"]
    assert sens == pytest.approx(profile.scale_error * 100, abs=0.03)  # %
    assert values["accel.cross_axis.yz"] == pytest.approx(profile.misalignment[1, 2] * 100, abs=0.03)
    assert values["accel.max_position_residual"] < 0.5


def test_calibration_file_maps_raw_counts_to_g(passing_run):
    cal = json.loads((passing_run.run_dir / "calibration.json").read_text())
    matrix, offset = np.array(cal["accel"]["matrix"]), np.array(cal["accel"]["offset"])
    profile = load_profile(PROFILES_DIR / "default.toml").imu.accel
    for f in np.eye(3):
        raw = 16384 * (profile.gain @ f + profile.offset)
        assert matrix @ raw + offset == pytest.approx(f, abs=5e-4)
    assert np.array(cal["accel"]["offset_std_error"]).shape == (3,)
    assert cal["dut"]["serial"] == "EMU-0001" and cal["run_outcome"] == "PASS"
    header = (passing_run.run_dir / "calibration.h").read_text()
    assert "ACCEL_CAL_MATRIX[3][3]" in header and f"{matrix[0, 0]:.9e}f" in header


def test_result_json_has_the_documented_fields(passing_run):
    result = json.loads((passing_run.run_dir / "result.json").read_text())
    assert result["procedure"] == "six-position" and result["outcome"] == "PASS"
    assert result["dut"]["serial"] == "EMU-0001" and result["software"]["version"]
    assert {"name", "value", "unit", "low", "high", "outcome"} <= set(result["measurements"][0])
    assert result["log"]["file"] == "run.mcap"
    import hashlib
    assert result["log"]["sha256"] == hashlib.sha256((passing_run.run_dir / "run.mcap").read_bytes()).hexdigest()
    assert len(result["data"]["positions"]) == 6
    for name in ("report.html", "report.md", "junit.xml", "calibration.h"):
        assert (passing_run.run_dir / name).stat().st_size > 0


def test_the_log_holds_everything_the_run_saw(passing_run):
    path = passing_run.run_dir / "run.mcap"
    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    counts = {ch.topic: summary.statistics.channel_message_counts.get(cid, 0) for cid, ch in summary.channels.items()}
    assert "/imu/sample" not in counts and counts["/bus/transaction"] > 100  # the samples: a message per drain
    assert len(messages(path, "/imu/sample")) >= 6 * 2000 > counts["/imu/samples"] > 6 * 2000 / 42
    assert counts["/measurement"] == 13 and counts["/result"] == 1 and counts["/operator/prompt"] == 6
    assert all(ch.message_encoding == "json" for ch in summary.channels.values())
    assert all(s.encoding == "jsonschema" for s in summary.schemas.values())
    assert summary.statistics.chunk_count > 5  # flushed as it went, not in one chunk at the end
    assert meta["run"]["procedure"] == "six-position" and meta["run"]["serial"] == "EMU-0001"
    assert meta["run"]["software_version"] and meta["run"]["start_time"]
    result = messages(path, "/result")[0]
    assert result["outcome"] == "PASS" and len(result["measurements"]) == 13
    capture = [s for s in messages(path, "/imu/sample") if s["phase"] == "capture" and s["position"] == "-Y up"]
    assert len(capture) >= 2000
    # -Y up reads the Y scale error (-2 %) and the Y offset (-40 mg) on top of -1 g
    assert np.mean([s["accel_g"][1] for s in capture]) == pytest.approx(-0.98 - 0.040, abs=0.002)


def test_an_out_of_spec_unit_fails_naming_the_failing_measurements(tmp_path):
    result, _ = emulated_run(tmp_path, profile=PROFILES_DIR / "out_of_spec.toml")
    assert result.outcome is Outcome.FAIL
    failed = {m.name for m in result.record.measurements if m.outcome is Outcome.FAIL}
    assert failed == {"accel.zero_g_offset.z", "accel.sensitivity_error.y"}
    result_json = json.loads((result.run_dir / "result.json").read_text())
    assert result_json["outcome"] == "FAIL"
    junit = (result.run_dir / "junit.xml").read_text()
    assert 'failures="2"' in junit and "accel.zero_g_offset.z" in junit


def test_a_wrong_face_first_is_seen_and_the_technician_asked_again(tmp_path):
    script = OperatorScript(wrong_face_first={"+Y up"})
    operator = ScriptedOperator([])
    result, _ = emulated_run(tmp_path, script=script, operator=operator)
    assert result.outcome is Outcome.PASS
    placements = [p.context["position"] for p in operator.prompts if p.kind == "placement"]
    assert placements.count("+Y up") == 2 and len(placements) == 7
    warnings = [text for level, text in operator.messages if level == "warning"]
    assert any("-Y up, but +Y up was asked for" in w for w in warnings)
    events = messages(result.run_dir / "run.mcap", "/procedure/event")
    wrong = [e for e in events if e["event"] == "wrong_orientation"]
    assert len(wrong) == 1 and wrong[0]["fields"] == {"asked": "+Y up", "seen": "-Y up"}
    position = next(p for p in result.record.data["positions"] if p["key"] == "+Y up")
    assert position["attempts"] == 2


def test_a_bump_during_capture_discards_it_and_captures_again(tmp_path):
    script = OperatorScript(bump_during_capture={"-X up"})
    result, _ = emulated_run(tmp_path, script=script)
    assert result.outcome is Outcome.PASS
    events = messages(result.run_dir / "run.mcap", "/procedure/event")
    discarded = [e for e in events if e["event"] == "capture_discarded"]
    assert len(discarded) == 1 and discarded[0]["fields"]["reason"] == "motion"
    assert discarded[0]["step"] == "position_6"
    position = next(p for p in result.record.data["positions"] if p["key"] == "-X up")
    assert position["captures_discarded"] == 1
    assert result.record.data["positions"][5]["residual_mg"] < 1.0  # the bumped data did not reach the fit


def test_a_jig_that_never_stops_shaking_ends_as_error_with_a_sentence(tmp_path):
    import procedures
    from bench.run.runner import execute
    from bench.run.session import emulated_setup
    from procedures.six_position.descriptor import SixPositionOptions

    setup, bench = emulated_setup(procedures.get("six-position"), load_profile(PROFILES_DIR / "default.toml"), tmp_path,
                                  seed=1,
                                  options=SixPositionOptions(capture_seconds=1.0))
    bench.world.bump(bench.clock.now(), duration_s=1e6, accel_amplitude_g=0.05)  # a pump on the bench
    result = execute(setup)
    assert result.outcome is Outcome.ERROR
    assert "did not keep still" in result.record.error
    assert json.loads((result.run_dir / "result.json").read_text())["outcome"] == "ERROR"
    assert messages(result.run_dir / "run.mcap", "/result")[0]["outcome"] == "ERROR"


def test_a_noisy_but_healthy_unit_is_still_calibrated(tmp_path):
    from dataclasses import replace

    noisy = load_profile(PROFILES_DIR / "default.toml")
    noisy = replace(noisy, imu=replace(noisy.imu, accel=replace(noisy.imu.accel, noise_density=3e-3)))  # 10x
    result, _ = emulated_run(tmp_path, profile=noisy, capture_seconds=2.0)
    assert result.outcome is Outcome.PASS
    values = {m.name: m.value for m in result.record.measurements}
    assert values["accel.zero_g_offset.z"] == pytest.approx(55.0, abs=2.0)


def test_the_technician_aborting_ends_as_aborted_and_keeps_the_log(tmp_path):
    answers = ["", "", "abort"]
    result, _ = emulated_run(tmp_path, operator=ScriptedOperator(answers))
    assert result.outcome is Outcome.ABORTED
    assert [s.outcome for s in result.record.steps[:4]] == [Outcome.PASS, Outcome.PASS, Outcome.PASS,
                                                            Outcome.ABORTED]
    samples = messages(result.run_dir / "run.mcap", "/imu/sample")
    assert {s["position"] for s in samples if s["phase"] == "capture"} == {"+Z up", "-Z up"}


def test_a_wrong_chip_ends_as_error_naming_it(tmp_path):
    prof = load_profile(PROFILES_DIR / "default.toml")
    from dataclasses import replace
    result, _ = emulated_run(tmp_path, profile=replace(prof, imu=replace(prof.imu, who_am_i=0x70)))
    assert result.outcome is Outcome.ERROR
    assert "WHO_AM_I = 0x70" in result.record.error and "0x68" in result.record.error


def test_same_seed_same_result(tmp_path):
    a, _ = emulated_run(tmp_path / "a", seed=5)
    b, _ = emulated_run(tmp_path / "b", seed=5)
    assert [m.value for m in a.record.measurements] == [m.value for m in b.record.measurements]


def test_the_work_of_a_capture_grows_linearly_with_its_length(tmp_path, monkeypatch):
    """Work per FIFO drain must not grow with the capture's length (a 200 s capture once took 20 min, and one
    join of everything captured so far outlasted the FIFO's margin): doubling the capture at most about doubles
    the samples copied, where re-joining every drain quadruples them, and no capture joins its batches."""
    from procedures import imu_stream

    accumulators, joined = [], []
    real_init, real_join = imu_stream.ImuAccumulator.__init__, imu_stream.ImuBatch.join

    def tracking_init(self, *args, **kwargs):
        real_init(self, *args, **kwargs)
        accumulators.append(self)

    def counting_join(batches):
        out = real_join(batches)
        joined.append(len(out))
        return out

    monkeypatch.setattr(imu_stream.ImuAccumulator, "__init__", tracking_init)
    monkeypatch.setattr(imu_stream.ImuBatch, "join", staticmethod(counting_join))
    totals, samples = [], []
    for seconds in (3.0, 6.0):
        accumulators.clear()
        result, _ = emulated_run(tmp_path / f"{seconds:g}", seed=5, capture_seconds=seconds)
        assert result.outcome.value == "PASS"
        totals.append(sum(a.copied_samples for a in accumulators))
        samples.append(sum(p["samples"] for p in result.record.data["positions"]))
    assert totals[1] < 2.3 * totals[0], totals
    assert totals[1] < 3 * samples[1] + 6 * 60_000, (totals, samples)  # the captures, plus the stillness waits
    assert sum(joined) == 0


def test_the_positions_table_shows_no_signed_zero():
    """A calibrated component that rounds to zero at 0.1 mg reads 0.0000 (not -0.0000 or +0.0000)."""
    from procedures.six_position.report import section

    position = {"key": "+Z up", "seed_label": "1", "expected_g": [0, 0, 1], "raw_g": [0.01, -0.02, 1.03],
                "calibrated_g": [-0.00001, 0.00004, 1.0], "residual_mg": 0.1, "samples": 10, "temperature_c": 25.0}
    (table,) = section({"data": {"positions": [position]}}).tables
    assert table.rows[0][4] == "[0.0000, 0.0000, +1.0000]"
    assert table.rows[0][3] == "[+0.0100, -0.0200, +1.0300]"
