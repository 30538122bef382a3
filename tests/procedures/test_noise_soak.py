"""The noise run waits for the die to soak: on a self-heating unit with tempcos, through the CLI.

tests/data/thermal_unit.toml's die settles 6 °C above the air with a 240 s lag, and its gyro bias moves by up
to 0.03 °/s/°C: captured at once, the warm-up drift reads as bias instability (B 1.6–1.9 × the truth in 600 s).
Two 600 s runs of one seed are shared by the module, one soaked and one with --no-soak.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from bench.cli.app import main
from fixtures.profile import load_profile

UNIT = Path(__file__).parents[1] / "data" / "thermal_unit.toml"
SEED = 3  # seeds 0, 2..6 soaked (README): gyro N 0.944..1.047 ×, B 0.70..1.22 × the truth (a 600 s capture's spread)
AXES = "xyz"


def _run(root: Path, *extra) -> tuple[int, dict]:
    out = root / "runs"
    code = main(["run", "noise", "--emulate", "--auto", "--duration", "600", "--profile", str(UNIT),
                 "--seed", str(SEED), "--out", str(out), *extra])
    (run_dir,) = out.iterdir()
    return code, json.loads((run_dir / "result.json").read_text()) | {"report_md": (run_dir / "report.md").read_text()}


@pytest.fixture(scope="module")
def soaked(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("soaked"))


@pytest.fixture(scope="module")
def unsoaked(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("unsoaked"), "--no-soak")


def _ratios(result: dict, sensor: str, term: str, truth: float) -> np.ndarray:
    terms = result["data"]["noise"][sensor]
    return np.array([terms[a][term] for a in AXES]) / truth


def test_a_soaked_capture_reads_the_units_own_noise_terms(soaked):
    """Issue 14's targets: N within ±5 %, B within ±25 % of the profile's truth."""
    code, result = soaked
    gyro = load_profile(UNIT).imu.gyro
    assert code == 0 and result["outcome"] == "PASS"
    n = _ratios(result, "gyro", "random_walk", gyro.noise_density)
    b = _ratios(result, "gyro", "bias_instability", gyro.bias_instability)
    assert np.all(np.abs(n - 1.0) <= 0.05), n
    assert np.all(np.abs(b - 1.0) <= 0.25), b


def test_the_soak_and_the_dies_drift_over_the_capture_are_in_result_json(soaked):
    """Stable means 0.05 °C/min over 5 min (the thermal procedure's criterion); a first-order lag's rate only
    falls from there, so over the 10 min capture the die moves by less than 0.05 °C/min × 10 min."""
    _, result = soaked
    soak, capture = result["data"]["soak"], result["data"]["capture"]
    assert soak["soak_s"] >= soak["window_s"] == 300.0 and abs(soak["rate_c_per_min"]) <= 0.05
    assert soak["die_c"] > 24.0 + 5.0  # it soaked at its self-heated temperature (air 24 °C, 6 °C above it)
    assert abs(capture["die_end_c"] - capture["die_start_c"]) < 0.5
    assert [s["name"] for s in result["steps"]] == ["connect", "place", "soak", "capture"]
    minutes = f"after a soak of {soak['soak_s'] / 60:.0f} min"
    assert minutes in result["report_md"] and "B from the fitted floor / 0.664" in result["report_md"]


def test_without_the_soak_the_warm_up_drift_reads_as_bias_instability(soaked, unsoaked):
    """The same seed captured at once: the die climbs through its tempcos during the capture, and gyro B
    leaves ±25 % on some axis, far beyond the soaked run's worst, and every axis's accelerometer B reads
    well above the soaked run's."""
    gyro = load_profile(UNIT).imu.gyro
    accel = load_profile(UNIT).imu.accel
    code, result = unsoaked
    assert code == 0 and "soak" not in result["data"]
    assert [s["name"] for s in result["steps"]] == ["connect", "place", "capture"]
    capture = result["data"]["capture"]
    assert capture["die_end_c"] - capture["die_start_c"] > 1.0  # the warm-up, inside the capture
    b_soaked = _ratios(soaked[1], "gyro", "bias_instability", gyro.bias_instability)
    b_unsoaked = _ratios(result, "gyro", "bias_instability", gyro.bias_instability)
    # the drift's +1 slope is no line of the fit: it reads B far off, high from the curve's minimum or low
    # where the fitted +½ line takes it (bench/analysis/noise_fit.py reads the fitted floor)
    far = np.abs(np.log(b_unsoaked))
    assert np.max(np.abs(b_unsoaked - 1.0)) > 0.25 and np.max(far) > np.max(np.abs(np.log(b_soaked))) + 0.25
    a_soaked = _ratios(soaked[1], "accel", "bias_instability", accel.bias_instability * 1e6)
    a_unsoaked = _ratios(result, "accel", "bias_instability", accel.bias_instability * 1e6)
    assert np.all(a_unsoaked > 1.5 * a_soaked), (a_soaked, a_unsoaked)


def test_a_soak_not_reached_in_its_time_out_ends_the_run_error_in_one_sentence(tmp_path, capsys):
    """Two minutes into a 240 s lag the die still climbs about 1 °C/min: the soak times out."""
    out = tmp_path / "runs"
    code = main(["run", "noise", "--emulate", "--auto", "--duration", "30", "--profile", str(UNIT), "--seed", "1",
                 "--soak-window", "60", "--soak-timeout", "120", "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 3 and "Traceback" not in captured.out + captured.err
    (run_dir,) = out.iterdir()
    result = json.loads((run_dir / "result.json").read_text())
    assert result["outcome"] == "ERROR" and "capture" not in result["data"]
    error = result["error"]
    assert "did not soak within 2 min" in error and "the limit 0.05 °C/min" in error and "--no-soak" in error


@pytest.mark.parametrize(("argv", "words"), [(["--soak-window", "600", "--soak-timeout", "300"],
                                              "--soak-window (600 s) must be at least 10 s and at most"),
                                             (["--soak-rate", "0"], "--soak-rate must be above 0")])
def test_soak_criteria_that_cannot_be_met_are_refused_before_anything_opens(tmp_path, capsys, argv, words):
    code = main(["run", "noise", "--emulate", "--auto", "--duration", "30", "--out", str(tmp_path), *argv])
    _, err = capsys.readouterr()
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1
    assert not list(tmp_path.iterdir())
