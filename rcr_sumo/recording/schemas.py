"""Channels of an rcr-sumo episode log and the JSON schemas of their messages.

Every message is JSON (MCAP ``message_encoding = "json"``) with a JSON schema (``schema
encoding = "jsonschema"``). Where Foxglove has a schema for a thing (a pose, a scene, a
grid, a log line) the channel uses it under Foxglove's exact name, so Foxglove displays the
log without configuration; the schemas below follow foxglove-sdk's ``schemas/jsonschema``
(without the optional ``message_id`` / ``lineage`` fields, which rcr-sumo never writes).
What Foxglove has no schema for gets a project schema named ``rcr_sumo.*``.

A schema is kept as JSON text in a frozen :class:`ChannelSpec`, never as a shared dict, so
no caller can change it for everyone; :func:`schema_of` parses a fresh copy.
"""

from __future__ import annotations

import json
import typing
from dataclasses import dataclass

from mcap.well_known import MessageEncoding, SchemaEncoding

from rcr_sumo.maps.semantic_map import WALKABLE_CLASSES
from rcr_sumo.recording.records import Outcome, StepRecord

# Version of the log layout (topics, project schemas, metadata names). Bump it when a
# reader of the old layout would misread the new one; the reader refuses newer versions.
LOG_FORMAT_VERSION = 1

MESSAGE_ENCODING = MessageEncoding.JSON  # "json" in the MCAP format registry
SCHEMA_ENCODING = SchemaEncoding.JSONSchema  # "jsonschema"
WORLD_FRAME = "world"  # SUMO's x/y frame, the semantic map's frame
AGENT_FRAME = "agent"

# Metadata record names (MCAP Metadata: name -> string-to-string map).
META_EPISODE = "rcr_sumo.episode"  # episode id, seed, method, map, versions
META_SCENARIO = "rcr_sumo.scenario"  # {"json": the scenario dict as JSON text}

# Foxglove enums used here (numeric values from foxglove-sdk).
LINE_STRIP = 0
LINE_LOOP = 1
DELETE_ALL = 1  # SceneEntityDeletionType.ALL
NUMERIC_UINT8 = 1  # NumericType.UINT8
LOG_LEVELS = {"unknown": 0, "debug": 1, "info": 2, "warning": 3, "error": 4, "fatal": 5}


# --- building blocks of Foxglove's schemas -------------------------------------------------
def _obj(properties: dict, required: list[str] | None = None, title: str | None = None) -> dict:
    schema = {"type": "object", "properties": properties}
    if title:
        schema = {"title": title, **schema}
    schema["required"] = list(properties) if required is None else required
    return schema


def _time() -> dict:
    return {
        "type": "object",
        "title": "time",
        "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
        },
    }


def _duration() -> dict:
    return {
        "type": "object",
        "title": "duration",
        "properties": {
            "sec": {"type": "integer"},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999},
        },
    }


def _numbers(names: str, title: str) -> dict:
    return _obj({name: {"type": "number"} for name in names}, title=title)


def _vector3() -> dict:
    return _numbers("xyz", "foxglove.Vector3")


def _point3() -> dict:
    return _numbers("xyz", "foxglove.Point3")


def _quaternion() -> dict:
    return _numbers("xyzw", "foxglove.Quaternion")


def _color() -> dict:
    return _numbers("rgba", "foxglove.Color")


def _pose() -> dict:
    return _obj({"position": _vector3(), "orientation": _quaternion()}, title="foxglove.Pose")


def _enum(title: str, values: dict[str, int]) -> dict:
    return {"title": title, "oneOf": [{"title": k.upper(), "const": v} for k, v in values.items()]}


def _array(items: dict) -> dict:
    return {"type": "array", "items": items}


def _string() -> dict:
    return {"type": "string"}


def _boolean() -> dict:
    return {"type": "boolean"}


def _number() -> dict:
    return {"type": "number"}


def _integer(minimum: int | None = 0) -> dict:
    return {"type": "integer"} if minimum is None else {"type": "integer", "minimum": minimum}


def _cube_primitive() -> dict:
    return _obj(
        {"pose": _pose(), "size": _vector3(), "color": _color()}, title="foxglove.CubePrimitive"
    )


