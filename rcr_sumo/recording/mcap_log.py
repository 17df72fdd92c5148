"""The episode recorder: one MCAP file per episode, JSON messages in simulation time.

Crash safety (the choice, and why): the recorder writes ``NAME.mcap.partial`` and renames
it to ``NAME.mcap`` when it is closed, so a file under the final name always has its
summary and footer. Closing is not enough to be *complete*: a log is complete only when it
also holds the episode-result message. So a run that raised (the recorder is a context
manager: it logs the exception, closes and renames) yields a closed log without a result,
and a hard crash (a segfault, a kill) leaves a truncated ``.partial``; the reader reads
both as far as they go and marks them incomplete.

What a crash can lose: messages are grouped in compressed chunks (``chunk_size_bytes``,
default 256 KiB, about ten simulated seconds of the typical mix), and a chunk reaches the
file only when it is full; the file is flushed every ``flush_interval_s`` of simulation
time. The metadata (scenario, episode, versions) is written and flushed before any message,
so even an early crash leaves a log that names its episode.

Timestamps: MCAP ``log_time`` = ``publish_time`` = simulation time in ns; Foxglove
``timestamp`` fields are the same time as ``{sec, nsec}``.

Cost: the per-step calls (:meth:`EpisodeRecorder.pose`, :meth:`~EpisodeRecorder.step`,
:meth:`~EpisodeRecorder.vehicles`) build a small dict and JSON-encode it with one
pre-built encoder; compression happens once per chunk.
"""

from __future__ import annotations

import base64
import json
import math
import os
import traceback
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from mcap.writer import CompressionType, Writer

from rcr_sumo import __version__
from rcr_sumo.errors import RecordingError
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.recording import schemas as S
from rcr_sumo.recording.crash_note import remove_crash_note

PARTIAL_SUFFIX = ".partial"
DISTANCE_LABELS = ("road", "crosswalk", "grass", "sidewalk")
EPISODE_KEYS = ("episode_id", "map", "method", "seed")
RESULT_KEYS = (
    "success",
    "reason",
    "time_s",
    "path_length_m",
    "distance_m",
    "relaxations",
    "collisions",
    "near_misses",
    "min_vehicle_distance_m",
)
CANDIDATE_KEYS = ("region", "label", "centre_xy_m", "s_d", "s_c", "s_s", "chosen")

# RGBA per Label value for the grid's colour fields (Foxglove's "RGBA fields" colour mode).
_LABEL_RGBA = np.array(
    [
        (0, 0, 0, 0),  # UNKNOWN: transparent
        (200, 200, 200, 255),  # SIDEWALK
        (250, 250, 120, 255),  # CROSSWALK
        (70, 70, 80, 255),  # ROAD
        (90, 170, 80, 255),  # GRASS
        (150, 90, 60, 255),  # BUILDING
    ],
    dtype=np.uint8,
)
_LABEL_COLOURS = {  # foxglove.Color (0..1) for relaxed regions, by label key
    "road": (0.9, 0.2, 0.2, 0.45),
    "crosswalk": (1.0, 0.85, 0.1, 0.45),
    "grass": (0.2, 0.8, 0.3, 0.45),
}
_OTHER_COLOUR = (0.6, 0.3, 0.9, 0.45)
_VEHICLE_COLOUR = {"r": 0.85, "g": 0.1, "b": 0.1, "a": 0.9}
_PATH_COLOUR = {"r": 0.1, "g": 0.5, "b": 1.0, "a": 1.0}
_VEHICLE_HEIGHT_M = 1.5
RGBA_MAX_CELLS = 1_000_000  # bigger grids get the label byte only (see grid_message)
_RELAXED_THICKNESS_M = 0.05


# --- small pure helpers ---------------------------------------------------------------------
def time_ns(t_s: float) -> int:
    """Simulation time [s] as integer nanoseconds; negative or non-finite is a bug upstream."""
    if not math.isfinite(t_s) or t_s < 0:
        raise RecordingError(f"simulation time must be finite and >= 0, got {t_s!r}")
    return round(t_s * 1e9)


def stamp(ns: int) -> dict:
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def yaw_quaternion(yaw_rad: float) -> dict:
    half = 0.5 * yaw_rad
    return {"x": 0.0, "y": 0.0, "z": math.sin(half), "w": math.cos(half)}


