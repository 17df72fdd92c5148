"""The task and its Büchi run along the walk.

The run advances whenever the agent enters another region, so a task such as
``F(a & F b)`` keeps the progress it made across replans; a run that broke the task ends in
the empty state set. A new task restarts the run, from its automaton's initial state in the
region the agent is in at the next plan.
"""

from __future__ import annotations

from rcr_sumo.ltl import BuchiAutomaton, Formula, to_buchi
from rcr_sumo.planning.task_plan import advance_buchi_states, initial_buchi_states
from rcr_sumo.regions.transition_system import TransitionSystem


class TaskTracker:
    """The current task, its automaton, its Büchi states and the region the agent is in."""

    def __init__(self, task: Formula):
        self.task = task
        self.buchi: BuchiAutomaton = to_buchi(task)
        self.states: frozenset[int] | None = None  # None: not started
        self.region: str | None = None

    def restart(self, task: Formula) -> None:
        """Track ``task`` instead; its run starts at the next :meth:`start`."""
        self.task, self.buchi = task, to_buchi(task)
        self.states = None

    def start(self, ts: TransitionSystem, start_region: str) -> None:
        """Start the run in ``start_region`` unless it is under way (a replan keeps it)."""
        if self.states is None or self.region is None:
            self.states = initial_buchi_states(ts, self.buchi, start_region)
            self.region = start_region

    def walk_to(self, ts: TransitionSystem, x_m: float, y_m: float, snap_m: float) -> str | None:
        """Follow the agent to ``(x_m, y_m)``; the region's name if entering it broke the task."""
        region = ts.region_map.nearest_region(x_m, y_m, snap_m)
        if region is None or region.name == self.region:
            return None
        self.region = region.name
        self.states = advance_buchi_states(ts, self.buchi, self.states, region.name)
        return None if self.states else region.name
