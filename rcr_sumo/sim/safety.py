"""The agent's own safety check: its disc against the vehicles' boxes, every step.

SUMO's person-vehicle collision reports are unreliable (a standing person was hit without a
report), so rcr-sumo measures clearances itself: the agent is a disc of ``robot_radius_m``,
a vehicle an oriented rectangle (``length_m`` x ``width_m`` centred on its position, long side
along its heading), a round obstacle a disc. All vehicles are handled at once with numpy.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from rcr_sumo.errors import require_non_negative, require_positive
from rcr_sumo.sim.interface import MovingObstacle


@dataclass(frozen=True)
class SafetyConfig:
    robot_radius_m: float = 0.3
    # a clearance below this (but above 0) is a near miss
    near_miss_margin_m: float = 1.0

    def __post_init__(self) -> None:
        require_positive(self, "robot_radius_m")
        require_non_negative(self, "near_miss_margin_m")


@dataclass(frozen=True)
class SafetyReport:
    """One step's verdict. Clearance is footprint to footprint [m], 0 when they overlap."""

    min_clearance_m: float  # inf without obstacles
    closest_id: str | None
    collision_ids: tuple[str, ...]
    near_miss_ids: tuple[str, ...]  # closer than the margin, not colliding

    @property
    def collision(self) -> bool:
        return bool(self.collision_ids)

    @property
    def near_miss(self) -> bool:
        return bool(self.near_miss_ids)


def point_box_distances_m(
    x_m: float, y_m: float,
    centres_xy_m: np.ndarray, headings_rad: np.ndarray, lengths_m: np.ndarray, widths_m: np.ndarray,
) -> np.ndarray:
    """Distance from a point to each oriented rectangle (0 inside), shape (n,)."""
    dx = x_m - centres_xy_m[:, 0]
    dy = y_m - centres_xy_m[:, 1]
    cos, sin = np.cos(headings_rad), np.sin(headings_rad)
    along = dx * cos + dy * sin  # the point in each box's own frame
    across = -dx * sin + dy * cos
    out_along = np.maximum(np.abs(along) - lengths_m / 2, 0.0)
    out_across = np.maximum(np.abs(across) - widths_m / 2, 0.0)
    return np.hypot(out_along, out_across)


def clearances_m(
    x_m: float, y_m: float, radius_m: float, obstacles: Sequence[MovingObstacle]
) -> np.ndarray:
    """Gap between the agent's disc and each obstacle's footprint, 0 where they overlap."""
    if not obstacles:
        return np.zeros(0)
    centres = np.array([(o.x_m, o.y_m) for o in obstacles], dtype=float)
    headings = np.array([o.heading_rad for o in obstacles], dtype=float)
    lengths = np.array([o.length_m for o in obstacles], dtype=float)
    widths = np.array([o.width_m for o in obstacles], dtype=float)
    radii = np.array([o.radius_m for o in obstacles], dtype=float)
    boxed = (lengths > 0) & (widths > 0)
    # a round obstacle is a zero-size box grown by its radius
    lengths = np.where(boxed, lengths, 0.0)
    widths = np.where(boxed, widths, 0.0)
    grown_by = np.where(boxed, 0.0, radii)
    distance = point_box_distances_m(x_m, y_m, centres, headings, lengths, widths)
    return np.maximum(distance - grown_by - radius_m, 0.0)


def check_safety(
    x_m: float,
    y_m: float,
    obstacles: Sequence[MovingObstacle],
    config: SafetyConfig = SafetyConfig(),
) -> SafetyReport:
    """Collisions (overlap) and near misses (gap under the margin) of the agent at (x, y)."""
    gaps = clearances_m(x_m, y_m, config.robot_radius_m, obstacles)
    if gaps.size == 0:
        return SafetyReport(math.inf, None, (), ())
    closest = int(np.argmin(gaps))
    ids = [o.obstacle_id for o in obstacles]
    collided = tuple(ids[i] for i in np.flatnonzero(gaps <= 0.0))
    near = tuple(ids[i] for i in np.flatnonzero((gaps > 0.0) & (gaps < config.near_miss_margin_m)))
    return SafetyReport(float(gaps[closest]), ids[closest], collided, near)
