"""Foxglove twins: channels in Foxglove's well-known JSON schemas beside the bench's own topics.

Foxglove's Plot and Raw Messages panels read any JSON channel, but its 3D and Log panels draw only messages
whose schema they know by name (``foxglove.FrameTransform``, ``foxglove.SceneUpdate``, ``foxglove.Log``).
So a topic may have a *twin*: for each message written on the source topic, the run log also writes the
twin's messages, converted from it, on a channel of one of those schemas. Which topics get a twin, and how,
each procedure declares in its ``log_specs`` with the builders here (:func:`transforms`, :func:`arrows`);
the events and prompts every run writes get their :data:`FRAMEWORK_TWINS`. The framework only turns a
declaration into messages.

The schemas are the parts of Foxglove's published JSON schemas (https://docs.foxglove.dev/docs/sdk/schemas,
the ``jsonschema`` definitions of foxglove/schemas) that the bench writes; field names, types and the
log-level numbers are theirs. Conventions (docs/foxglove/README.md):

- Times: ``timestamp`` {sec, nsec} is the source message's time (its publish time), never the log time.
- Rotations: the bench's quaternions are scalar first and map reference vectors into the body frame
  (v_body = A(q) · v_ref, :mod:`bench.analysis.rotations`). A FrameTransform gives the child frame's pose
  in its parent: p_parent = R(rotation) · p_child. With parent = the reference frame and child = the body,
  R = Aᵀ, so ``rotation`` is the conjugate of q, written {x, y, z, w}: {−q1, −q2, −q3, q0}.
- Arrows: a Foxglove arrow points along its pose's +x, so a direction d is drawn with the shortest rotation
  taking +x to d.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from bench.log.schema import OPERATOR_PROMPT, PROCEDURE_EVENT, Topic

_NUMBER = {"type": "number"}
_STRING = {"type": "string"}
TIME_SCHEMA = {"type": "object", "title": "time",
               "properties": {"sec": {"type": "integer", "minimum": 0},
                              "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}}
DURATION_SCHEMA = {"type": "object", "title": "duration",
                   "properties": {"sec": {"type": "integer"},
                                  "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}}
VECTOR3_SCHEMA = {"type": "object", "title": "foxglove.Vector3", "properties": dict.fromkeys("xyz", _NUMBER)}
QUATERNION_SCHEMA = {"type": "object", "title": "foxglove.Quaternion", "properties": dict.fromkeys("xyzw", _NUMBER)}
COLOR_SCHEMA = {"type": "object", "title": "foxglove.Color", "properties": dict.fromkeys("rgba", _NUMBER)}
POSE_SCHEMA = {"type": "object", "title": "foxglove.Pose",
               "properties": {"position": VECTOR3_SCHEMA, "orientation": QUATERNION_SCHEMA}}

FRAME_TRANSFORM_SCHEMA = {
    "title": "foxglove.FrameTransform", "description": "A transform between two reference frames in 3D space",
    "type": "object",
    "properties": {"timestamp": TIME_SCHEMA, "parent_frame_id": _STRING, "child_frame_id": _STRING,
                   "translation": VECTOR3_SCHEMA, "rotation": QUATERNION_SCHEMA}}

LOG_LEVELS = {"unknown": 0, "debug": 1, "info": 2, "warning": 3, "error": 4, "fatal": 5}  # foxglove.LogLevel
LOG_SCHEMA = {
    "title": "foxglove.Log", "description": "A log message", "type": "object",
    "properties": {"timestamp": TIME_SCHEMA,
                   "level": {"title": "foxglove.LogLevel",
                             "oneOf": [{"title": k.upper(), "const": v} for k, v in LOG_LEVELS.items()]},
                   "message": _STRING, "name": _STRING, "file": _STRING, "line": {"type": "integer", "minimum": 0}}}

ARROW_SCHEMA = {"type": "object", "title": "foxglove.ArrowPrimitive",
                "properties": {"pose": POSE_SCHEMA, "shaft_length": _NUMBER, "shaft_diameter": _NUMBER,
                               "head_length": _NUMBER, "head_diameter": _NUMBER, "color": COLOR_SCHEMA}}
KEY_VALUE_SCHEMA = {"type": "object", "title": "foxglove.KeyValuePair", "properties": {"key": _STRING,
                                                                                       "value": _STRING}}
# The primitive kinds of a foxglove.SceneEntity the bench does not draw: the published schema requires each array
# (empty here), so a strict reader accepts the entity.
OTHER_PRIMITIVES = ("cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models")
SCENE_UPDATE_SCHEMA = {
    "title": "foxglove.SceneUpdate", "description": "An update to the entities displayed in a 3D scene",
    "type": "object",
    "properties": {
        "deletions": {"type": "array", "items": {
            "type": "object", "title": "foxglove.SceneEntityDeletion",
            "properties": {"timestamp": TIME_SCHEMA, "type": {"oneOf": [{"title": "MATCHING_ID", "const": 0},
                                                                        {"title": "ALL", "const": 1}]},
                           "id": _STRING}}},
        "entities": {"type": "array", "items": {
            "type": "object", "title": "foxglove.SceneEntity",
            "properties": {"timestamp": TIME_SCHEMA, "frame_id": _STRING, "id": _STRING,
                           "lifetime": DURATION_SCHEMA, "frame_locked": {"type": "boolean"},
                           "metadata": {"type": "array", "items": KEY_VALUE_SCHEMA},
                           "arrows": {"type": "array", "items": ARROW_SCHEMA},
                           **{kind: {"type": "array", "items": {"type": "object"}} for kind in OTHER_PRIMITIVES}}}}}}


def _require_every_property(schema: dict[str, Any]) -> dict[str, Any]:
    """Foxglove's published JSON schemas require every field of every object: ours say so too, so a message the
    bench writes without one fails its own channel's schema as it would fail Foxglove's."""
    if isinstance(schema.get("properties"), dict):
        schema["required"] = list(schema["properties"])
        for value in schema["properties"].values():
            _require_every_property(value)
    if isinstance(schema.get("items"), dict):
        _require_every_property(schema["items"])
    return schema


for _schema in (FRAME_TRANSFORM_SCHEMA, LOG_SCHEMA, SCENE_UPDATE_SCHEMA):
    _require_every_property(_schema)


def frame_transform_topic(name: str) -> Topic:
    return Topic(name, "foxglove.FrameTransform", FRAME_TRANSFORM_SCHEMA)


def scene_update_topic(name: str) -> Topic:
    return Topic(name, "foxglove.SceneUpdate", SCENE_UPDATE_SCHEMA)


LOG_TOPIC = Topic("/foxglove/log", "foxglove.Log", LOG_SCHEMA)


@dataclass(frozen=True)
class Twin:
    """``source``'s messages also written on ``topic``: ``make(message)`` gives the twin's messages (none when
    the source message lacks what they need, e.g. an attitude the emulator alone knows)."""

    source: str
    topic: Topic
    make: Callable[[dict[str, Any]], list[dict[str, Any]]]


def stamp(t_s: float) -> dict[str, int]:
    """Seconds since the epoch as Foxglove's {sec, nsec}."""
    ns = int(round(float(t_s) * 1e9))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def rotation_of(q_ref_to_body: Sequence[float]) -> dict[str, float]:
    """The FrameTransform rotation (child = body in parent = reference) of a scalar-first reference→body
    quaternion: its conjugate, as {x, y, z, w} (see the module's docstring)."""
    q0, q1, q2, q3 = (float(v) for v in q_ref_to_body)
    norm = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    return {"x": -q1 / norm, "y": -q2 / norm, "z": -q3 / norm, "w": q0 / norm}


