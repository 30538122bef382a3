"""`bench simulate attitude`: what it writes, read back by a plain MCAP reader, and its usage errors."""

import json

import numpy as np
import pytest
from mcap.reader import make_reader

import procedures
from bench.analysis import rotations
from bench.cli.app import main
from bench.simulation import outputs
from bench.simulation.attitude_study import StudyOptions, run


@pytest.fixture(scope="module")
def study_folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim")
    assert main(["simulate", "attitude", "--duration", "60", "--seed", "3", "--out", str(out)]) == 0
    (folder,) = out.iterdir()
    return folder


def read_topics(path):
    messages = {}
    with path.open("rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages():
            assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
            messages.setdefault(channel.topic, []).append((message.log_time, json.loads(message.data)))
        metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    return messages, metadata


def test_the_folder_holds_log_report_and_summary(study_folder):
    names = {p.name for p in study_folder.iterdir()}
    assert {"simulation.mcap", "report.html", "report.md", "summary.json"} <= names
    assert "seed3" in study_folder.name
    html = (study_folder / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 4 and "Fig. 4.2" in html and "Fig. 4.3" in html
    summary = json.loads((study_folder / "summary.json").read_text())
    assert summary["options"]["seed"] == 3
    assert max(summary["statistics"]["ekf_attitude_rms_deg"]) < 0.01  # star tracker at 0.001°
    assert max(summary["statistics"]["quest_attitude_rms_deg"]) > 0.05  # QUEST alone: sun 0.1°, field 0.5°


def test_the_log_holds_truth_measurements_and_estimates_that_agree_with_each_other(study_folder):
    messages, metadata = read_topics(study_folder / "simulation.mcap")
    assert metadata["run"]["kind"] == "simulation"
    assert len(messages["/sim/truth"]) == len(messages["/sim/estimate"]) == 601
    assert len(messages["/sim/gyro"]) == 600 and len(messages["/sim/vectors"]) == 61
    assert len(messages["/sim/star_tracker"]) == 61 and len(messages["/sim/quest"]) == 61
    truth = {m["t_s"]: m for _, m in messages["/sim/truth"]}
    for log_time, est in messages["/sim/estimate"][::50]:
        q_true = np.array(truth[est["t_s"]]["quaternion"])
        error = rotations.quaternion_to_rotvec(rotations.multiply(est["quaternion"], rotations.conjugate(q_true)))
        np.testing.assert_allclose(error, est["attitude_error_rad"], atol=1e-12)
        assert log_time == messages["/sim/estimate"][0][0] + round(est["t_s"] * 1e9)
    # the logged measurements are what the truth predicts, within the sensors' σ
    for _, v in messages["/sim/vectors"][::10]:
        predicted = rotations.rotate(truth[v["t_s"]]["quaternion"], v["sun_ref"])
        assert np.degrees(np.arccos(np.clip(np.dot(predicted, v["sun_body"]), -1, 1))) < 0.6  # 0.1° σ per axis


def test_the_simulation_log_is_chunked_by_size_not_by_simulated_time(study_folder):
    """60 s of simulated time in a few hundred KB: one chunk or a few (a wall-time flush a second), no longer
    one a simulated second; its log times are the simulated times and never go back."""
    path = study_folder / "simulation.mcap"
    with path.open("rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        log_times = [m.log_time for _, _, m in reader.iter_messages(log_time_order=False)]
    chunks = summary.chunk_indexes
    assert 1 <= len(chunks) <= 3 and path.stat().st_size < 1024 * 1024
    assert max(c.message_end_time - c.message_start_time for c in chunks) > 20 * 10 ** 9
    assert log_times == sorted(log_times)


def test_log_info_and_verify_know_a_simulation(study_folder, capsys):
    log = str(study_folder / "simulation.mcap")
    assert main(["log", "verify", log]) == 0
    assert "a simulation log" in capsys.readouterr().out
    assert main(["log", "info", log]) == 0
    assert "attitude simulation, sensors tabletsat, seed 3" in capsys.readouterr().out
    assert main(["log", "reanalyze", log]) == 3  # like any log that cannot be re-analysed
    assert "is a simulation log, not a run" in capsys.readouterr().err


@pytest.mark.parametrize("args, words", [
    (["simulate", "orbit"], "unknown study 'orbit'"),
    (["simulate", "attitude", "--sensors", "mpu"], "unknown sensor set 'mpu'"),
    (["simulate", "attitude", "--duration", "1"], "--duration must be between 10 s"),
    (["simulate", "attitude", "--rate-deg-s", "1,2"], "three body rates"),
    (["simulate", "attitude", "--rate-deg-s", "1,2,900"], "±250 °/s"),
    (["simulate", "attitude", "--runs", "0"], "--runs must be between 1"),
    (["simulate", "attitude", "--runs", "500", "--duration", "3600"], "give fewer --runs or a shorter --duration"),
])
def test_usage_errors_are_one_sentence_and_exit_2(tmp_path, capsys, args, words):
    assert main(args + ["--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert words in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not any(tmp_path.iterdir())


def test_euler_angle_errors_follow_the_attitude_error_through_the_kinematics():
    from bench.simulation.attitude_study import StudyOptions, run

    study = run(StudyOptions(duration_s=30, seed=5))
    diff, sigma = study.euler_error_rad()
    angles = rotations.matrix_to_euler321(rotations.quaternion_to_matrix(study.q_est))
    e = study.attitude_error_rad()
    predicted = -np.linalg.solve(rotations.euler321_kinematics(angles), e[..., None])[..., 0]
    far_from_lock = np.abs(np.cos(angles[..., 0])) > 0.2
    # to first order in the ~1e-4 rad errors (the rest is of their square)
    assert np.max(np.abs(diff - predicted)[far_from_lock]) < 1e-3 * np.max(np.abs(e))
    assert np.all(sigma[far_from_lock] > 0)


def test_ctrl_c_during_a_simulation_is_one_sentence_and_exit_4(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen([sys.executable, "-m", "bench", "simulate", "attitude", "--duration", "20000", "--out",
                             str(tmp_path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not any(tmp_path.iterdir()):  # the study's folder is made first
        time.sleep(0.05)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 4, err
    assert "aborted: Ctrl-C during the simulation" in out and "Traceback" not in out + err


def test_a_campaign_over_a_folder_leaves_simulations_out(study_folder):
    from bench.log.campaign import campaign

    assert campaign(study_folder.parent, procedures.key_results) == []  # a simulation is no unit's run


@pytest.fixture(scope="module")
def star_tracker_study():
    return run(StudyOptions(duration_s=200, seed=2))  # 2,001 filter steps, a star-tracker fix each second


def test_with_the_star_tracker_the_bounds_are_an_envelope_and_the_error_stays_on_top(star_tracker_study):
    import matplotlib.pyplot as plt  # deferred as in the report: only the figure tests need it

    result = star_tracker_study
    assert outputs.update_period_s(result) == 1.0
    for name, args, kwargs in outputs.figure_specs(result):
        fig = outputs.three_axes_figure(*args, **kwargs)
        start = kwargs.get("from_index", 0)
        t, error, sigma = args[0][start:], args[1][start:], args[2]
        for i, ax in enumerate(fig.axes):
            blue = [line for line in ax.get_lines() if line.get_label() == "EKF error"]
            red = [line for line in ax.get_lines() if line.get_color() == "tab:red"]
            (error_line,) = blue
            assert np.array_equal(error_line.get_ydata(), error[:, i], equal_nan=True)  # drawn whole
            assert error_line.get_zorder() > max(artist.get_zorder() for artist in [*red, *ax.collections])
            upper = max(red, key=lambda line: np.nanmax(line.get_ydata()))
            te, ye = upper.get_xdata(), upper.get_ydata()
            assert len(te) <= 200  # one point per second at most, not a sawtooth of 2,001
            bound = 3 * sigma[kwargs.get("from_index", 0):, i]
            spans = np.searchsorted(te, t)  # each sample lies under the envelope of its span or the next
            lower_span = np.clip(spans - 1, 0, len(te) - 1)
            covered = np.maximum(ye[np.clip(spans, 0, len(te) - 1)], ye[lower_span])
            assert np.all((covered >= bound - 1e-12) | ~np.isfinite(bound)), name
        plt.close(fig)


def test_the_report_gives_runs_options_and_the_nees_band_line(tmp_path, capsys):
    assert main(["simulate", "attitude", "--duration", "30", "--runs", "3", "--seed", "4", "--rate-deg-s", "1,2,3",
                 "--out", str(tmp_path)]) == 0
    terminal = capsys.readouterr().out
    (folder,) = tmp_path.iterdir()
    page = (folder / "report.md").read_text()
    assert "seed 4, 3 runs" in page.splitlines()[0]
    assert "| Monte Carlo runs (--runs) | 3 " in page and "| initial body rate (--rate-deg-s) | 1 / 2 / 3 °/s |" in page
    (band,) = [line for line in page.splitlines() if "steps with the runs' mean NEES inside" in line]
    label, value = band.strip("| ").split(" | ")
    assert label.split(" inside ")[1] in terminal and value in terminal  # the line the terminal printed


def test_a_study_without_the_star_tracker_has_no_star_tracker_channel(tmp_path, study_folder):
    """Only the topics a study can write are channels (issue 13): the suite without a star tracker writes none."""
    assert main(["simulate", "attitude", "--duration", "10", "--seed", "1", "--sensors", "tabletsat-no-star-tracker",
                 "--out", str(tmp_path)]) == 0
    (folder,) = tmp_path.iterdir()
    with (folder / "simulation.mcap").open("rb") as fh:
        without = {c.topic for c in make_reader(fh).get_summary().channels.values()}
    with (study_folder / "simulation.mcap").open("rb") as fh:
        with_tracker = {c.topic for c in make_reader(fh).get_summary().channels.values()}
    assert "/sim/star_tracker" not in without and with_tracker - without == {"/sim/star_tracker"}
