"""The thermal procedure with an automated jig: the six-position calibration at every set point.

The unit's accelerometer drifts in both its zero-g offsets and its sensitivity (PS-MPU-9250A-01 table 2 gives
both: "Zero-G Level Change vs. Temperature ±1.5 mg/°C" and "Sensitivity Change vs. Temperature ±0.026 %/°C").
In one fixed pose (+Z up) the Z axis reads 1 g · its sensitivity's drift as well as its offset's, so the
fixed-pose tempco is off by about s_z · 1000 mg/°C on that axis; six positions at every set point separate
the two. Both routes run here on the same seeded unit, with short captures and three set points up (and two
back down) on the virtual clock.

The six-position run is interrupted by a chamber fault after three set points and resumed (``--resume``), so
the run the figures come from is the resumed one: its log alone holds every set point, re-analyses to the same
measurements and replays.
"""

from pathlib import Path

import numpy as np
import pytest

import procedures
from bench.config.chamber import ChamberConfig
from bench.log.logfile import iter_topic
from bench.log.reanalysis import reanalyze
from bench.log.replay import compare_with_recording, replay_setup
from bench.run.records import Outcome
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures.profile import load_profile
from procedures.thermal.descriptor import ThermalOptions
from tests.procedures.thermal_interruption import run_broken_at_the_fourth_set_point

BASE = Path(__file__).parents[1] / "data" / "thermal_unit.toml"
DESCRIPTOR = procedures.get("thermal")
SETPOINTS = "-20,20,60"
TRUE_OFFSET_TEMPCO_MG_PER_C = np.array([-0.6, 0.9, -1.1])
TRUE_SCALE_TEMPCO_PPM_PER_C = np.array([120.0, -180.0, 250.0])  # within the datasheet's ±260 ppm/°C
TRUE_OFFSET_MG = np.array([25.0, -40.0, 55.0])  # the profile's offset_mg, at 25 °C
# Stated tolerances: the offset tempco per axis within 0.02 mg/°C of the truth (the six positions' means at
# three temperatures, 2-5 s each, scatter by a few tenths of a mg); the sensitivity's within 5 ppm/°C.
OFFSET_TEMPCO_TOLERANCE_MG_PER_C = 0.02
SCALE_TEMPCO_TOLERANCE_PPM_PER_C = 5.0


def _profile(root: Path) -> Path:
    """The thermal test unit with a linear gyro tempco (three set points fit it) and a sensitivity tempco."""
    text = BASE.read_text()
    text = text.replace("offset_tempco_mg_per_c = [-0.6, 0.9, -1.1]",
                        "offset_tempco_mg_per_c = [-0.6, 0.9, -1.1]\nscale_tempco_ppm_per_c = "
                        f"[{', '.join(str(v) for v in TRUE_SCALE_TEMPCO_PPM_PER_C)}]")
    text = text.replace("bias_tempco_dps = [[0.03, 0.0, 0.0],\n                   [-0.01, 1.5e-4, 1.5e-6],\n"
                        "                   [0.015, -2.0e-4, 0.0]]",
                        "bias_tempco_dps = [[0.03, 0.0, 0.0], [-0.01, 0.0, 0.0], [0.015, 0.0, 0.0]]")
    assert "scale_tempco_ppm_per_c" in text and "[-0.01, 0.0, 0.0]" in text
    path = root / "unit.toml"
    path.write_text(text)
    return path


def _setup(root: Path, profile: Path, **options):
    """A quick chamber (20 °C/min, 20 s settle: less virtual time to soak) and short captures."""
    setup, bench = emulated_setup(DESCRIPTOR, load_profile(profile), root, seed=7, options=ThermalOptions(**options),
                                  chamber=ChamberConfig("emulated", ramp_rate_c_per_min=20.0,
                                                        settle_time_constant_s=20.0))
    setup.procedure.settings.capture_s = 5.0
    setup.procedure.settings.six_position_capture_s = 2.0
    return setup, bench


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("autojig")
    profile = _profile(root)
    setup, bench = _setup(root / "first", profile, setpoints=SETPOINTS, six_position=True)
    first = run_broken_at_the_fourth_set_point(setup, bench)
    setup, _ = _setup(root / "second", profile, resume=str(first.run_dir / "run.mcap"))
    six = execute(setup)
    assert six.outcome is Outcome.PASS, six.result.get("error")
    setup, _ = _setup(root / "fixed", profile, setpoints=SETPOINTS)
    fixed = execute(setup)
    assert fixed.outcome is Outcome.PASS, fixed.result.get("error")
    return root, first, six, fixed


def _tempco(result) -> np.ndarray:
    values = {m.name: m.value for m in result.record.measurements}
    return np.array([values[f"accel.offset_tempco.{a}"] for a in "xyz"])


def test_six_positions_recover_the_offset_tempco_where_one_pose_reads_the_sensitivity_drift_into_it(runs):
    _, _, six, fixed = runs
    assert np.abs(_tempco(six) - TRUE_OFFSET_TEMPCO_MG_PER_C).max() <= OFFSET_TEMPCO_TOLERANCE_MG_PER_C
    assert six.result["data"]["fit"]["accel_route"] == "six-position"
    # one pose, +Z up: X and Y are right, Z reads 1 g · s_z·(1 + scale_error_z) more per °C
    error = _tempco(fixed) - TRUE_OFFSET_TEMPCO_MG_PER_C
    assert np.abs(error[:2]).max() <= OFFSET_TEMPCO_TOLERANCE_MG_PER_C
    assert error[2] == pytest.approx(TRUE_SCALE_TEMPCO_PPM_PER_C[2] * 1e-3 * 1.005, abs=0.02)
    assert "accel_route" not in fixed.result["data"]["fit"]
    kept = six.result["data"]["fit"]["accel_fixed_pose"]  # the same run's one-pose figure, kept for comparison
    assert kept["z"]["slope_mg_per_c"] - TRUE_OFFSET_TEMPCO_MG_PER_C[2] > 0.2