def _pose(
    x_m: float, y_m: float, z_m: float = 0.0, yaw_rad: float = 0.0, digits: int | None = None
) -> dict:
    orientation = yaw_quaternion(yaw_rad)
    if digits is not None:
        orientation = {k: round(v, digits) for k, v in orientation.items()}
    return {"position": {"x": x_m, "y": y_m, "z": z_m}, "orientation": orientation}


def label_key(label: Any) -> str:
    """A label as its lower-case key: accepts :class:`Label`, its int value or a key string."""
    if isinstance(label, Label):
        return label.key
    if isinstance(label, (int, np.integer)):
        return Label(int(label)).key
    return str(label)


def _json_default(value: Any) -> Any:
    # numpy scalars and arrays reach the recorder from the planners; JSON has no such type.
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (tuple, set, frozenset)):
        return list(value)
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot record a {type(value).__name__} as JSON")


def _entity(ns: int, entity_id: str, **primitives: list) -> dict:
    """A foxglove.SceneEntity; every primitive list Foxglove's schema requires is present."""
    entity = {
        "timestamp": stamp(ns),
        "frame_id": S.WORLD_FRAME,
        "id": entity_id,
        "lifetime": {"sec": 0, "nsec": 0},
        "frame_locked": False,
        "metadata": [],
        "arrows": [],
        "cubes": [],
        "spheres": [],
        "cylinders": [],
        "lines": [],
        "triangles": [],
        "texts": [],
        "models": [],
    }
    entity.update(primitives)
    return entity


def _replace_all(ns: int, entities: list[dict]) -> dict:
    """A foxglove.SceneUpdate that first deletes everything on the topic, then draws."""
    return {
        "deletions": [{"timestamp": stamp(ns), "type": S.DELETE_ALL, "id": ""}],
        "entities": entities,
    }


def _field(obj: Any, name: str, default: Any = None) -> Any:
    if isinstance(obj, dict):  # not Mapping: an ABC check per field is a cost per vehicle
        return obj.get(name, default)
    return getattr(obj, name, default)


def _vehicle_cube(vehicle: Any) -> tuple[str, dict]:
    """(id, foxglove.CubePrimitive) of a vehicle given as a mapping or an object.

    Field names are :class:`rcr_sumo.sim.interface.MovingObstacle`'s (``obstacle_id``, ``x_m``,
    ``y_m``, ``heading_rad``, ``length_m``, ``width_m``, ``radius_m``); ``id`` and ``yaw_rad``
    are accepted too.
    """
    vehicle_id = _field(vehicle, "obstacle_id") or _field(vehicle, "id", "?")
    yaw = _field(vehicle, "heading_rad", None)
    yaw = _field(vehicle, "yaw_rad", 0.0) if yaw is None else yaw
    length = float(_field(vehicle, "length_m", 0.0) or 0.0)
    width = float(_field(vehicle, "width_m", 0.0) or 0.0)
    if length <= 0 or width <= 0:  # a circle: its bounding square
        length = width = 2.0 * float(_field(vehicle, "radius_m", 0.0) or 0.5)
    # Millimetres and micro-radians are plenty for a picture, and short numbers compress:
    # vehicles are most of a log's bytes.
    pose = _pose(
        round(float(_field(vehicle, "x_m")), 3),
        round(float(_field(vehicle, "y_m")), 3),
        0.5 * _VEHICLE_HEIGHT_M,
        float(yaw),
        digits=6,
    )
    cube = {
        "pose": pose,
        "size": {"x": length, "y": width, "z": _VEHICLE_HEIGHT_M},
        "color": _VEHICLE_COLOUR,
    }
    return str(vehicle_id), cube


def _colour(label: str) -> dict:
    r, g, b, a = _LABEL_COLOURS.get(label, _OTHER_COLOUR)
    return {"r": r, "g": g, "b": b, "a": a}


