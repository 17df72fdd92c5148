"""When the navigator replans, and when it shows the policy its plan between plans.

A replan is due when there is no plan yet, the task changed, or newly seen ground
contradicts the path left: a cell next to it that is void, a building, or of a class the task
constrains. A contradiction close to the agent replans at once, a farther one after at most
``min_replan_interval_s`` (``far_replan_interval_s`` beyond ``far_change_distance_m``) since
the last plan. Ground that only confirms the plan (a sidewalk where the optimistic map
assumed one could walk) waits for the periodic replan (``periodic_replan_s``), which picks up
shortcuts. Between plans the policy is shown the plan again every
``trigger_check_interval_s``. An agent that has not moved for ``stuck_replan_s`` while
nothing held it at a kerb replans from where it stands, and so does one that has entered a
region its corridor leaves out.
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from rcr_sumo.maps.semantic_map import SemanticMap
from rcr_sumo.planning.dwa import distance_to_polyline, remaining_path
from rcr_sumo.planning.global_path import GlobalPath
from rcr_sumo.sim.perception import AgentMap, Observation


class ScheduleSettings(Protocol):
    """The intervals and distances the schedule reads (a ``NavigatorConfig`` has them)."""

    min_replan_interval_s: float
    urgent_change_distance_m: float
    far_change_distance_m: float
    far_replan_interval_s: float
    path_watch_m: float
    periodic_replan_s: float
    trigger_check_interval_s: float
    stuck_replan_s: float
    stuck_radius_m: float


class ReplanSchedule:
    """Keeps the times of the last plan and of the next one due (see the module docstring).

    ``free_labels``: the walkable labels the task never constrains; newly seen cells of
    these cannot break a plan.
    """

    def __init__(
        self,
        settings: ScheduleSettings,
        agent_map: AgentMap,
        ground_map: SemanticMap,
        free_labels: np.ndarray,
    ):
        self.settings = settings
        self._agent_map = agent_map
        self._ground_map = ground_map
        self._is_free = _label_table(free_labels)
        self._task_changed = True
        self.planned_at_s = -math.inf
        self.due_s: float | None = None  # when unplanned map changes are to be replanned for
        self._trigger_checked_s = -math.inf  # when the policy last saw the plan
        # (time [s], x [m], y [m]) since when the agent has stayed near that point, unheld
        self._still_since: tuple[float, float, float] | None = None
        self._region: str | None = None  # the region the agent was last seen in

    def new_task(self, free_labels: np.ndarray) -> None:
        """The task changed: replan at the next step, judging new ground by its labels."""
        self._is_free = _label_table(free_labels)
        self._task_changed = True

    def replan_soon(self) -> None:
        """Something the plan depends on changed (not the map): replan at the next step."""
        self.due_s = -math.inf

    def replan_due(self, time_s: float, has_path: bool) -> bool:
        if self._task_changed or not has_path:
            return True
        return self.due_s is not None and time_s >= self.due_s

    def note_progress(self, time_s: float, pose, held: bool) -> None:
        """Replan at the next step once the agent has stayed within ``stuck_radius_m`` for
        ``stuck_replan_s`` while nothing held it (``held``: waiting at a kerb)."""
        still = self._still_since
        cfg = self.settings
        moved = still is None or math.hypot(pose.x_m - still[1], pose.y_m - still[2]) > (
            cfg.stuck_radius_m
        )
        if held or moved:
            self._still_since = (time_s, pose.x_m, pose.y_m)
        elif time_s - still[0] >= cfg.stuck_replan_s:
            self.due_s = -math.inf
            self._still_since = (time_s, pose.x_m, pose.y_m)

    def note_region(self, region: str | None, pose, path: GlobalPath | None) -> None:
        """Replan at the next step when the agent enters a region outside its corridor (a
        tight corner's rollout, a dodge): the plan from there keeps it among regions the
        task allows. From outside the corridor the local planner steers back to the path
        over whatever lies between; on village's pair 66 at ``9e12589`` the agent cut a
        corner into a sidewalk its corridor left out and from there walked onto a road the
        task forbade."""
        if region == self._region:
            return
        self._region = region
        if path is not None and path.found and bool(path.corridor.blocked_at(pose.x_m, pose.y_m)):
            self.due_s = -math.inf

    def planned(self, time_s: float) -> None:
        """A replan was made at ``time_s``: nothing is due until new ground is seen."""
        self._task_changed = False
        self.due_s = None
        self.planned_at_s = time_s

    def trigger_due(self, time_s: float, path: GlobalPath | None) -> bool:
        """Whether the policy is to see the plan again (between plans, while there is a path)."""
        if path is None or not path.found:
            return False
        # a little slack: clocks summed from dt steps drift below exact multiples
        since_s = time_s - self._trigger_checked_s
        return since_s >= self.settings.trigger_check_interval_s - 1e-6

    def trigger_checked(self, time_s: float) -> None:
        self._trigger_checked_s = time_s

    def note_new_ground(
        self, observation: Observation, path: GlobalPath, agent_xy_m: tuple[float, float]
    ) -> None:
        """Bring the next replan forward as far as the newly seen cells call for."""
        if self.due_s is None:  # the periodic replan picks up shortcuts
            self.due_s = self.planned_at_s + self.settings.periodic_replan_s
        nearest_m = self._nearest_contradiction_m(observation, path, agent_xy_m)
        if nearest_m is None:
            return
        cfg = self.settings
        if nearest_m <= cfg.urgent_change_distance_m:
            self.due_s = -math.inf  # replan at once
        else:
            # a contradiction far ahead leaves the path's first part valid: the agent walks
            # on a little longer before paying for a replan
            far = nearest_m > cfg.far_change_distance_m
            wait_s = cfg.far_replan_interval_s if far else cfg.min_replan_interval_s
            self.due_s = min(self.due_s, self.planned_at_s + wait_s)

    def _nearest_contradiction_m(
        self, observation: Observation, path: GlobalPath, agent_xy_m: tuple[float, float]
    ) -> float | None:
        """How far from the agent the nearest newly seen cell is that contradicts the path
        left (in its corridor, within ``path_watch_m`` of it, not of a free label)."""
        rows_slice, cols_slice = observation.window
        new_r, new_c = np.nonzero(observation.newly_seen)
        new_r = new_r + rows_slice.start
        new_c = new_c + cols_slice.start
        labels = self._agent_map.labels_of_cells(new_r, new_c)
        suspect = ~self._is_free[labels]
        if not suspect.any():
            return None
        xs, ys = self._ground_map.cell_centre(new_r[suspect], new_c[suspect])
        in_corridor = ~path.corridor.blocked_at(xs, ys)
        if not in_corridor.any():
            return None
        points = np.stack([xs[in_corridor], ys[in_corridor]], axis=1)
        left = remaining_path(path.smoothed_xy_m, agent_xy_m)
        on_path = distance_to_polyline(points, left) <= self.settings.path_watch_m
        if not on_path.any():
            return None
        x_m, y_m = agent_xy_m
        close = np.hypot(points[on_path, 0] - x_m, points[on_path, 1] - y_m)
        return float(close.min())


def _label_table(labels: np.ndarray) -> np.ndarray:
    """A lookup table over every uint8 label value: True for ``labels`` (indexing it is
    ten times cheaper than ``np.isin`` on the few hundred cells seen each step)."""
    table = np.zeros(256, bool)
    table[np.asarray(labels, np.int64)] = True
    return table
