"""Floor 3: the task plan (product automaton), the global path and the DWA local planner."""

from rcr_sumo.planning.crossing import CrossingConfig, CrossingDecision, decide_crossing
from rcr_sumo.planning.dwa import Circle, DwaCommand, DwaConfig, RobotState, dwa_control
from rcr_sumo.planning.global_path import (
    Corridor,
    CostMapConfig,
    GlobalPath,
    build_corridor,
    plan_global_path,
)
from rcr_sumo.planning.task_plan import (
    TaskPlan,
    advance_buchi_states,
    corridor_regions,
    initial_buchi_states,
    plan_task,
)

__all__ = [
    "Circle",
    "Corridor",
    "CostMapConfig",
    "CrossingConfig",
    "CrossingDecision",
    "DwaCommand",
    "DwaConfig",
    "GlobalPath",
    "RobotState",
    "TaskPlan",
    "advance_buchi_states",
    "build_corridor",
    "corridor_regions",
    "decide_crossing",
    "dwa_control",
    "initial_buchi_states",
    "plan_global_path",
    "plan_task",
]