def cell_runs(cells_xy_m: Any, cell_size_m: float) -> list[tuple[float, float, float]]:
    """Merge cell centres into horizontal runs: (x_centre, y_centre, length) per run.

    One flat cube per run instead of per cell keeps a relaxed road region (thousands of
    cells) to a few dozen primitives.
    """
    cells = np.asarray(cells_xy_m, dtype=float).reshape(-1, 2)
    if cells.size == 0:
        return []
    # Index cells relative to one of them: the grid's origin need not be a multiple of the
    # cell size, and centres sit at half cells, where rounding from zero would be unstable.
    anchor = cells[0]
    col = np.round((cells[:, 0] - anchor[0]) / cell_size_m).astype(np.int64)
    row = np.round((cells[:, 1] - anchor[1]) / cell_size_m).astype(np.int64)
    order = np.lexsort((col, row))
    col, row = col[order], row[order]
    keep = np.concatenate(([True], (np.diff(row) != 0) | (np.diff(col) != 0)))  # duplicates
    col, row = col[keep], row[keep]
    breaks = (np.diff(row) != 0) | (np.diff(col) != 1)
    starts = np.concatenate(([0], np.nonzero(breaks)[0] + 1))
    ends = np.concatenate((starts[1:], [len(col)]))
    runs = []
    for start, end in zip(starts, ends, strict=True):
        first, last = col[start], col[end - 1]
        x_centre = anchor[0] + 0.5 * (first + last) * cell_size_m
        y_centre = anchor[1] + row[start] * cell_size_m
        runs.append((float(x_centre), float(y_centre), float((last - first + 1) * cell_size_m)))
    return runs


def _region_entity(ns: int, region: Mapping) -> dict:
    """A relaxed region as a scene entity: flat cubes over its cells and/or its outline."""
    name = str(region.get("region", "?"))
    label = label_key(region.get("label", ""))
    colour = _colour(label)
    cubes, lines, texts = [], [], []
    centre = None
    cells = region.get("cells_xy_m")
    if cells is not None and len(cells):
        size_m = float(region.get("cell_size_m", 0.5))
        for x_m, y_m, length_m in cell_runs(cells, size_m):
            cubes.append(
                {
                    "pose": _pose(x_m, y_m, 0.5 * _RELAXED_THICKNESS_M),
                    "size": {"x": length_m, "y": size_m, "z": _RELAXED_THICKNESS_M},
                    "color": colour,
                }
            )
        centre = np.asarray(cells, dtype=float).reshape(-1, 2).mean(axis=0)
    polygon = region.get("polygon_xy_m")
    if polygon is not None and len(polygon):
        points = np.asarray(polygon, dtype=float).reshape(-1, 2)
        lines.append(
            {
                "type": S.LINE_LOOP,
                "pose": _pose(0.0, 0.0),
                "thickness": 0.3,
                "scale_invariant": False,
                "points": [{"x": x, "y": y, "z": 0.1} for x, y in points.tolist()],
                "color": {**colour, "a": 1.0},
                "colors": [],
                "indices": [],
            }
        )
        centre = points.mean(axis=0) if centre is None else centre
    if centre is not None:
        texts.append(
            {
                "pose": _pose(float(centre[0]), float(centre[1]), 1.0),
                "billboard": True,
                "font_size": 14.0,
                "scale_invariant": True,
                "color": {"r": 1.0, "g": 1.0, "b": 1.0, "a": 1.0},
                "text": f"{name} ({label})",
            }
        )
    return _entity(
        ns,
        f"relaxed/{name}",
        cubes=cubes,
        lines=lines,
        texts=texts,
        metadata=[{"key": "label", "value": label}],
    )


def _known_window(labels: np.ndarray) -> tuple[slice, slice]:
    """Rows and columns spanning the cells that are not UNKNOWN (all, if none is known)."""
    known = labels != Label.UNKNOWN
    rows, cols = np.flatnonzero(known.any(axis=1)), np.flatnonzero(known.any(axis=0))
    if rows.size == 0:
        return slice(0, labels.shape[0]), slice(0, labels.shape[1])
    return slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1)


