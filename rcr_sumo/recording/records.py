"""The vocabulary an episode log is written in: how an episode ended, and one step.

The recorder writes these, the log's schemas (:mod:`rcr_sumo.recording.schemas`) are made
from them, and the analysis (:mod:`rcr_sumo.analysis.load`) reads its columns from them,
so a field added here appears in all three.
"""

from __future__ import annotations

from enum import Enum
from typing import NamedTuple


class Outcome(str, Enum):
    """How an episode ended; the value is what a log's episode result says."""

    GOAL_REACHED = "goal reached"
    TIME_LIMIT = "time limit"  # the scenario's time limit passed first
    COLLISION = "collision"  # a vehicle hit the agent (its own footprint check)
    NO_PLAN = "no plan"  # no plan satisfies the task, even after relaxing
    TASK_VIOLATED = "task violated"  # the walk so far already broke the task
    CRASHED = "crashed"  # the episode's worker died (SUMO crash, killed, time-out)

    def __str__(self) -> str:
        return self.value


class StepRecord(NamedTuple):
    """One control step (the ``/agent/step`` message): the state it started from, the
    command it chose, and why the agent holds at a kerb.

    Field order is the message's and the step table's column order. A field with a
    default may be absent from a message (logs from before it was recorded).
    """

    step: int  # the step's number in the episode, from 0
    t_s: float  # simulation time
    x_m: float  # the agent's pose in the map's frame
    y_m: float
    yaw_rad: float
    speed_mps: float  # the agent's speed as the simulator moved it
    v_mps: float  # the commanded speed
    omega_radps: float  # the commanded yaw rate
    label: str  # the ground class under the agent (``sidewalk``, ``road``...)
    nearest_vehicle_m: float | None = None  # clearance to the nearest vehicle; None: none
    waiting: str = ""  # why the agent holds at the kerb ("red signal", ...), "" if it does not
    # on a crossing with a vehicle coming that may not stop: "hurry", "step back" or "hold"
    # (stopped out of its way); "" if not
    escape: str = ""
    to_goal_m: float | None = None  # straight-line distance from the agent to the goal


STEP_FIELDS = StepRecord._fields
