"""The Foxglove twins' conventions: the conjugate between our quaternions and a FrameTransform, arrows along
+x, Foxglove's {sec, nsec} and log levels, and messages valid against the schemas Foxglove publishes."""

import json
import math

import jsonschema
import numpy as np
import pytest

from bench.analysis import rotations
from bench.log import foxglove
from bench.log.runlog import RunLog
from bench.log.schema import ALL_TOPICS, OPERATOR_PROMPT, PROCEDURE_EVENT
from bench.run.clock import VirtualClock


def foxglove_matrix(q: dict) -> np.ndarray:
    """The rotation matrix of a Foxglove quaternion {x, y, z, w} (Hamilton's, as Foxglove's 3D panel and
    three.js use it), written out here rather than taken from the bench's own rotations."""
    x, y, z, w = q["x"], q["y"], q["z"], q["w"]
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_a_known_rotation_puts_the_body_axes_where_the_reference_sees_them():
    # The unit turned +90° about the fixture's z: its +x axis then points along the fixture's +y. In our
    # convention v_body = A(q) v_ref, the fixture's +y reads as the body's +x ...
    q = [math.cos(math.pi / 4), 0.0, 0.0, -math.sin(math.pi / 4)]
    np.testing.assert_allclose(rotations.rotate(np.array(q), np.array([0.0, 1.0, 0.0])), [1, 0, 0], atol=1e-12)
    # ... and Foxglove's FrameTransform (child "unit" in parent "fixture") maps the body's +x to the fixture's +y
    rotation = foxglove.rotation_of(q)
    np.testing.assert_allclose(foxglove_matrix(rotation) @ [1.0, 0.0, 0.0], [0, 1, 0], atol=1e-12)
    assert rotation == pytest.approx({"x": 0.0, "y": 0.0, "z": math.sin(math.pi / 4), "w": math.cos(math.pi / 4)})


def test_a_reference_vector_seen_in_the_body_comes_back_through_the_transform():
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rotations.normalize(rng.normal(size=4))
        v_ref = rng.normal(size=3)
        v_body = rotations.rotate(q, v_ref)  # v_body = A(q) v_ref
        # p_parent = R(rotation) p_child: the body's coordinates of a vector give back its reference ones
        np.testing.assert_allclose(foxglove_matrix(foxglove.rotation_of(q)) @ v_body, v_ref, atol=1e-12)


@pytest.mark.parametrize("direction", [[1, 0, 0], [-1, 0, 0], [0, 0, 1], [0, -1, 0], [0.3, -0.5, 0.8],
                                       [-0.9999, 0.01, 0.0]])
def test_an_arrow_points_along_its_direction(direction):
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    orientation = foxglove.pointing_along(direction)
    assert math.isclose(sum(v * v for v in orientation.values()), 1.0, rel_tol=1e-12)
    # a Foxglove arrow with identity orientation points along +x
    np.testing.assert_allclose(foxglove_matrix(orientation) @ [1.0, 0.0, 0.0], d, atol=1e-9)


def test_a_time_becomes_seconds_and_nanoseconds():
    t = 1797504280.8693
    got = foxglove.stamp(t)
    assert got["sec"] == 1797504280 and 0 <= got["nsec"] < 10 ** 9
    assert got["sec"] * 10 ** 9 + got["nsec"] == int(round(t * 1e9))  # the same ns as the message's MCAP time
    assert foxglove.stamp(12.0) == {"sec": 12, "nsec": 0}


def test_log_levels_are_foxglove_s():
    # foxglove.LogLevel: UNKNOWN 0, DEBUG 1, INFO 2, WARNING 3, ERROR 4, FATAL 5
    (event,) = foxglove.FRAMEWORK_TWINS[0].make({"time": 5.5, "step": "capture", "event": "bump",
                                                "level": "warning", "message": "the jig moved"})
    assert event == {"timestamp": {"sec": 5, "nsec": 500_000_000}, "level": 3, "message": "the jig moved",
                     "name": "bump", "file": "capture", "line": 0}
    (prompt,) = foxglove.FRAMEWORK_TWINS[1].make({"time": 6.0, "kind": "confirm", "text": "Place it.",
                                                 "answer": None})
    assert prompt["level"] == 2 and prompt["message"] == "Place it.\n(no answer came)"


