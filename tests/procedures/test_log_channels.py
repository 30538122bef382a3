"""What each procedure's log holds as channels, and how Foxglove and strict MCAP tools read it: only the topics
the procedure declares, their Foxglove twins valid against Foxglove's schemas, log times that never go back,
publish times that are the samples' times, and a layout per procedure wired to the topics its log has."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader

import procedures
from bench.analysis import rotations
from bench.log.logfile import summarise
from bench.log.specs import run_channels
from bench.run.runner import execute
from bench.run.session import emulated_setup
from fixtures import DEFAULT_PROFILE
from fixtures.profile import load_profile
from procedures.record.descriptor import RecordOptions
from procedures.six_position.descriptor import SixPositionOptions

ROOT = Path(__file__).resolve().parents[2]
LAYOUTS = ROOT / "docs" / "foxglove"
# recorded since procedures declare their channels
CHANNELS_DECLARED = {"self_test_emulated_crc.mcap", "imu_calibration_emulated_crc.mcap",
                     *(p.name for p in (ROOT / "tests" / "data" / "logs").glob("*_batched.mcap"))}
OLD_LOGS = sorted(p for p in (ROOT / "tests" / "data" / "logs").glob("*.mcap") if p.name not in CHANNELS_DECLARED)
OPTIONS = {"six-position": SixPositionOptions(capture_seconds=0.5), "record": RecordOptions(duration_s=0.5)}
PROCEDURES = ("six-position", "sun-vector", "attitude-check", "record")


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("channels")
    found = {}
    for name in PROCEDURES:
        setup, _ = emulated_setup(procedures.get(name), load_profile(DEFAULT_PROFILE), out, seed=2,
                                  options=OPTIONS.get(name))
        found[name] = execute(setup).run_dir / "run.mcap"
    return found


def read(path: Path):
    """(schema, channel, message) of every message in file order, and the summary's channels."""
    with path.open("rb") as fh:
        reader = make_reader(fh)
        return list(reader.iter_messages(log_time_order=False)), reader.get_summary()


def declared(name: str) -> set[str]:
    channels = run_channels(procedures.get(name))
    return {t.name for t in channels["topics"]} | {tw.topic.name for tw in channels["twins"]
                                                    if tw.source in {t.name for t in channels["topics"]}}


@pytest.mark.parametrize("name", PROCEDURES)
def test_a_log_registers_only_what_its_procedure_declares(logs, name):
    _, summary = read(logs[name])
    topics = {ch.topic for ch in summary.channels.values()}
    assert topics == declared(name)
    assert len(topics) == len(summary.channels)  # one channel a topic
    if name == "sun-vector":
        assert "/imu/sample" not in topics and "/mag/sample" not in topics  # the light test reads no IMU
    if name == "record":
        assert "/operator/prompt" not in topics  # a streaming capture asks the technician nothing
    else:
        assert "/operator/prompt" in topics


@pytest.mark.parametrize("name", PROCEDURES)
def test_log_time_never_goes_back_in_the_file(logs, name):
    """What `pymcap-cli doctor --strict-message-order` asks: log times non-decreasing over the whole file, in
    the order the messages are stored (not the reader's time order)."""
    messages, _ = read(logs[name])
    log_times = [m.log_time for _, _, m in messages]
    assert len(log_times) > 50 and log_times == sorted(log_times)


def test_publish_time_is_the_sample_s_time_and_log_time_when_it_was_received(logs):
    messages, _ = read(logs["six-position"])
    drains = [(json.loads(m.data)["sample_time"], m) for _, ch, m in messages if ch.topic == "/imu/samples"]
    assert sum(len(t) for t, _ in drains) > 1000
    assert all(m.publish_time == round(t[0] * 1e9) for t, m in drains)  # a drain: its first sample's time
    # a FIFO sample is read after it was taken: its drain is logged after its last sample was taken
    assert all(m.log_time >= round(t[-1] * 1e9) for t, m in drains)


@pytest.mark.parametrize("name", PROCEDURES)
def test_every_foxglove_twin_is_valid_against_its_schema(logs, name):
    messages, _ = read(logs[name])
    twins = [(s, ch, m) for s, ch, m in messages if s.name.startswith("foxglove.")]
    assert twins and {s.name for s, _, _ in twins} >= {"foxglove.Log"}
    for schema, channel, message in twins:
        assert schema.encoding == "jsonschema" and channel.message_encoding == "json"
        jsonschema.validate(json.loads(message.data), json.loads(schema.data))


def test_the_logs_messages_are_the_procedure_s_events_and_prompts(logs):
    messages, _ = read(logs["six-position"])
    events = [json.loads(m.data) for _, ch, m in messages if ch.topic == "/procedure/event"]
    prompts = [json.loads(m.data) for _, ch, m in messages if ch.topic == "/operator/prompt"]
    logged = [json.loads(m.data) for _, ch, m in messages if ch.topic == "/foxglove/log"]
    assert len(logged) == len(events) + len(prompts) and prompts
    assert [e["message"] for e in events] == [x["message"] for x in logged if not x["name"].startswith("prompt")]
    assert {x["file"] for x in logged} >= {e["step"] for e in events}  # the step in the Log panel's file column


