"""Obstacles that stand still on the path, stamped into the grid path's cost map.

The DWA dodges movers; one that stands still on the path is a local minimum for it (it
would wait in front forever), so standing obstacles close to the agent go into the cost map
and the grid path (not the task) is replanned around them.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from rcr_sumo.planning.dwa import distance_to_polyline
from rcr_sumo.planning.global_path import GlobalPath
from rcr_sumo.sim.interface import MovingObstacle

Disc = tuple[float, float, float]  # centre x, centre y, radius (m)


def _same_disc(a: Disc, b: Disc, tolerance_m: float = 0.3) -> bool:
    return math.hypot(a[0] - b[0], a[1] - b[1]) <= tolerance_m and abs(a[2] - b[2]) <= tolerance_m


class StandingObstacles:
    """The discs the current grid path was planned around, and when to try again."""

    def __init__(
        self,
        static_speed_mps: float,
        static_range_m: float,
        robot_radius_m: float,
        retry_interval_s: float,
    ):
        self.static_speed_mps = static_speed_mps
        self.static_range_m = static_range_m
        self.robot_radius_m = robot_radius_m
        self.retry_interval_s = retry_interval_s
        self.discs: list[Disc] = []  # planned around
        self._retry_at_s = -math.inf

    def clear(self) -> None:
        """Forget them (they are stamped afresh after a full replan)."""
        self.discs = []

    def reroute(
        self,
        agent_xy_m: tuple[float, float],
        obstacles: Sequence[MovingObstacle],
        path: GlobalPath,
        time_s: float,
        plan_path: Callable[[], GlobalPath],
    ) -> GlobalPath | None:
        """A path around the standing obstacles that newly block ``path``, else None.

        ``plan_path`` plans the grid path around :attr:`discs`. When no way around is found
        the old path stands (the DWA brakes in front of the obstacle) until a retry later.
        """
        discs = self._standing_discs(agent_xy_m, obstacles)
        new = [d for d in discs if not any(_same_disc(d, old) for old in self.discs)]
        if not new or time_s < self._retry_at_s:
            return None
        centres = np.array([(x, y) for x, y, _ in new])
        reach = np.array([r for _, _, r in new]) + self.robot_radius_m
        if not np.any(distance_to_polyline(centres, path.smoothed_xy_m) < reach):
            return None
        previous = self.discs
        self.discs = discs
        rerouted = plan_path()
        if rerouted.found:
            return rerouted
        self.discs = previous
        self._retry_at_s = time_s + self.retry_interval_s
        return None

    def _standing_discs(self, agent_xy_m, obstacles: Sequence[MovingObstacle]) -> list[Disc]:
        x_m, y_m = agent_xy_m
        return [
            (cx, cy, r)
            for o in obstacles
            if o.speed_mps < self.static_speed_mps
            and math.hypot(o.x_m - x_m, o.y_m - y_m) <= self.static_range_m
            for cx, cy, r in o.covering_circles()
        ]
