"""What a task policy is shown after each plan, and what it may answer.

The navigator (floor 5) builds a :class:`PlanContext` after every planning attempt and asks
its :class:`TaskPolicy` whether the task should change. Both live here, below the relaxation
stage, so that a policy (:mod:`rcr_sumo.relaxation.policies`) can name what it is shown.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from rcr_sumo.ltl import Formula
from rcr_sumo.planning.global_path import GlobalPath
from rcr_sumo.planning.task_plan import TaskPlan
from rcr_sumo.regions.transition_system import TransitionSystem


@dataclass(frozen=True)
class PlanContext:
    """What a task policy sees after each planning attempt."""

    task: Formula
    plan: TaskPlan
    transition_system: TransitionSystem
    start_region: str
    path: GlobalPath | None  # the grid path for ``plan`` (None when there is no plan)
    agent_xy_m: tuple[float, float]
    goal_xy_m: tuple[float, float] | None
    time_s: float
    walked_m: float = 0.0  # how far the agent has walked since the episode began


class TaskPolicy(Protocol):
    """Decides, after a plan, whether the task should change (e.g. relax a constraint)."""

    def revise(self, context: PlanContext) -> Formula | None:
        """A new task to plan for, or None to keep the current one."""
        ...