def _line_primitive() -> dict:
    line_type = _enum("foxglove.LineType", {"line_strip": 0, "line_loop": 1, "line_list": 2})
    return _obj(
        {
            "type": line_type,
            "pose": _pose(),
            "thickness": _number(),
            "scale_invariant": _boolean(),
            "points": _array(_point3()),
            "color": _color(),
            "colors": _array(_color()),
            "indices": _array(_integer()),
        },
        title="foxglove.LinePrimitive",
    )


def _text_primitive() -> dict:
    return _obj(
        {
            "pose": _pose(),
            "billboard": _boolean(),
            "font_size": _number(),
            "scale_invariant": _boolean(),
            "color": _color(),
            "text": _string(),
        },
        title="foxglove.TextPrimitive",
    )


def _scene_entity() -> dict:
    # rcr-sumo draws cubes, lines and texts; the other primitive lists are always empty but
    # Foxglove's schema requires them, so they are declared (loosely) and written as [].
    other = _array({"type": "object"})
    return _obj(
        {
            "timestamp": _time(),
            "frame_id": _string(),
            "id": _string(),
            "lifetime": _duration(),
            "frame_locked": _boolean(),
            "metadata": _array(
                _obj({"key": _string(), "value": _string()}, title="foxglove.KeyValuePair")
            ),
            "arrows": other,
            "cubes": _array(_cube_primitive()),
            "spheres": other,
            "cylinders": other,
            "lines": _array(_line_primitive()),
            "triangles": other,
            "texts": _array(_text_primitive()),
            "models": other,
        },
        title="foxglove.SceneEntity",
    )


def _scene_entity_deletion() -> dict:
    return _obj(
        {
            "timestamp": _time(),
            "type": _enum("foxglove.SceneEntityDeletionType", {"matching_id": 0, "all": 1}),
            "id": _string(),
        },
        title="foxglove.SceneEntityDeletion",
    )


# --- Foxglove schemas ----------------------------------------------------------------------
def _pose_in_frame() -> dict:
    return _obj({"timestamp": _time(), "frame_id": _string(), "pose": _pose()})


def _poses_in_frame() -> dict:
    return _obj({"timestamp": _time(), "frame_id": _string(), "poses": _array(_pose())})


def _frame_transform() -> dict:
    return _obj(
        {
            "timestamp": _time(),
            "parent_frame_id": _string(),
            "child_frame_id": _string(),
            "translation": _vector3(),
            "rotation": _quaternion(),
        }
    )


def _scene_update() -> dict:
    return _obj(
        {"deletions": _array(_scene_entity_deletion()), "entities": _array(_scene_entity())}
    )


def _grid() -> dict:
    numeric = _enum(
        "foxglove.NumericType",
        {
            "unknown": 0,
            "uint8": 1,
            "int8": 2,
            "uint16": 3,
            "int16": 4,
            "uint32": 5,
            "int32": 6,
            "float32": 7,
            "float64": 8,
        },
    )
    field = _obj(
        {"name": _string(), "offset": _integer(), "type": numeric},
        title="foxglove.PackedElementField",
    )
    return _obj(
        {
            "timestamp": _time(),
            "frame_id": _string(),
            "pose": _pose(),
            "column_count": _integer(),
            "cell_size": _numbers("xy", "foxglove.Vector2"),
            "row_stride": _integer(),
            "cell_stride": _integer(),
            "fields": _array(field),
            "data": {"type": "string", "contentEncoding": "base64"},
        }
    )


def _log() -> dict:
    return _obj(
        {
            "timestamp": _time(),
            "level": _enum("foxglove.LogLevel", LOG_LEVELS),
            "message": _string(),
            "name": _string(),
            "file": _string(),
            "line": _integer(),
        }
    )


# --- project schemas -----------------------------------------------------------------------
def _nullable(schema: dict) -> dict:
    return {**schema, "type": [schema["type"], "null"]}


_FIELD_SCHEMAS = {int: _integer, float: _number, str: _string, bool: _boolean}


def _field_schema(annotation) -> dict:
    """The JSON schema of a record field's type: ``int`` (a count, so >= 0), ``float``,
    ``str``, ``bool``, or one of them ``| None``."""
    options = typing.get_args(annotation)
    if type(None) in options:
        (inner,) = [option for option in options if option is not type(None)]
        return _nullable(_field_schema(inner))
    return _FIELD_SCHEMAS[annotation]()


