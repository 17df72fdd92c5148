"""Task plan and grid path together: what the agent would walk for a given task.

The navigator plans this way every time it replans; a relaxation policy uses it to ask
"what would the walk be if this region were allowed?" without changing the task.
"""

from __future__ import annotations

from collections.abc import Sequence

from rcr_sumo.ltl import BuchiAutomaton
from rcr_sumo.planning.global_path import CostMapConfig, GlobalPath, plan_global_path
from rcr_sumo.planning.task_plan import (
    TaskPlan,
    corridor_regions,
    initial_buchi_states,
    plan_task,
)
from rcr_sumo.regions.transition_system import TransitionSystem


def path_goal(ts: TransitionSystem, plan: TaskPlan, goal_xy_m) -> tuple[float, float] | None:
    """The goal point, when the plan ends in the goal's region (else the region will do)."""
    if goal_xy_m is not None and plan.regions and plan.regions[-1] == ts.goal_region:
        return goal_xy_m
    return None


def plan_route(
    ts: TransitionSystem,
    buchi: BuchiAutomaton,
    start_region: str,
    agent_xy_m: tuple[float, float],
    goal_xy_m: tuple[float, float] | None,
    cost_map: CostMapConfig,
    start_states: frozenset[int] | None = None,
    blocked_discs: Sequence[tuple[float, float, float]] = (),
    through_region: str | None = None,
) -> tuple[TaskPlan, GlobalPath | None]:
    """The task plan from ``start_region`` and, when there is one, its grid path.

    ``start_states`` are the Büchi states the run is in (default: a fresh run of ``buchi``
    started in ``start_region``, as after a change of task). With ``through_region``, a task
    plan that does not enter that region (any piece of it: a name or an instance name) gets
    no grid path (the path is None): the question was what walking through it would give.
    """
    if start_states is None:
        start_states = initial_buchi_states(ts, buchi, start_region)
    if not start_states:
        return plan_task(ts, buchi, start_region), None  # explains the violation
    plan = plan_task(ts, buchi, start_region, start_states)
    if not plan.found or (through_region is not None and not _enters(ts, plan, through_region)):
        return plan, None
    path = plan_global_path(
        ts,
        plan.waypoints,
        corridor_regions(ts, buchi, plan),
        agent_xy_m,
        path_goal(ts, plan, goal_xy_m),
        cost_map,
        blocked_discs,
    )
    return plan, path


def instances_on(ts: TransitionSystem, plan: TaskPlan) -> list[str]:
    """The instance names (:attr:`Region.instance_name`) of a plan's regions, in the order
    it enters them."""
    region_of = ts.region_map.region
    return [region_of(name).instance_name for name in plan.regions]


def _enters(ts: TransitionSystem, plan: TaskPlan, region: str) -> bool:
    """Whether ``plan`` enters ``region`` (a region's name or its instance name)."""
    return region in plan.regions or region in instances_on(ts, plan)
