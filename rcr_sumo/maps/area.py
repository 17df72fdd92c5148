"""An episode's neighbourhood: the part of a big town its maps, regions and plans cover.

A town's whole 0.5 m map costs about 5 bytes a cell before the instances, the regions and
the agent's own map are built on it: a 9 x 8 km town is 300 million cells and some 12 GB
in one worker. The agent walks a few hundred metres and senses 40 m, so an episode in a
big town builds its ground only over the box around its start and goal, widened by a
margin on every side (:func:`episode_area`); SUMO still simulates the whole town.

Why the margin is enough: a walk that leaves the box goes at least ``margin`` out past the
box and the same back, so it is at least ``d + 2 margin`` long for a start and goal ``d``
apart. With the default margin (the larger of ``d`` and 300 m) that is three times the
straight line and at least 600 m more. Pedestrian routes in towns are 1.2-1.5 times the
straight line, and the method relaxes a constraint as soon as its plan exceeds the
Manhattan distance (at most 1.41 d) by the threshold (10 m); with roads as the last resort
a near-straight relaxed route always exists. No plan the method would walk leaves the box.
If the agent still reaches the box's edge where the town goes on, the episode ends there
with a reason that says so (:data:`AREA_EDGE_M`), rather than walk on ground it has no map of.

A small town is taken whole (``whole_town_max_km2``): its one map is cached once for every
episode and costs less than an area per pair would, and its episodes stay what they were.
"""

from __future__ import annotations

import gzip
import math
import re
from dataclasses import dataclass
from pathlib import Path

from rcr_sumo.errors import MapError, require, require_non_negative, require_positive

# Areas are widened to whole multiples of this, so that nearby pairs (and every method run
# on one pair) share one cached area.
AREA_SNAP_M = 50.0
# The agent this close to its area's edge (where the town goes on beyond it) must leave the
# area to go on: the episode ends (the grid ends there, nothing is mapped beyond).
AREA_EDGE_M = 2.0

Bounds = tuple[float, float, float, float]  # (xmin, ymin, xmax, ymax) [m]


@dataclass(frozen=True)
class AreaConfig:
    """Which part of the town an episode maps: all of a small town, else start and goal's
    box widened by a margin (see rcr_sumo/maps/area.py for why no sensible route leaves it)."""

    whole_town_max_km2: float = 4.0  # a town this small (its net's box) is mapped whole
    margin_factor: float = 1.0  # the margin: this multiple of the start-goal distance ...
    min_margin_m: float = 300.0  # ... but at least this many metres

    def __post_init__(self) -> None:
        require_non_negative(self, "whole_town_max_km2")
        require_positive(self, "min_margin_m")
        finite = math.isfinite(self.margin_factor) and self.margin_factor >= 0
        require(self, "margin_factor", finite, "a number, at least 0")

    def margin_m(self, distance_m: float) -> float:
        return max(self.margin_factor * distance_m, self.min_margin_m)


def episode_area(
    start_xy_m: tuple[float, float], goal_xy_m: tuple[float, float], config: AreaConfig
) -> Bounds:
    """The box of start and goal widened by the margin on every side, snapped outwards to
    :data:`AREA_SNAP_M` (not yet clipped to the town)."""
    (xs, ys), (xg, yg) = start_xy_m, goal_xy_m
    margin = config.margin_m(math.hypot(xg - xs, yg - ys))
    snap = AREA_SNAP_M
    return (
        math.floor((min(xs, xg) - margin) / snap) * snap,
        math.floor((min(ys, yg) - margin) / snap) * snap,
        math.ceil((max(xs, xg) + margin) / snap) * snap,
        math.ceil((max(ys, yg) + margin) / snap) * snap,
    )


def clip(bounds: Bounds, within: Bounds) -> Bounds:
    """``bounds`` cut to ``within``; a MapError if they do not overlap."""
    out = (
        max(bounds[0], within[0]),
        max(bounds[1], within[1]),
        min(bounds[2], within[2]),
        min(bounds[3], within[3]),
    )
    if out[0] >= out[2] or out[1] >= out[3]:
        raise MapError(f"the area {_text(bounds)} lies outside the town {_text(within)}")
    return out


def contains(outer: Bounds, inner: Bounds) -> bool:
    return (
        outer[0] <= inner[0] and outer[1] <= inner[1] and outer[2] >= inner[2]
        and outer[3] >= inner[3]
    )


def at_open_edge(x_m: float, y_m: float, area: Bounds, town: Bounds, edge_m: float) -> bool:
    """Whether a point is within ``edge_m`` of a side of ``area`` beyond which ``town``
    goes on (the town's own edge is no way out: nothing is there)."""
    return (
        (area[0] > town[0] and x_m - area[0] < edge_m)
        or (area[1] > town[1] and y_m - area[1] < edge_m)
        or (area[2] < town[2] and area[2] - x_m < edge_m)
        or (area[3] < town[3] and area[3] - y_m < edge_m)
    )


def area_km2(bounds: Bounds) -> float:
    return (bounds[2] - bounds[0]) * (bounds[3] - bounds[1]) / 1e6


def area_text(bounds: Bounds) -> str:
    """How a reason names an area: ``x 100..900, y 50..700``."""
    return _text(bounds)


def _text(bounds: Bounds) -> str:
    return f"x {bounds[0]:.0f}..{bounds[2]:.0f}, y {bounds[1]:.0f}..{bounds[3]:.0f}"


_BOUNDARY = re.compile(rb'<location[^>]*convBoundary="([^"]+)"')


def net_box(net_path: str | Path) -> Bounds:
    """The net's own box (``<location convBoundary>``), read from its first kilobytes:
    how big the town is, before anything of it is read."""
    path = Path(net_path)
    try:
        with open(path, "rb") as handle:
            gzipped = handle.read(2) == b"\x1f\x8b"
        with (gzip.open if gzipped else open)(path, "rb") as handle:
            head = handle.read(64 * 1024)
    except OSError as error:
        raise MapError(f"cannot read net {path}: {error}") from None
    match = _BOUNDARY.search(head)
    if not match:
        raise MapError(f"{path} is not a SUMO net (no <location convBoundary=...>)")
    try:
        xmin, ymin, xmax, ymax = (float(v) for v in match.group(1).split(b","))
    except ValueError:
        raise MapError(f"{path}: convBoundary {match.group(1).decode()!r} is no box") from None
    return xmin, ymin, xmax, ymax
