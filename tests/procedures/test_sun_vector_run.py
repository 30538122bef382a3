"""The light-panel sun-vector test end to end on the emulated bench."""

import json
from dataclasses import replace

import numpy as np
import pytest
from mcap.reader import make_reader

from bench.config.calibration_files import read_face_responsivities
from bench.run.records import Outcome
from fixtures import PROFILES_DIR
from fixtures.profile import load_profile
from tests.conftest import emulated_sun_run


def topic(path, name):
    with open(path, "rb") as fh:
        return [json.loads(m.data) for _, _, m in make_reader(fh).iter_messages(topics=[name])]


@pytest.fixture(scope="module")
def passing(tmp_path_factory):
    result, _ = emulated_sun_run(tmp_path_factory.mktemp("runs"), seed=1)
    return result


def test_the_default_unit_passes_with_every_lamp_determined(passing):
    assert passing.outcome is Outcome.PASS
    lamps = passing.record.data["lamps"]
    assert len(lamps) == 13 and all(lamp["estimate_body"] is not None for lamp in lamps)
    assert max(lamp["error_deg"] for lamp in lamps) < 3.0  # nominal responsivities; the unit's are within ±3 %
    assert {len(lamp["faces_used"]) for lamp in lamps} == {1, 2, 3}


def test_result_lamp_entries_have_the_documented_fields(passing):
    result = json.loads((passing.run_dir / "result.json").read_text())
    lamp = result["data"]["lamps"][4]
    assert lamp["index"] == 4 and lamp["direction_fixture"] == [0.6, 0.0, 0.8]
    assert np.linalg.norm(lamp["estimate_body"]) == pytest.approx(1.0)
    assert lamp["faces_used"] == ["+X", "+Z"] and lamp["error_deg"] >= 0


def test_the_log_holds_readings_lamp_states_and_estimates(passing):
    path = passing.run_dir / "run.mcap"
    readings = topic(path, "/light/reading")
    assert {r["face"] for r in readings} == {"+X", "-X", "+Y", "-Y", "+Z", "-Z"}
    assert {r["phase"] for r in readings} == {"dark", "lamp"}
    estimates = topic(path, "/light/estimate")
    assert [e["lamp"] for e in estimates] == list(range(13))
    states = topic(path, "/fixture/state")
    assert states[0]["placed"] == "all off" and states[1]["placed"] == "lamp 0" and states[-1]["placed"] == "all off"


def test_the_report_has_a_sky_plot_and_a_face_table(passing):
    html = (passing.run_dir / "report.html").read_text()
    assert "Sky plot" in html and "data:image/png;base64," in html
    md = (passing.run_dir / "report.md").read_text()
    assert "Clear counts per face" in md and "| +X |" in md.replace(" yes", "")


def test_a_misconfigured_lamp_direction_fails_that_lamp(tmp_path):
    prof = load_profile(PROFILES_DIR / "default.toml")
    lamps = list(prof.light_panel.lamps)
    lamps[5] = replace(lamps[5], actual_direction_fixture=np.array([0.0, 0.8, 0.6]))  # 16° from the table
    prof = replace(prof, light_panel=replace(prof.light_panel, lamps=tuple(lamps)))
    result, _ = emulated_sun_run(tmp_path, prof)
    assert result.outcome is Outcome.FAIL
    failed = {m.name for m in result.record.measurements if m.outcome is Outcome.FAIL}
    assert "light.lamp_error_deg.5" in failed
    assert result.record.data["lamps"][5]["error_deg"] == pytest.approx(16.26, abs=1.0)


def test_a_dead_face_fails_the_lamps_it_should_have_seen(tmp_path):
    prof = load_profile(PROFILES_DIR / "default.toml")
    faces = [replace(f, responsivity=0.0) if f.face == "+Y" else f for f in prof.faces]
    result, _ = emulated_sun_run(tmp_path, replace(prof, faces=tuple(faces)))
    assert result.outcome is Outcome.FAIL
    failed = {m.name for m in result.record.measurements if m.outcome is Outcome.FAIL}
    # lamps 5, 7, 8, 9, 12 light +Y
    assert {"light.lamp_error_deg.5", "light.lamp_error_deg.8"} <= failed
    assert "light.lamp_error_deg.0" not in failed


def test_a_sensor_that_does_not_answer_is_unidentified_and_its_lamps_undetermined(tmp_path):
    prof = load_profile(PROFILES_DIR / "default.toml")
    faces = [replace(f, chip_id=0x00) if f.face == "-X" else f for f in prof.faces]
    result, _ = emulated_sun_run(tmp_path, replace(prof, faces=tuple(faces)))
    assert result.outcome is Outcome.FAIL
    values = {m.name: m for m in result.record.measurements}
    assert values["light.sensors_unidentified"].value == 1
    assert values["light.lamps_undetermined"].value >= 1
    # lamp 1 lights +X alone: +X itself fixes the X axis, so it stays determined
    assert result.record.data["lamps"][1]["estimate_body"] is not None
    # every lamp that does not light +X leaves X free: +X reads dark and its opposite cannot be read,
    # so the sun may be anywhere on the -X side of the plane: reported, not guessed
    undetermined = [entry for entry in result.record.data["lamps"] if entry["estimate_body"] is None]
    assert {entry["index"] for entry in undetermined} == {0, 2, 3, 5, 7, 9, 11}
    assert all(entry["error_deg"] is None and entry["reason"] for entry in undetermined)
    assert "answered ID = 0x00" in result.record.data["faces"][1]["problem"]


def test_face_calibration_makes_a_clearly_better_run(tmp_path):
    uneven = PROFILES_DIR / "uneven_faces.toml"  # responsivities off by up to ±15 %
    first, _ = emulated_sun_run(tmp_path / "cal", uneven, seed=3, calibrate_faces=True)
    uncalibrated_rms = first.record.data["rms_error_deg"]
    cal_file = first.run_dir / "calibration.json"
    fitted = read_face_responsivities(cal_file)
    truth = np.array([f.responsivity for f in load_profile(uneven).faces])
    assert [fitted[k] for k in ("+X", "-X", "+Y", "-Y", "+Z", "-Z")] == pytest.approx(truth / truth.mean(),
                                                                                      rel=0.01)
    second, _ = emulated_sun_run(tmp_path / "run", uneven, seed=4, calibration=cal_file)
    calibrated_rms = second.record.data["rms_error_deg"]
    print(f"uncalibrated RMS {uncalibrated_rms:.3f}°, calibrated RMS {calibrated_rms:.3f}°")
    assert uncalibrated_rms > 2.0 and first.outcome is Outcome.FAIL
    assert calibrated_rms < 0.2 and second.outcome is Outcome.PASS
    assert calibrated_rms < uncalibrated_rms / 10
    assert second.record.data["responsivity_source"] == "calibration file"


def test_a_panel_with_another_lamp_count_is_an_error(tmp_path):
    def add_a_lamp_to_the_panel(bench):
        bench.lighting.lamps.append(bench.lighting.lamps[0])

    result, _ = emulated_sun_run(tmp_path, bench_hook=add_a_lamp_to_the_panel)
    assert result.outcome is Outcome.ERROR
    assert "reports 14 lamps but the configuration lists 13" in result.record.error


@pytest.mark.parametrize("seed", range(8))
def test_the_default_unit_passes_whatever_the_noise(tmp_path, seed):
    result, _ = emulated_sun_run(tmp_path, seed=seed)
    assert result.outcome is Outcome.PASS, [m.name for m in result.record.measurements if m.outcome != "PASS"]
    assert result.record.data["max_error_deg"] < 2.0