def _record(record_type: type) -> dict:
    """The schema of a NamedTuple record: its fields in order, those without a default
    required."""
    hints = typing.get_type_hints(record_type)
    fields = record_type._fields
    return _obj(
        {name: _field_schema(hints[name]) for name in fields},
        required=[name for name in fields if name not in record_type._field_defaults],
    )


def _step() -> dict:
    # One compact message per control step: the command and the state it was computed from.
    return _record(StepRecord)


def _relaxation_candidate() -> dict:
    return _obj(
        {
            "region": _string(),
            "label": _string(),
            "centre_xy_m": {**_array(_number()), "minItems": 2, "maxItems": 2},
            "s_d": _nullable(_number()),  # distance score, Eq. 3 (null: method has none)
            "s_c": _nullable(_number()),  # commonsense score, Eq. 4
            "s_s": _nullable(_number()),  # selection score, Eq. 5
            "chosen": _boolean(),
        }
    )


def _relaxation_decision() -> dict:
    return _obj(
        {
            "t_s": _number(),
            "method": _string(),
            "chosen_region": _nullable(_string()),
            "d_robot_m": _nullable(_number()),  # Eq. 2 trigger inputs, when known
            "d_min_m": _nullable(_number()),
            "candidates": _array(_relaxation_candidate()),
        },
        required=["t_s", "method", "chosen_region", "candidates"],
    )


def _task() -> dict:
    return _obj({"t_s": _number(), "formula": _string(), "reason": _string()})


def _plan() -> dict:
    return _obj(
        {
            "t_s": _number(),
            "regions": _array(_string()),
            "cost_m": _nullable(_number()),  # null: no plan exists
            "reason": _string(),
        }
    )


def _outcome() -> dict:
    return {"type": "string", **_enum("rcr_sumo.Outcome", {o.name: o.value for o in Outcome})}


def _episode_result() -> dict:
    distance = _obj({label: _number() for label in WALKABLE_CLASSES})
    return _obj(
        {
            "t_s": _number(),
            "outcome": _outcome(),
            "success": _boolean(),  # the goal was reached
            "reason": _string(),  # the outcome in words, with its details
            "time_s": _number(),
            "path_length_m": _number(),
            "distance_m": distance,  # distance walked per ground label [m]
            "relaxations": _integer(),
            "collisions": _integer(),
            "near_misses": _integer(),
            "min_vehicle_distance_m": _nullable(_number()),  # null: no vehicle ever seen
            # the classes the episode's task forbids: its violations are the metres on them
            "constrained_classes": _array(_string()),
        }
    )


# --- channels ------------------------------------------------------------------------------
@dataclass(frozen=True)
class ChannelSpec:
    """One topic of the log: its name, its schema's name and the schema as JSON text."""

    topic: str
    schema_name: str
    schema_json: str


def _spec(topic: str, name: str, schema: dict) -> ChannelSpec:
    document = {"title": name, **schema}
    return ChannelSpec(topic, name, json.dumps(document, separators=(",", ":")))


POSE = _spec("/agent/pose", "foxglove.PoseInFrame", _pose_in_frame())
TF = _spec("/tf", "foxglove.FrameTransform", _frame_transform())
PATH = _spec("/plan/path", "foxglove.SceneUpdate", _scene_update())
VEHICLES = _spec("/scene/vehicles", "foxglove.SceneUpdate", _scene_update())
RELAXED = _spec("/scene/relaxed", "foxglove.SceneUpdate", _scene_update())
SEMANTIC_MAP = _spec("/map/semantic", "foxglove.Grid", _grid())
LOG = _spec("/log", "foxglove.Log", _log())
STEP = _spec("/agent/step", "rcr_sumo.Step", _step())
RELAXATION = _spec("/relaxation/decision", "rcr_sumo.RelaxationDecision", _relaxation_decision())
TASK = _spec("/task", "rcr_sumo.Task", _task())
PLAN = _spec("/plan/regions", "rcr_sumo.PlanChange", _plan())
RESULT = _spec("/episode/result", "rcr_sumo.EpisodeResult", _episode_result())

CHANNELS: tuple[ChannelSpec, ...] = (
    POSE,
    TF,
    PATH,
    VEHICLES,
    RELAXED,
    SEMANTIC_MAP,
    LOG,
    STEP,
    RELAXATION,
    TASK,
    PLAN,
    RESULT,
)


def schema_of(spec: ChannelSpec) -> dict:
    """A fresh copy of a channel's JSON schema."""
    return json.loads(spec.schema_json)
