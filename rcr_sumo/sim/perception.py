"""The semantic "LiDAR": what the agent has seen of the ground, accumulated into its map.

The sensor reveals the true labels (and segments) of the cells within ``range_m`` of the
agent; with ``line_of_sight`` buildings hide what lies behind them (rays are cast to the
disc's edge cells and stop at the first building cell, which is itself seen). ``full`` mode
reveals the whole map at once. A ``prior`` map known in advance (the paper's "combined map
from the semantic and metric maps", read as a metric map any robot could carry) is revealed
at the first observation: ``"buildings"`` the building footprints, ``"metric"`` every cell
where there is no walkable ground (buildings and the rest), so that only the walkable
ground's class (sidewalk, road, crosswalk, grass) is left to be sensed.

The agent's map keeps a ``known`` mask beside the labels: an UNKNOWN label in a known cell
means "seen, nothing walkable there", one in an unknown cell means "not seen yet" (planned
through optimistically).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rcr_sumo.errors import require_one_of, require_positive
from rcr_sumo.maps.semantic_map import WALKABLE_CLASSES, Label, SemanticMap
from rcr_sumo.sim.interface import Pose


@dataclass(frozen=True)
class SensorConfig:
    range_m: float = 20.0  # ground this close to the agent is seen
    full: bool = False  # reveal the whole map at the first observation
    line_of_sight: bool = False  # buildings hide what is behind them
    # known from the start: "none"; "buildings" (their footprints); "metric" (every cell
    # without walkable ground): the class of the walkable ground is still sensed
    prior: str = "none"

    def __post_init__(self) -> None:
        require_positive(self, "range_m")  # even when full: a scenario may turn full off
        require_one_of(self, "prior", PRIORS)


PRIORS = ("none", "buildings", "metric")


def prior_mask(ground_map: SemanticMap, prior: str) -> np.ndarray:
    """The cells a ``prior`` map tells before anything is sensed (see the module's doc)."""
    labels = ground_map.labels
    if prior == "buildings":
        return labels == Label.BUILDING
    if prior == "metric":
        return ~np.isin(labels, [Label[name.upper()] for name in WALKABLE_CLASSES])
    return np.zeros(labels.shape, bool)


class AgentMap:
    """The agent's growing semantic map: the true map's geometry, labels where seen."""

    def __init__(self, ground_map: SemanticMap):
        self._ground = ground_map
        self._labels = np.zeros(ground_map.shape, np.uint8)  # Label.UNKNOWN
        has_segments = ground_map.segments is not None
        self._segments = np.full(ground_map.shape, -1, np.int32) if has_segments else None
        self.known = np.zeros(ground_map.shape, bool)
        self.version = 0  # increases whenever a new cell is seen
        self._snapshot: SemanticMap | None = None

    def reveal(self, mask: np.ndarray, window: tuple[slice, slice]) -> np.ndarray:
        """Mark ``mask`` (within ``window``) as seen; returns the newly seen cells (same frame)."""
        new = mask & ~self.known[window]
        if new.any():
            self._labels[window][new] = self._ground.labels[window][new]
            if self._segments is not None:
                self._segments[window][new] = self._ground.segments[window][new]
            self.known[window] |= new
            self.version += 1
            self._snapshot = None
        return new

    def label_at(self, x_m, y_m) -> np.ndarray:
        """Labels seen so far at points (arrays), UNKNOWN off the grid or unseen.

        Reads the live grid, not a snapshot: cheap enough for every control step.
        """
        row, col = self._ground.cell_of(x_m, y_m)
        inside = self._ground.contains_cell(row, col)
        out = np.full(np.shape(row), Label.UNKNOWN, np.uint8)
        out[inside] = self._labels[row[inside], col[inside]]
        return out

    def labels_of_cells(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Labels seen so far in grid cells (live, like :meth:`label_at`)."""
        return self._labels[rows, cols]

    @property
    def semantic_map(self) -> SemanticMap:
        """The map as seen so far (cached until something new is seen)."""
        if self._snapshot is None:
            segments = None if self._segments is None else self._segments.copy()
            self._snapshot = self._ground.with_labels(self._labels.copy(), segments)
        return self._snapshot


@dataclass(frozen=True)
class Observation:
    window: tuple[slice, slice]  # map rows/cols the sensor covered
    newly_seen: np.ndarray  # bool, window shape


class SemanticLidar:
    """Reveals the ground around the agent into an :class:`AgentMap`."""

    def __init__(self, ground_map: SemanticMap, config: SensorConfig = SensorConfig()):
        self.ground_map = ground_map
        self.config = config
        self.agent_map = AgentMap(ground_map)
        self._prior_due = config.prior != "none"  # revealed with the first observation

    def observe(self, pose: Pose) -> Observation:
        whole = (slice(0, self.ground_map.shape[0]), slice(0, self.ground_map.shape[1]))
        if self.config.full:
            everything = np.ones(self.ground_map.shape, bool)
            return Observation(whole, self.agent_map.reveal(everything, whole))
        if self._prior_due:
            self._prior_due = False
            # the first observation covers the whole map: what the prior tells and the disc
            mask = prior_mask(self.ground_map, self.config.prior)
            window, disc = self._visible_disc(pose)
            mask[window] |= disc
            return Observation(whole, self.agent_map.reveal(mask, whole))
        window, mask = self._visible_disc(pose)
        return Observation(window, self.agent_map.reveal(mask, window))

    def _visible_disc(self, pose: Pose) -> tuple[tuple[slice, slice], np.ndarray]:
        smap = self.ground_map
        res = smap.resolution_m
        rows, cols = smap.shape
        row, col = (int(v) for v in smap.cell_of(pose.x_m, pose.y_m))
        reach = int(math.ceil(self.config.range_m / res))
        r0, r1 = max(0, row - reach), min(rows, row + reach + 1)
        c0, c1 = max(0, col - reach), min(cols, col + reach + 1)
        if r0 >= r1 or c0 >= c1:
            return (slice(0, 0), slice(0, 0)), np.zeros((0, 0), bool)
        xs, ys = smap.cell_centre(np.arange(r0, r1)[:, None], np.arange(c0, c1)[None, :])
        disc = (xs - pose.x_m) ** 2 + (ys - pose.y_m) ** 2 <= self.config.range_m**2
        window = (slice(r0, r1), slice(c0, c1))
        if self.config.line_of_sight:
            disc &= self._unoccluded(window, row - r0, col - c0, reach)
        return window, disc

    def _unoccluded(self, window, row: int, col: int, reach: int) -> np.ndarray:
        """Cells of the window reached by a ray from (row, col) before any building cell."""
        building = self.ground_map.labels[window] == Label.BUILDING
        h, w = building.shape
        angles = np.linspace(0, 2 * np.pi, max(64, int(8 * reach)), endpoint=False)
        steps = np.arange(0, reach * 2 + 1) / 2.0  # half-cell steps along each ray
        ray_r = np.rint(row + np.sin(angles)[:, None] * steps[None, :]).astype(np.int64)
        ray_c = np.rint(col + np.cos(angles)[:, None] * steps[None, :]).astype(np.int64)
        inside = (ray_r >= 0) & (ray_r < h) & (ray_c >= 0) & (ray_c < w)
        ray_r, ray_c = np.where(inside, ray_r, 0), np.where(inside, ray_c, 0)
        hit = building[ray_r, ray_c] & inside
        # A cell is visible while no building was met strictly before it on the ray.
        before = np.cumsum(hit, axis=1) - hit
        visible = inside & (before == 0)
        seen = np.zeros((h, w), bool)
        seen[ray_r[visible], ray_c[visible]] = True
        return seen