def grid_message(ns: int, semantic_map: SemanticMap, *, crop: bool = True) -> dict:
    """The semantic map as a foxglove.Grid: a ``label`` byte per cell, plus ``red``,
    ``green``, ``blue``, ``alpha`` bytes (Foxglove's "RGBA fields" colour mode) if the grid
    has at most RGBA_MAX_CELLS cells.

    Grid data runs row by row from the bottom-left corner along +x, rows along +y: exactly
    SemanticMap's ``labels[row, col]`` with row 0 in the south, so no flipping. ``crop``
    keeps only the window of known cells (an agent's partial map is mostly UNKNOWN).
    Why the cap: a town map is millions of cells, and five bytes each as base64 JSON cost
    about a second per message; one byte each costs a few hundredths.
    """
    labels = semantic_map.labels
    rows_window, cols_window = _known_window(labels) if crop else (slice(None), slice(None))
    labels = labels[rows_window, cols_window]
    rows, cols = labels.shape
    names = (
        ("label", "red", "green", "blue", "alpha") if labels.size <= RGBA_MAX_CELLS else ("label",)
    )
    if len(names) == 1:
        data = labels.tobytes()
    else:
        cells = np.empty((rows, cols, 5), dtype=np.uint8)
        cells[..., 0] = labels
        cells[..., 1:] = _LABEL_RGBA[np.minimum(labels, len(_LABEL_RGBA) - 1)]
        data = cells.tobytes()
    r = semantic_map.resolution_m
    x0 = semantic_map.origin_xy_m[0] + (cols_window.start or 0) * r
    y0 = semantic_map.origin_xy_m[1] + (rows_window.start or 0) * r
    fields = [{"name": name, "offset": i, "type": S.NUMERIC_UINT8} for i, name in enumerate(names)]
    return {
        "timestamp": stamp(ns),
        "frame_id": S.WORLD_FRAME,
        "pose": _pose(float(x0), float(y0)),
        "column_count": cols,
        "cell_size": {"x": r, "y": r},
        "row_stride": cols * len(names),
        "cell_stride": len(names),
        "fields": fields,
        "data": base64.b64encode(data).decode("ascii"),
    }


def _metadata_strings(values: Mapping) -> dict[str, str]:
    """MCAP metadata is string -> string; non-strings go in as JSON text."""
    out = {}
    for key, value in values.items():
        text = value if isinstance(value, str) else json.dumps(value, default=_json_default)
        out[str(key)] = text
    return out


def scenario_format(scenario: Mapping) -> str:
    """The scenario file's format version: ``[scenario] format`` in rcr-sumo's TOML layout
    (a top-level ``format`` or ``schema_version`` is accepted); "" if it has none."""
    head = scenario.get("scenario")
    if isinstance(head, Mapping) and "format" in head:
        return str(head["format"])
    return str(scenario.get("format", scenario.get("schema_version", "")))


def _require(values: Mapping, keys: Iterable[str], what: str) -> None:
    missing = [key for key in keys if key not in values]
    if missing:
        raise RecordingError(f"{what} lacks {', '.join(missing)}")