def test_attitude_check_transforms_are_the_conjugates_of_its_quaternions(logs):
    messages, _ = read(logs["attitude-check"])
    estimates = [json.loads(m.data) for _, ch, m in messages if ch.topic == "/attitude/estimate"]
    frames = [json.loads(m.data) for _, ch, m in messages if ch.topic == "/foxglove/unit_pose"]
    truth = [f for f in frames if f["child_frame_id"] == "unit"]
    assert len(truth) == len(estimates) >= 3 and {f["parent_frame_id"] for f in frames} == {"fixture"}
    solved = [e for e in estimates if e["estimate_quaternion"] is not None]
    assert len([f for f in frames if f["child_frame_id"] == "unit_estimate"]) == len(solved)
    for estimate, frame in zip(estimates, truth, strict=True):
        r = frame["rotation"]
        # the child's pose in the parent maps body coordinates to fixture ones: the sun seen by the unit, turned
        # back by the transform, is the sun in the fixture frame
        q_fox = np.array([r["w"], r["x"], r["y"], r["z"]])  # scalar first, for the Hamilton rotation below
        sun_fixture = np.asarray(estimate["sun_fixture"])
        sun_body = rotations.rotate(np.asarray(estimate["truth_quaternion"]), sun_fixture)
        np.testing.assert_allclose(rotations.rotate(q_fox, sun_body), sun_fixture, atol=1e-9)


def test_six_position_transforms_follow_the_jig(logs):
    messages, _ = read(logs["six-position"])
    states = [json.loads(m.data) for _, ch, m in messages if ch.topic == "/fixture/state"]
    frames = [json.loads(m.data) for _, ch, m in messages if ch.topic == "/foxglove/unit_pose"]
    known = [s for s in states if s["body_from_lab_quaternion"] is not None]
    assert len(frames) == len(known) == 6
    for state, frame in zip(known, frames, strict=True):
        q = state["body_from_lab_quaternion"]
        assert frame["rotation"] == pytest.approx({"x": -q[1], "y": -q[2], "z": -q[3], "w": q[0]})
        assert (frame["parent_frame_id"], frame["child_frame_id"]) == ("lab", "unit")


def test_six_position_poses_are_where_the_jig_puts_the_unit_not_where_it_was(logs):
    """Each /fixture/state (and so the 3D view) holds the position placed: body axis P up means lab up is +P in
    the body (seed Table 1), not the pose the unit is turning away from when the state is logged."""
    messages, _ = read(logs["six-position"])
    states = [json.loads(m.data) for _, ch, m in messages if ch.topic == "/fixture/state"]
    known = [s for s in states if s["body_from_lab_quaternion"] is not None]
    assert [s["placed"] for s in known] == ["+Z up", "-Z up", "+Y up", "-Y up", "+X up", "-X up"]
    for state in known:
        sign, axis = state["placed"][0], "XYZ".index(state["placed"][1])
        up_body = rotations.rotate(np.array(state["body_from_lab_quaternion"]), np.array([0.0, 0.0, 1.0]))
        expected = np.zeros(3)
        expected[axis] = 1.0 if sign == "+" else -1.0
        np.testing.assert_allclose(up_body, expected, atol=1e-9)


def test_sun_vector_arrows_are_the_lamp_and_the_estimate(logs):
    messages, _ = read(logs["sun-vector"])
    estimates = [json.loads(m.data) for _, ch, m in messages if ch.topic == "/light/estimate"]
    scenes = [json.loads(m.data) for _, ch, m in messages if ch.topic == "/foxglove/sun_vectors"]
    assert len(scenes) == len(estimates) > 5
    for estimate, scene in zip(estimates, scenes, strict=True):
        (entity,) = scene["entities"]
        assert entity["frame_id"] == "unit"
        truth = entity["arrows"][0]["pose"]["orientation"]
        q = np.array([truth["w"], truth["x"], truth["y"], truth["z"]])
        np.testing.assert_allclose(rotations.rotate(q, np.array([1.0, 0.0, 0.0])), estimate["truth_body"],
                                   atol=1e-9)
        assert len(entity["arrows"]) == 1 + (estimate["estimate_body"] is not None)


def layout_topics(layout: dict) -> set[str]:
    """The topics a Foxglove layout's panels read."""
    found = set()
    for panel_id, config in layout["configById"].items():
        kind = panel_id.split("!")[0]
        if kind == "3D":
            found |= set(config["topics"])
        elif kind == "Plot":
            paths = [p["value"] for p in config["paths"]] + [config.get("xAxisPath", {}).get("value", "/")]
            found |= {p.split(".")[0] for p in paths if p != "/"}
        elif kind == "RosOut":
            found.add(config["topicToRender"])
        elif kind == "RawMessages":
            found.add(config["topicPath"].split(".")[0])
    return found


def panels_in(tree) -> list[str]:
    return [tree] if isinstance(tree, str) else panels_in(tree["first"]) + panels_in(tree["second"])


@pytest.mark.parametrize("name", PROCEDURES)
def test_each_procedure_has_a_layout_wired_to_its_log(logs, name):
    layout = json.loads((LAYOUTS / f"{name}.json").read_text(encoding="utf-8"))
    shown = panels_in(layout["layout"])
    assert sorted(shown) == sorted(layout["configById"])  # every panel placed, none missing a config
    kinds = {p.split("!")[0] for p in shown}
    assert kinds >= {"Plot", "RosOut", "RawMessages"} and (name == "record" or "3D" in kinds)
    _, summary = read(logs[name])
    assert layout_topics(layout) <= {ch.topic for ch in summary.channels.values()}


@pytest.mark.parametrize("path", OLD_LOGS, ids=lambda p: p.name)
def test_old_logs_with_every_channel_registered_still_read(path):
    """Logs written before the channels were declared register every topic, some of them empty: the
    summary lists those with no messages and counts the others."""
    summary = summarise(path)
    counts = {t.topic: t.messages for t in summary.topics}
    assert summary.finished and summary.message_count == sum(counts.values()) > 0
    assert 0 in counts.values()  # an empty channel (a sun-vector log's /imu/sample, a six-position's /light/*)
    assert counts["/result"] == 1
