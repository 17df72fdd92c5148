"""Planning on what the agent knows: its regions -> transition system -> product search ->
grid path, the grid path replanned around obstacles that stand in its way, and the
crossings the agent waited at for long priced (:mod:`rcr_sumo.navigation.kerb_waits`)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from rcr_sumo.errors import PlanningError
from rcr_sumo.navigation.kerb_waits import KerbWaits
from rcr_sumo.navigation.region_updates import RegionUpdates
from rcr_sumo.navigation.standing_obstacles import StandingObstacles
from rcr_sumo.navigation.task_tracker import TaskTracker
from rcr_sumo.planning.crossing import CrossingConfig, CrossingDecision
from rcr_sumo.planning.global_path import CostMapConfig, GlobalPath, plan_global_path
from rcr_sumo.planning.task_plan import TaskPlan, corridor_regions, plan_task
from rcr_sumo.regions.growing import RegionConfig
from rcr_sumo.regions.transition_system import TransitionSystem, build_transition_system
from rcr_sumo.sim.interface import MovingObstacle
from rcr_sumo.sim.perception import AgentMap


@dataclass(frozen=True)
class PlanAttempt:
    """How a replan went: ``found`` a path, or not and why."""

    start_region: str | None  # None: the agent stands in no region of its map
    found: bool
    reason: str = ""


class PlannerSettings(Protocol):
    """What the planner reads (a ``NavigatorConfig`` has it)."""

    regions: RegionConfig
    cost_map: CostMapConfig
    crossing: CrossingConfig  # when a kerb's wait prices its crossing


class Planner:
    """The navigator's current plan: transition system, task plan and grid path.

    ``tracker`` is the navigator's: the plan starts from its Büchi states.
    """

    def __init__(
        self,
        agent_map: AgentMap,
        goal_xy_m: tuple[float, float] | None,
        settings: PlannerSettings,
        standing: StandingObstacles,
        tracker: TaskTracker,
    ):
        self.regions = RegionUpdates(agent_map, settings.regions)
        self.kerb_waits = KerbWaits(settings.crossing)
        self.goal_xy_m = goal_xy_m
        self.cost_map = settings.cost_map
        self.standing = standing
        self.tracker = tracker
        self.ts: TransitionSystem | None = None
        self.plan: TaskPlan | None = None
        self.path: GlobalPath | None = None

    def replan(self, xy_m: tuple[float, float]) -> PlanAttempt:
        """Rebuild regions and TS from the agent's map, search the product, find the path."""
        tracker = self.tracker
        self.standing.clear()  # standing obstacles are stamped afresh after a full replan
        self.ts = ts = build_transition_system(
            self.regions.regrow(),
            self.goal_xy_m,
            unseen_cost=self.cost_map.unseen_cost,
            region_prices=self.kerb_waits.prices,
        )
        try:
            start = ts.region_at(xy_m[0], xy_m[1], self.cost_map.start_snap_m)
        except PlanningError as error:
            return PlanAttempt(None, False, str(error))
        tracker.start(ts, start)
        if not tracker.states:
            self.plan = plan_task(ts, tracker.buchi, start)  # explains the violation
            self.path = None
            return PlanAttempt(start, False, self.plan.reason)
        self.plan = plan_task(ts, tracker.buchi, start, tracker.states)
        if not self.plan.found:
            self.path = None
            return PlanAttempt(start, False, self.plan.reason)
        path = self._plan_path(xy_m)
        if not path.found and self.standing.discs:  # standing obstacles may block it all
            self.standing.clear()
            path = self._plan_path(xy_m)
        self.path = path
        return PlanAttempt(start, path.found, path.reason)

    def note_kerb_wait(self, time_s: float, decision: CrossingDecision) -> bool:
        """The crossing guard's word this step; True when a crossing it held the agent at
        got a (higher) price: the next replan is to see it."""
        region_map = None if self.ts is None else self.ts.region_map
        return self.kerb_waits.note(time_s, decision, region_map)

    def reroute_around_standing(
        self, xy_m: tuple[float, float], obstacles: list[MovingObstacle], time_s: float
    ) -> None:
        """Replan the grid path (not the task) when a standing obstacle blocks it."""
        rerouted = self.standing.reroute(
            xy_m, obstacles, self.path, time_s, lambda: self._plan_path(xy_m)
        )
        if rerouted is not None:
            self.path = rerouted

    def _plan_path(self, xy_m: tuple[float, float]) -> GlobalPath:
        plan = self.plan
        return plan_global_path(
            self.ts,
            plan.waypoints,
            corridor_regions(self.ts, self.tracker.buchi, plan),
            xy_m,
            self._path_goal(plan),
            self.cost_map,
            self.standing.discs,
        )

    def _path_goal(self, plan: TaskPlan) -> tuple[float, float] | None:
        if self.goal_xy_m is not None and plan.regions and plan.regions[-1] == self.ts.goal_region:
            return self.goal_xy_m
        return None