# --- the recorder ---------------------------------------------------------------------------
class EpisodeRecorder:
    """Writes one episode to ``path`` (``.mcap`` is appended if missing). See module doc.

    ``scenario`` is the scenario's content (e.g. the parsed TOML); its format version
    (:func:`scenario_format`) is copied to the episode metadata. ``episode`` must hold
    ``episode_id``, ``map``, ``method`` and ``seed``; further keys are kept.
    """

    def __init__(
        self,
        path: str | Path,
        scenario: Mapping,
        episode: Mapping,
        *,
        chunk_size_bytes: int = 256 * 1024,
        compression: str = "zstd",
        flush_interval_s: float = 5.0,
        map_min_interval_s: float = 5.0,
        frame_transforms: bool = True,
    ) -> None:
        _require(episode, EPISODE_KEYS, "the episode description")
        path = Path(path)
        self.path = path if path.suffix == ".mcap" else path.with_name(path.name + ".mcap")
        self.partial_path = self.path.with_name(self.path.name + PARTIAL_SUFFIX)
        self._encode = json.JSONEncoder(
            separators=(",", ":"), default=_json_default, allow_nan=False
        ).encode
        self._flush_interval_s = flush_interval_s
        self._map_min_interval_s = map_min_interval_s
        self._frame_transforms = frame_transforms
        self._last_flush_s = 0.0
        self._last_map_s: float | None = None
        self._last_map_labels: np.ndarray | None = None
        self._pending_map: tuple[float, SemanticMap] | None = None
        self._has_result = False
        self._closed = False
        self._last_ns = 0
        metadata = self._metadata(scenario, episode)
        compression_type = _compression(compression)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            remove_crash_note(self.path)  # an earlier attempt's: this log replaces its log
            self._stream = open(self.partial_path, "wb")  # noqa: SIM115 - closed in close()
        except OSError as error:
            raise RecordingError(f"cannot write log {self.partial_path}: {error}") from None
        self._writer = Writer(
            self._stream, chunk_size=chunk_size_bytes, compression=compression_type
        )
        self._writer.start(profile="", library=f"rcr-sumo {__version__}")
        for name, values in metadata.items():
            self._writer.add_metadata(name, values)
        self._channels = {spec.topic: self._register(spec) for spec in S.CHANNELS}
        self._stream.flush()  # the episode's identity is on disk before the first message

    # --- setup ----------------------------------------------------------------------------
    @staticmethod
    def _metadata(scenario: Mapping, episode: Mapping) -> dict[str, dict[str, str]]:
        """The metadata records; built before the file is opened, so bad input leaves none."""
        episode_meta = {
            **_metadata_strings(episode),
            "rcr_sumo_version": __version__,
            "log_format_version": str(S.LOG_FORMAT_VERSION),
            "scenario_schema_version": str(scenario_format(scenario)),
        }
        try:
            scenario_json = json.dumps(dict(scenario), default=_json_default, sort_keys=True)
        except (TypeError, ValueError) as error:
            raise RecordingError(f"the scenario cannot be stored as JSON: {error}") from None
        return {S.META_EPISODE: episode_meta, S.META_SCENARIO: {"json": scenario_json}}

    def _register(self, spec: S.ChannelSpec) -> int:
        schema_id = self._writer.register_schema(
            spec.schema_name, S.SCHEMA_ENCODING, spec.schema_json.encode()
        )
        return self._writer.register_channel(spec.topic, S.MESSAGE_ENCODING, schema_id)

    # --- writing --------------------------------------------------------------------------
    def _write(self, spec: S.ChannelSpec, ns: int, message: dict) -> None:
        if self._closed:
            raise RecordingError(f"log {self.path} is closed; cannot write {spec.topic}")
        try:
            data = self._encode(message).encode()
        except (TypeError, ValueError) as error:
            raise RecordingError(f"cannot record {spec.topic} message: {error}") from None
        self._writer.add_message(
            self._channels[spec.topic], log_time=ns, data=data, publish_time=ns
        )
        self._last_ns = ns

    def pose(self, t_s: float, x_m: float, y_m: float, yaw_rad: float) -> None:
        """The agent's pose (foxglove.PoseInFrame) and, if enabled, the world->agent frame."""
        ns = time_ns(t_s)
        self._write(
            S.POSE,
            ns,
            {
                "timestamp": stamp(ns),
                "frame_id": S.WORLD_FRAME,
                "pose": _pose(x_m, y_m, 0.0, yaw_rad),
            },
        )
        if self._frame_transforms:
            self._write(
                S.TF,
                ns,
                {
                    "timestamp": stamp(ns),
                    "parent_frame_id": S.WORLD_FRAME,
                    "child_frame_id": S.AGENT_FRAME,
                    "translation": {"x": x_m, "y": y_m, "z": 0.0},
                    "rotation": yaw_quaternion(yaw_rad),
                },
            )

    def step(
        self,
        t_s: float,
        *,
        step_index: int,
        x_m: float,
        y_m: float,
        yaw_rad: float,
        speed_mps: float,
        v_mps: float,
        omega_radps: float,
        label: Any,
        nearest_vehicle_m: float | None = None,
        waiting: str = "",
    ) -> None:
        """One control step: the state it started from and the command it chose, and why
        it holds at the kerb (``waiting``, "" when it does not)."""
        ns = time_ns(t_s)
        self._write(
            S.STEP,
            ns,
            {
                "step": step_index,
                "t_s": t_s,
                "x_m": x_m,
                "y_m": y_m,
                "yaw_rad": yaw_rad,
                "speed_mps": speed_mps,
                "v_mps": v_mps,
                "omega_radps": omega_radps,
                "label": label_key(label),
                "nearest_vehicle_m": None
                if nearest_vehicle_m is None
                else float(nearest_vehicle_m),
                "waiting": str(waiting),
            },
        )
        if t_s - self._last_flush_s >= self._flush_interval_s:
            self._stream.flush()  # completed chunks reach the OS: a crash loses at most one
            self._last_flush_s = t_s

    def plan(
        self, t_s: float, regions: Sequence[str], cost_m: float | None, path_xy_m: Any, reason: str
    ) -> None:
        """A plan change: the region sequence (rcr_sumo.PlanChange) and the path as a line."""
        ns = time_ns(t_s)
        cost = None if cost_m is None or not math.isfinite(cost_m) else float(cost_m)
        self._write(
            S.PLAN,
            ns,
            {"t_s": t_s, "regions": [str(r) for r in regions], "cost_m": cost, "reason": reason},
        )
        points = np.asarray(path_xy_m if path_xy_m is not None else [], dtype=float)
        entities = []
        if points.size:
            line = {
                "type": S.LINE_STRIP,
                "pose": _pose(0.0, 0.0),
                "thickness": 0.25,
                "scale_invariant": False,
                "points": [
                    {"x": x, "y": y, "z": 0.15} for x, y in points.reshape(-1, 2).round(3).tolist()
                ],
                "color": _PATH_COLOUR,
                "colors": [],
                "indices": [],
            }
            entities.append(_entity(ns, "plan", lines=[line]))
        self._write(S.PATH, ns, _replace_all(ns, entities))

    def task(self, t_s: float, formula_text: str, reason: str) -> None:
        """The LTL task now in force (rcr_sumo.Task), and why it changed."""
        ns = time_ns(t_s)
        self._write(S.TASK, ns, {"t_s": t_s, "formula": formula_text, "reason": reason})

    def relaxation(self, t_s: float, decision: Mapping) -> None:
        """A relaxation decision (rcr_sumo.RelaxationDecision) with every candidate's scores.

        ``decision``: ``method``, ``chosen_region`` (None if nothing was relaxed) and
        ``candidates``, each with ``region``, ``label``, ``centre_xy_m``, ``s_d``, ``s_c``,
        ``s_s`` (None where the method has no such score) and ``chosen``; optionally the
        trigger's ``d_robot_m`` and ``d_min_m``.
        """
        ns = time_ns(t_s)
        _require(decision, ("method", "chosen_region", "candidates"), "a relaxation decision")
        candidates = []
        for candidate in decision["candidates"]:
            _require(candidate, CANDIDATE_KEYS, "a relaxation candidate")
            candidates.append(
                {
                    "region": str(candidate["region"]),
                    "label": label_key(candidate["label"]),
                    "centre_xy_m": [float(v) for v in candidate["centre_xy_m"]],
                    "s_d": _optional_float(candidate["s_d"]),
                    "s_c": _optional_float(candidate["s_c"]),
                    "s_s": _optional_float(candidate["s_s"]),
                    "chosen": bool(candidate["chosen"]),
                }
            )
        chosen = decision["chosen_region"]
        message = {
            "t_s": t_s,
            "method": str(decision["method"]),
            "chosen_region": None if chosen is None else str(chosen),
            "d_robot_m": _optional_float(decision.get("d_robot_m")),
            "d_min_m": _optional_float(decision.get("d_min_m")),
            "candidates": candidates,
        }
        self._write(S.RELAXATION, ns, message)
        self.log(
            t_s,
            "info",
            f"relaxation ({message['method']}): chose {chosen} among {len(candidates)} candidates",
        )

    def vehicles(self, t_s: float, vehicles: Iterable[Any]) -> None:
        """The vehicles now around (one cube each); replaces the previous set."""
        ns = time_ns(t_s)
        entities = []
        for vehicle in vehicles:
            vehicle_id, cube = _vehicle_cube(vehicle)
            entities.append(_entity(ns, f"vehicle/{vehicle_id}", cubes=[cube]))
        self._write(S.VEHICLES, ns, _replace_all(ns, entities))

    def relaxed_regions(self, t_s: float, regions: Iterable[Mapping]) -> None:
        """All regions relaxed so far; each a mapping with ``region``, ``label`` and
        ``cells_xy_m`` (cell centres, with ``cell_size_m``) and/or ``polygon_xy_m``."""
        ns = time_ns(t_s)
        self._write(S.RELAXED, ns, _replace_all(ns, [_region_entity(ns, r) for r in regions]))

    def semantic_map(self, t_s: float, semantic_map: SemanticMap, *, force: bool = False) -> bool:
        """The (agent's) semantic map as a foxglove.Grid; True if written now.

        An unchanged map is skipped; a changed one is written at most every
        ``map_min_interval_s`` (the newest held back is written on close), because a big
        map is megabytes of JSON.
        """
        last = self._last_map_labels
        if (
            last is not None
            and last.shape == semantic_map.labels.shape
            and np.array_equal(last, semantic_map.labels)
        ):
            return False
        due = self._last_map_s is None or t_s - self._last_map_s >= self._map_min_interval_s
        if not (due or force):
            self._pending_map = (t_s, semantic_map)
            return False
        self._write_map(t_s, semantic_map)
        return True

    def _write_map(self, t_s: float, semantic_map: SemanticMap) -> None:
        ns = time_ns(t_s)
        self._write(S.SEMANTIC_MAP, ns, grid_message(ns, semantic_map))
        self._last_map_s = t_s
        self._last_map_labels = semantic_map.labels
        self._pending_map = None

    def log(
        self,
        t_s: float,
        level: str | int,
        message: str,
        *,
        name: str = "rcr_sumo",
        file: str = "",
        line: int = 0,
    ) -> None:
        """A log line (foxglove.Log); ``level`` is a name (``"info"``) or Foxglove's number."""
        ns = time_ns(t_s)
        if isinstance(level, str):
            if level.lower() not in S.LOG_LEVELS:
                known = ", ".join(S.LOG_LEVELS)
                raise RecordingError(f"unknown log level {level!r}; known: {known}")
            level = S.LOG_LEVELS[level.lower()]
        self._write(
            S.LOG,
            ns,
            {
                "timestamp": stamp(ns),
                "level": int(level),
                "message": message,
                "name": name,
                "file": file,
                "line": line,
            },
        )

    def result(self, t_s: float, result: Mapping) -> None:
        """The episode result (rcr_sumo.EpisodeResult): what makes the log complete.

        Required keys: ``success``, ``reason``, ``time_s``, ``path_length_m``, ``distance_m``
        (a mapping with ``road``, ``crosswalk``, ``grass``, ``sidewalk`` in m), ``relaxations``,
        ``collisions``, ``near_misses``, ``min_vehicle_distance_m`` (None if no vehicle was
        seen). Further keys are kept and show up as columns when the logs are loaded.
        """
        if self._has_result:
            raise RecordingError(f"log {self.path} already has an episode result")
        ns = time_ns(t_s)
        _require(result, RESULT_KEYS, "the episode result")
        _require(result["distance_m"], DISTANCE_LABELS, "the episode result's distance_m")
        message = {
            **result,
            "t_s": t_s,
            "min_vehicle_distance_m": _optional_float(result["min_vehicle_distance_m"]),
        }
        self._write(S.RESULT, ns, message)
        self._has_result = True

    # --- closing --------------------------------------------------------------------------
    @property
    def has_result(self) -> bool:
        return self._has_result

    def close(self) -> Path:
        """Write any held-back map, the summary and footer; rename to the final name."""
        if self._closed:
            return self.path
        if self._pending_map is not None:
            self._write_map(*self._pending_map)
        self._closed = True
        self._writer.finish()
        self._stream.close()
        os.replace(self.partial_path, self.path)
        return self.path

    def __enter__(self) -> EpisodeRecorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc is not None and not self._closed:
            # The episode died: say why in the log itself, then close it (without a result,
            # so the reader marks it incomplete).
            where = traceback.extract_tb(tb)[-1] if tb is not None else None
            self.log(
                self._last_ns / 1e9,
                "fatal",
                f"episode aborted: {exc_type.__name__}: {exc}",
                file=where.filename if where else "",
                line=(where.lineno or 0) if where else 0,
            )
        self.close()


def _optional_float(value: Any) -> float | None:
    if value is None:
        return None
    value = float(value)
    return value if math.isfinite(value) else None


def _compression(name: str) -> CompressionType:
    try:
        return {
            "zstd": CompressionType.ZSTD,
            "lz4": CompressionType.LZ4,
            "none": CompressionType.NONE,
        }[name]
    except KeyError:
        raise RecordingError(f"unknown compression {name!r}; use zstd, lz4 or none") from None