def test_the_sensitivity_tempco_and_the_offsets_at_25_c_come_from_the_six_positions(runs):
    _, _, six, fixed = runs
    scale = six.result["data"]["fit"]["accel_scale"]
    found = np.array([scale[a]["slope_ppm_per_c"] for a in "xyz"])
    assert np.abs(found - TRUE_SCALE_TEMPCO_PPM_PER_C).max() <= SCALE_TEMPCO_TOLERANCE_PPM_PER_C
    section = (six.record.calibration or {})["temperature"]
    assert section["accel_offset_mg_per_c"] == _tempco(six).tolist()
    np.testing.assert_allclose(section["accel_offset_mg"], TRUE_OFFSET_MG, atol=0.3)
    # the fixed pose's Z intercept is the offset plus 1 g · (gain − 1): far from the zero-g offset
    assert abs(fixed.record.calibration["temperature"]["accel_offset_mg"][2] - TRUE_OFFSET_MG[2]) > 3.0


def test_every_set_point_holds_its_six_positions_and_their_calibration(runs):
    _, _, six, _ = runs
    points = six.result["data"]["setpoints"]
    assert [(p["set_point_c"], p["leg"]) for p in points] == [(-20, "up"), (20, "up"), (60, "up"), (20, "down"),
                                                              (-20, "down")]
    for p in points:
        round_ = p["six_position"]
        keys = [q["position"] for q in round_["positions"]]
        assert keys == ["+Z up", "-Z up", "+Y up", "-Y up", "+X up", "-X up"]
        assert round_["positions"][0]["samples"] == 5000 and round_["positions"][1]["samples"] == 2000
        assert abs(round_["die_c"] - p["die_c"]) < 0.05  # soaked: the round takes well under a minute
        assert round_["max_position_residual_mg"] < 2.0
        expected = TRUE_OFFSET_MG + TRUE_OFFSET_TEMPCO_MG_PER_C * (round_["die_c"] - 25.0)
        np.testing.assert_allclose(round_["zero_g_offset_mg"], expected, atol=0.5)


def test_the_jig_turns_the_unit_to_each_position_and_back_before_each_soak(runs):
    _, _, six, _ = runs
    states = [m for _, m in iter_topic(six.run_dir / "run.mcap", "/fixture/state") if "chamber" not in m]
    assert all(m["fixture"] == "automated-jig (emulated)" for m in states)
    # the resumed run: mounted (+Z up, where its first set point's soak and capture are), the five other
    # positions, then back to +Z up before the second set point's soak, and the five again
    table_1 = ["+Z up", "-Z up", "+Y up", "-Y up", "+X up", "-X up"]
    assert [m["requested"] for m in states] == table_1 * 2
    prompts = [m for _, m in iter_topic(six.run_dir / "run.mcap", "/operator/prompt")]
    assert any("automated jig" in (m.get("text") or m.get("message") or str(m)) for m in prompts)


def test_the_resumed_six_position_log_reanalyses_and_replays_alone(runs):
    root, first, six, _ = runs
    assert six.result["data"]["resumed_from"] == str(first.run_dir / "run.mcap")
    path = six.run_dir / "run.mcap"
    again = reanalyze(path, procedures.find)
    assert len(again.rows) == len(six.record.measurements) and all(row.identical for row in again.rows)
    setup, recording = replay_setup(path, DESCRIPTOR, root / "replays")
    setup.procedure.settings.capture_s = 5.0  # the captures this module's runs took (not an option)
    setup.procedure.settings.six_position_capture_s = 2.0
    replayed = execute(setup)
    assert replayed.outcome is Outcome.PASS and compare_with_recording(replayed.result, recording) == []
    assert replayed.result["data"]["fit"]["accel_scale"] == six.result["data"]["fit"]["accel_scale"]


def test_the_fixed_pose_run_is_the_run_it_was(runs):
    _, _, _, fixed = runs
    points = fixed.result["data"]["setpoints"]
    assert all("six_position" not in p and "accel_counts" not in p for p in points)
    states = [m for _, m in iter_topic(fixed.run_dir / "run.mcap", "/fixture/state") if "chamber" not in m]
    assert len(states) == 1 and states[0]["fixture"] == "six-position-jig (emulated)"
    events = [m for _, m in iter_topic(fixed.run_dir / "run.mcap", "/procedure/event") if m["event"] == "plan"]
    assert "six_position" not in events[0]["fields"]


def test_the_report_shows_the_six_positions_and_the_one_pose_figure_beside_them(runs):
    _, _, six, fixed = runs
    report = (six.run_dir / "report.md").read_text()
    assert "Six-position calibration at each set point (automated jig)" in report
    assert "Accelerometer from six positions, against one fixed pose" in report
    assert "Six-position calibration" not in (fixed.run_dir / "report.md").read_text()