def pointing_along(direction: Sequence[float]) -> dict[str, float]:
    """The orientation {x, y, z, w} that turns +x onto ``direction`` by the shortest rotation (an arrow's)."""
    x, y, z = (float(v) for v in direction)
    n = math.sqrt(x * x + y * y + z * z)
    x, y, z = x / n, y / n, z / n
    w = 1.0 + x  # the quaternion (1 + x̂·d, x̂ × d), normalised: half the angle between +x and d
    if w < 1e-9:  # d = −x: any half turn about an axis normal to x
        return {"x": 0.0, "y": 0.0, "z": 1.0, "w": 0.0}
    qx, qy, qz = 0.0, -z, y
    m = math.sqrt(w * w + qy * qy + qz * qz)
    return {"x": qx, "y": qy / m, "z": qz / m, "w": w / m}


def transforms(source: str, topic: str, parent: str, children: dict[str, str], time: str = "time") -> Twin:
    """A FrameTransform per child frame of each ``source`` message: ``children`` maps the child frame's name
    to the message's key holding the reference→body quaternion of that frame in ``parent`` (null: none)."""

    def make(message: dict[str, Any]) -> list[dict[str, Any]]:
        return [{"timestamp": stamp(message[time]), "parent_frame_id": parent, "child_frame_id": child,
                 "translation": {"x": 0.0, "y": 0.0, "z": 0.0}, "rotation": rotation_of(message[key])}
                for child, key in children.items() if message.get(key) is not None]

    return Twin(source, frame_transform_topic(topic), make)


