"""Foxglove messages of an episode log, built from the project's own values.

Every function here is pure: it returns the JSON-ready dict of one message (or one part of
one) in Foxglove's schema of that name (see :mod:`rcr_sumo.recording.schemas`), so that
Foxglove shows the log without configuration. Timestamps: ``{sec, nsec}`` of simulation
time, the same time as the message's MCAP ``log_time``.
"""

from __future__ import annotations

import base64
import math
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from rcr_sumo.errors import RecordingError
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.recording import schemas as S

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


# --- whole messages -------------------------------------------------------------------------
def pose_in_frame(ns: int, x_m: float, y_m: float, yaw_rad: float) -> dict:
    """foxglove.PoseInFrame: the agent's pose in the world frame."""
    return {
        "timestamp": stamp(ns),
        "frame_id": S.WORLD_FRAME,
        "pose": _pose(x_m, y_m, 0.0, yaw_rad),
    }


def frame_transform(ns: int, x_m: float, y_m: float, yaw_rad: float) -> dict:
    """foxglove.FrameTransform: world -> agent."""
    return {
        "timestamp": stamp(ns),
        "parent_frame_id": S.WORLD_FRAME,
        "child_frame_id": S.AGENT_FRAME,
        "translation": {"x": x_m, "y": y_m, "z": 0.0},
        "rotation": yaw_quaternion(yaw_rad),
    }


def path_scene(ns: int, path_xy_m: Any) -> dict:
    """foxglove.SceneUpdate: the planned path as one line (none: the old one is deleted)."""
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
    return _replace_all(ns, entities)


def vehicles_scene(ns: int, vehicles: Iterable[Any]) -> dict:
    """foxglove.SceneUpdate: one cube per vehicle, replacing the previous set."""
    entities = []
    for vehicle in vehicles:
        vehicle_id, cube = _vehicle_cube(vehicle)
        entities.append(_entity(ns, f"vehicle/{vehicle_id}", cubes=[cube]))
    return _replace_all(ns, entities)


def relaxed_scene(ns: int, regions: Iterable[Mapping]) -> dict:
    """foxglove.SceneUpdate: every region relaxed so far."""
    return _replace_all(ns, [_region_entity(ns, region) for region in regions])


def log_line(ns: int, level: str | int, message: str, name: str, file: str, line: int) -> dict:
    """foxglove.Log; ``level`` is a name (``"info"``) or Foxglove's number."""
    if isinstance(level, str):
        if level.lower() not in S.LOG_LEVELS:
            known = ", ".join(S.LOG_LEVELS)
            raise RecordingError(f"unknown log level {level!r}; known: {known}")
        level = S.LOG_LEVELS[level.lower()]
    return {
        "timestamp": stamp(ns),
        "level": int(level),
        "message": message,
        "name": name,
        "file": file,
        "line": line,
    }
