"""The semantic map: a 2-D grid of ground labels in SUMO's x/y frame.

Conventions (every stage relies on them):
- ``labels[row, col]``; rows grow with y, columns with x (row 0 is the southern edge);
- cell ``(row, col)`` covers ``[x0 + col*r, x0 + (col+1)*r) x [y0 + row*r, y0 + (row+1)*r)``
  with ``(x0, y0) = origin_xy_m`` and ``r = resolution_m``; its centre is half a cell in;
- a label is a small integer from :class:`Label`; ``Label.UNKNOWN`` is off the map, or (for
  an agent's own map) not yet seen;
- ``segments[row, col]`` (optional, int32) names the map element a cell belongs to: the SUMO
  edge, junction, crossing or walking area, or the polygon, numbered from 0; -1 for none.
  It is what an instance-segmenting sensor would see, and it keeps regions local and stable:
  a town's road area is one connected blob, but a person names its pieces (this stretch of
  street, that junction) separately. ``metadata["segment_ids"]`` lists the source ids.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path

import numpy as np

from rcr_sumo.errors import MapError
from rcr_sumo.files import atomic_write

FORMAT_VERSION = 1


class Label(IntEnum):
    """Ground classes of the semantic map (stored as uint8)."""

    UNKNOWN = 0  # off the map, or unseen
    SIDEWALK = 1  # sidewalk lanes and walking areas
    CROSSWALK = 2  # pedestrian crossings over roads
    ROAD = 3  # lanes pedestrians may not use
    GRASS = 4  # grass, lawns, parks, meadows
    BUILDING = 5  # buildings: never traversable

    @property
    def key(self) -> str:
        """Lower-case name, as used in LTL propositions (``road``, ``crosswalk``...)."""
        return _LABEL_KEYS[self]  # not self.name.lower(): 0.4 us, 200 000 times an episode

    @classmethod
    def from_key(cls, key: str) -> Label:
        try:
            return cls[key.upper()]
        except KeyError:
            known = ", ".join(label.key for label in cls)
            raise MapError(f"unknown label {key!r}; known labels: {known}") from None


_LABEL_KEYS = tuple(label.name.lower() for label in sorted(Label))  # by value, 0, 1, ..

# The ground an agent can walk on, as class keys in the order results and tables list them:
# what an episode measures its walk in, and what a task can forbid (and a relaxation free).
# UNKNOWN is no ground and BUILDING is never entered.
WALKABLE_CLASSES = tuple(
    label.key for label in (Label.ROAD, Label.CROSSWALK, Label.GRASS, Label.SIDEWALK)
)


@dataclass(frozen=True)
class SemanticMap:
    """A label grid with its resolution [m] and origin [m] in SUMO's x/y frame."""

    labels: np.ndarray  # uint8, shape (rows, cols), read-only
    resolution_m: float
    origin_xy_m: tuple[float, float]
    metadata: dict = field(default_factory=dict)  # e.g. {"net": "grid", "source": "..."}
    segments: np.ndarray | None = None  # int32, same shape as labels, -1 = no element

    def __post_init__(self) -> None:
        labels = np.asarray(self.labels)
        if labels.ndim != 2 or labels.size == 0:
            raise MapError(
                f"a semantic map needs a non-empty 2-D label grid, got shape {labels.shape}"
            )
        if not np.isfinite(self.resolution_m) or self.resolution_m <= 0:
            raise MapError(f"resolution_m must be positive, got {self.resolution_m}")
        if labels.max(initial=0) > max(Label):
            raise MapError(f"label grid holds unknown label value {int(labels.max())}")
        labels = np.ascontiguousarray(labels, dtype=np.uint8)
        labels.setflags(write=False)
        object.__setattr__(self, "labels", labels)
        if self.segments is not None:
            segments = np.ascontiguousarray(self.segments, dtype=np.int32)
            if segments.shape != labels.shape:
                raise MapError(
                    f"segment grid shape {segments.shape} differs from label grid {labels.shape}"
                )
            segments.setflags(write=False)
            object.__setattr__(self, "segments", segments)
        x0, y0 = self.origin_xy_m
        object.__setattr__(self, "origin_xy_m", (float(x0), float(y0)))
        object.__setattr__(self, "resolution_m", float(self.resolution_m))

    # --- geometry -------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        return self.labels.shape  # (rows, cols)

    @property
    def size_m(self) -> tuple[float, float]:
        """Width (x) and height (y) of the map in metres."""
        rows, cols = self.shape
        return cols * self.resolution_m, rows * self.resolution_m

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the grid in metres."""
        x0, y0 = self.origin_xy_m
        width, height = self.size_m
        return x0, y0, x0 + width, y0 + height

    def cell_of(self, x_m, y_m):
        """(row, col) integer indices of the cells holding points (scalars or arrays).

        Points off the grid get indices outside ``[0, rows) x [0, cols)``; use
        :meth:`contains_cell` or :meth:`label_at` (which answers UNKNOWN there).
        """
        x0, y0 = self.origin_xy_m
        col = np.floor((np.asarray(x_m, dtype=float) - x0) / self.resolution_m).astype(np.int64)
        row = np.floor((np.asarray(y_m, dtype=float) - y0) / self.resolution_m).astype(np.int64)
        return row, col

    def cell_centre(self, row, col):
        """(x, y) [m] of cell centres (scalars or arrays)."""
        x0, y0 = self.origin_xy_m
        x = x0 + (np.asarray(col, dtype=float) + 0.5) * self.resolution_m
        y = y0 + (np.asarray(row, dtype=float) + 0.5) * self.resolution_m
        return x, y

    def contains_cell(self, row, col):
        rows, cols = self.shape
        row, col = np.asarray(row), np.asarray(col)
        return (row >= 0) & (row < rows) & (col >= 0) & (col < cols)

    def label_at(self, x_m, y_m):
        """Labels at points (scalars or arrays); UNKNOWN off the grid."""
        row, col = self.cell_of(x_m, y_m)
        inside = self.contains_cell(row, col)
        out = np.full(np.shape(row), Label.UNKNOWN, dtype=np.uint8)
        out[inside] = self.labels[row[inside], col[inside]]
        return out if out.ndim else Label(int(out))

    def with_labels(self, labels: np.ndarray, segments: np.ndarray | None = None) -> SemanticMap:
        """The same grid geometry with other labels (e.g. an agent's partial map)."""
        return SemanticMap(
            labels, self.resolution_m, self.origin_xy_m, dict(self.metadata), segments
        )

    def label_areas_m2(self) -> dict[str, float]:
        counts = np.bincount(self.labels.ravel(), minlength=len(Label))
        cell_m2 = self.resolution_m**2
        return {label.key: float(counts[label]) * cell_m2 for label in Label}

    # --- files ------------------------------------------------------------------------
    def save(self, path: str | Path) -> Path:
        """Write the map as a compressed ``.npz`` (labels + JSON metadata), atomically."""
        path = Path(path)
        if path.suffix != ".npz":
            path = (
                path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(".npz")
            )
        header = {
            "format": "rcr-sumo semantic map",
            "format_version": FORMAT_VERSION,
            "resolution_m": self.resolution_m,
            "origin_xy_m": list(self.origin_xy_m),
            "labels": {label.key: int(label) for label in Label},
            "metadata": self.metadata,
        }
        path.parent.mkdir(parents=True, exist_ok=True)
        arrays = {"labels": self.labels, "header": np.array(json.dumps(header))}
        if self.segments is not None:
            arrays["segments"] = self.segments
        with atomic_write(path) as out:  # the workers of a batch cache one map at once
            np.savez_compressed(out, **arrays)
        return path

    @classmethod
    def load(cls, path: str | Path) -> SemanticMap:
        path = Path(path)
        if not path.is_file():
            raise MapError(f"semantic map {path} does not exist")
        try:
            with np.load(path, allow_pickle=False) as data:
                labels = data["labels"]
                header = json.loads(str(data["header"]))
                segments = data["segments"] if "segments" in data.files else None
        except (OSError, ValueError, KeyError, json.JSONDecodeError) as error:
            raise MapError(f"{path} is not an rcr-sumo semantic map ({error})") from None
        if header.get("format") != "rcr-sumo semantic map":
            raise MapError(f"{path} is not an rcr-sumo semantic map")
        if header.get("format_version") != FORMAT_VERSION:
            raise MapError(
                f"{path} has semantic map format {header.get('format_version')}, "
                f"this rcr-sumo reads {FORMAT_VERSION}; rasterise the net again"
            )
        expected = {label.key: int(label) for label in Label}
        if header.get("labels") != expected:
            raise MapError(f"{path} uses another label numbering; rasterise the net again")
        return cls(
            labels,
            header["resolution_m"],
            tuple(header["origin_xy_m"]),
            header["metadata"],
            segments,
        )