@dataclass(frozen=True)
class Arrow:
    """One arrow of an :func:`arrows` twin: drawn from the frame's origin along the unit vector in ``key``,
    ``length_m`` long, in ``color`` (r, g, b, a from 0 to 1)."""

    key: str
    color: tuple[float, float, float, float]
    length_m: float = 1.0


def _arrow(direction: Sequence[float], arrow: Arrow) -> dict[str, Any]:
    r, g, b, a = arrow.color
    return {"pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0}, "orientation": pointing_along(direction)},
            "shaft_length": 0.8 * arrow.length_m, "shaft_diameter": 0.03 * arrow.length_m,
            "head_length": 0.2 * arrow.length_m, "head_diameter": 0.08 * arrow.length_m,
            "color": {"r": r, "g": g, "b": b, "a": a}}


def arrows(source: str, topic: str, frame: str, entity: str, drawn: Sequence[Arrow], time: str = "time") -> Twin:
    """A SceneUpdate of each ``source`` message: entity ``entity`` in ``frame`` with one arrow per ``drawn``
    whose vector the message holds (a null vector draws none), replacing what the last message drew."""

    def make(message: dict[str, Any]) -> list[dict[str, Any]]:
        when = stamp(message[time])
        shown = [_arrow(message[a.key], a) for a in drawn if message.get(a.key) is not None]
        metadata = [{"key": a.key, "value": "shown" if message.get(a.key) is not None else "none"} for a in drawn]
        return [{"deletions": [], "entities": [{
            "timestamp": when, "frame_id": frame, "id": entity, "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": True, "metadata": metadata, "arrows": shown, **{kind: [] for kind in OTHER_PRIMITIVES}}]}]

    return Twin(source, scene_update_topic(topic), make)


def _event_log(message: dict[str, Any]) -> list[dict[str, Any]]:
    level = LOG_LEVELS.get(str(message.get("level", "info")).lower(), LOG_LEVELS["unknown"])
    return [{"timestamp": stamp(message["time"]), "level": level, "message": str(message.get("message", "")),
             "name": str(message.get("event", "")), "file": str(message.get("step", "")), "line": 0}]


def _prompt_log(message: dict[str, Any]) -> list[dict[str, Any]]:
    answer = message.get("answer")
    said = "no answer came" if answer is None else f"answer: {answer!r}"
    return [{"timestamp": stamp(message["time"]), "level": LOG_LEVELS["info"],
             "message": f"{message.get('text', '')}\n({said})", "name": f"prompt {message.get('kind', '')}".strip(),
             "file": "", "line": 0}]


# Every run's procedure events and operator prompts, on the one Log channel.
FRAMEWORK_TWINS = (Twin(PROCEDURE_EVENT.name, LOG_TOPIC, _event_log),
                   Twin(OPERATOR_PROMPT.name, LOG_TOPIC, _prompt_log))