def test_twins_are_written_beside_their_source_valid_against_their_schemas(tmp_path):
    transform = foxglove.transforms("/attitude/estimate", "/foxglove/unit_pose", parent="fixture",
                                    children={"unit": "truth_quaternion", "unit_estimate": "estimate_quaternion"})
    sun = foxglove.arrows("/light/estimate", "/foxglove/sun_vectors", frame="unit", entity="sun",
                          drawn=(foxglove.Arrow("truth_body", (1, 1, 0, 1)),
                                 foxglove.Arrow("estimate_body", (0, 0, 1, 1))))
    topics = {t.name: t for t in ALL_TOPICS}
    log = RunLog(tmp_path / "run.mcap", VirtualClock(100.0), {},
                 topics=(topics["/attitude/estimate"], topics["/light/estimate"], PROCEDURE_EVENT, OPERATOR_PROMPT),
                 twins=(*foxglove.FRAMEWORK_TWINS, transform, sun))
    q = [0.9, 0.1, -0.3, 0.2]
    log.write(topics["/attitude/estimate"], {"time": 100.5, "truth_quaternion": q, "estimate_quaternion": None})
    log.write(topics["/light/estimate"], {"time": 101.0, "truth_body": [0, 0, 1], "estimate_body": [0, 0.1, 0.99]})
    log.write(PROCEDURE_EVENT, {"time": 101.5, "step": "s", "event": "e", "level": "error", "message": "m"})
    log.close()
    from mcap.reader import make_reader
    with open(tmp_path / "run.mcap", "rb") as fh:
        got = [(sch.name, sch.encoding, ch.topic, ch.message_encoding, json.loads(sch.data), json.loads(m.data),
                m.publish_time) for sch, ch, m in make_reader(fh).iter_messages()]
    twins = [g for g in got if g[0].startswith("foxglove.")]
    assert [(g[0], g[2]) for g in twins] == [("foxglove.FrameTransform", "/foxglove/unit_pose"),
                                             ("foxglove.SceneUpdate", "/foxglove/sun_vectors"),
                                             ("foxglove.Log", "/foxglove/log")]
    for name, encoding, _, message_encoding, schema, message, _ in twins:
        assert encoding == "jsonschema" and message_encoding == "json" and schema["title"] == name
        jsonschema.validate(message, schema)
    frame = twins[0][5]  # the estimate is null: only the truth's transform
    assert (frame["parent_frame_id"], frame["child_frame_id"]) == ("fixture", "unit")
    assert frame["timestamp"] == {"sec": 100, "nsec": 500_000_000}
    assert [len(e["arrows"]) for e in twins[1][5]["entities"]] == [2]
    assert twins[2][5]["level"] == 4
    # a twin is of the same time as its source
    assert [g[6] for g in got if g[2] == "/foxglove/unit_pose"] == [g[6] for g in got if g[2] == "/attitude/estimate"]


def test_our_schemas_are_parts_of_foxglove_s():
    """Foxglove's 3D and Log panels pick channels by the schema's name; what we declare is a subset of the
    published definitions, with their field names and types."""
    assert foxglove.FRAME_TRANSFORM_SCHEMA["title"] == "foxglove.FrameTransform"
    assert set(foxglove.FRAME_TRANSFORM_SCHEMA["properties"]) == {"timestamp", "parent_frame_id", "child_frame_id",
                                                                  "translation", "rotation"}
    assert set(foxglove.LOG_SCHEMA["properties"]) == {"timestamp", "level", "message", "name", "file", "line"}
    entity = foxglove.SCENE_UPDATE_SCHEMA["properties"]["entities"]["items"]["properties"]
    # the published SceneEntity requires all of these (foxglove-sdk schemas/jsonschema/SceneEntity.json)
    assert {"timestamp", "frame_id", "id", "lifetime", "frame_locked", "metadata", "arrows", "cubes", "spheres",
            "cylinders", "lines", "triangles", "texts", "models"} == set(entity)
    entity_schema = foxglove.SCENE_UPDATE_SCHEMA["properties"]["entities"]["items"]
    assert set(entity_schema["required"]) == set(entity)  # as Foxglove's: a missing array fails a strict reader
    assert set(foxglove.FRAME_TRANSFORM_SCHEMA["required"]) == set(foxglove.FRAME_TRANSFORM_SCHEMA["properties"])
    arrow = entity["arrows"]["items"]["properties"]
    assert set(arrow) == {"pose", "shaft_length", "shaft_diameter", "head_length", "head_diameter", "color"}
    for schema in (foxglove.FRAME_TRANSFORM_SCHEMA, foxglove.LOG_SCHEMA, foxglove.SCENE_UPDATE_SCHEMA):
        jsonschema.Draft7Validator.check_schema(schema)
