"""The relaxation methods (paper section 5), one class each, chosen once by name.

What every method shares, the policy does (:class:`~rcr_sumo.relaxation.policies.
RelaxationPolicy`: the trigger, the frontier of candidates, the rewrite, the log). Where the
methods differ, the method's class answers:

- the task the episode starts with: ``full`` drops every constraint, the others keep them;
- whether it relaxes at all: ``zero`` and ``full`` never do;
- which candidate, once the trigger fires: ``random`` a uniformly random one (seeded);
  ``reactive``, ``distance-only`` and ``commonsense-only`` rank the candidates by S_s, S_d
  or S_c (Eqs. 3-5) and, when there is a plan, take the best-ranked one that shortens the
  walk (none when none does, unless the plan is a long detour: then the first region off
  limits on the constraint-free plan); without a plan, the best-ranked one.

:data:`METHOD_CLASSES` maps each method's name to its class.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from rcr_sumo.ltl import Formula
from rcr_sumo.relaxation.rewrite import drop_constraints
from rcr_sumo.relaxation.scores import Scoring, manhattan_m

if TYPE_CHECKING:  # for annotations only: the config (and the CLI) import this module
    from rcr_sumo.planning.task_policy import PlanContext
    from rcr_sumo.relaxation.config import RelaxationConfig
    from rcr_sumo.relaxation.policies import RelaxationPolicy
    from rcr_sumo.relaxation.scores import Candidate, ScoredCandidate

    # The candidate to relax (None: relax nothing) and the candidates considered, best first.
    Choice = tuple[Candidate | None, list[ScoredCandidate]]
    # (policy, context, candidate table rows on the frontier, d_robot) -> choice
    Chooser = Callable[[RelaxationPolicy, PlanContext, np.ndarray, float], Choice]


class RelaxationMethod(ABC):
    """What one relaxation method does where methods differ (see the module docstring)."""

    scoring: ClassVar[Scoring | None] = None  # how candidates are ranked; None: they are not

    @classmethod
    def for_config(cls, config: RelaxationConfig) -> RelaxationMethod:
        """The method for one episode (``config.method`` names this class)."""
        return cls()

    def initial_task(self, original: Formula, classes: tuple[str, ...]) -> Formula:
        """The task the episode starts with, from the original and its constrained classes."""
        return original

    @abstractmethod
    def revise(self, policy: RelaxationPolicy, context: PlanContext) -> Formula | None:
        """After a plan: the relaxed task, or None to keep the current one."""


class Zero(RelaxationMethod):
    """``zero``: never relax."""

    def revise(self, policy: RelaxationPolicy, context: PlanContext) -> Formula | None:
        return None


class Full(Zero):
    """``full``: every constraint dropped from the start (so none is left to relax)."""

    def initial_task(self, original: Formula, classes: tuple[str, ...]) -> Formula:
        return drop_constraints(original, classes)


class _Relaxing(RelaxationMethod):
    """A method that relaxes one candidate region when the trigger fires."""

    def revise(self, policy: RelaxationPolicy, context: PlanContext) -> Formula | None:
        return policy.relax_if_triggered(context, self.choose)

    @abstractmethod
    def choose(
        self, policy: RelaxationPolicy, context: PlanContext, rows: np.ndarray, d_robot_m: float
    ) -> Choice:
        """Which of the candidate table's ``rows`` to relax (``d_robot_m``: inf, no plan)."""


class RandomCandidate(_Relaxing):
    """``random``: a uniformly random candidate, plan or not (the baseline)."""

    def __init__(self, seed: int):
        self._rng = np.random.default_rng(seed)

    @classmethod
    def for_config(cls, config: RelaxationConfig) -> RelaxationMethod:
        return cls(config.seed)

    def choose(
        self, policy: RelaxationPolicy, context: PlanContext, rows: np.ndarray, d_robot_m: float
    ) -> Choice:
        return policy.candidate(int(rows[int(self._rng.integers(rows.size))])), []


class _Ranked(_Relaxing):
    """Ranks the candidates by :attr:`scoring`; with a plan, only one that shortens it."""

    def choose(
        self, policy: RelaxationPolicy, context: PlanContext, rows: np.ndarray, d_robot_m: float
    ) -> Choice:
        considered = policy.ranked(rows, context.goal_xy_m, self.scoring)
        if math.isinf(d_robot_m) and _relaxed_without_plan(policy) >= policy.trial_candidates:
            return _opening_a_way(policy, context, rows, self.scoring), considered
        shortening = policy.first_that_shortens(context, considered, d_robot_m)
        if shortening is None and math.isinf(d_robot_m):
            # no plan at all, and none through any of those tried: the best one (getting
            # anywhere may take two relaxations, one crossing and then the next)
            return considered[0].candidate, considered
        if shortening is None and _long_detour(policy, context, d_robot_m):
            # imported here: the policies module imports the config, which imports this one
            from rcr_sumo.relaxation.policies import first_on_free_plan

            shortening = first_on_free_plan(policy, context, rows, d_robot_m)
        return shortening, considered


class Reactive(_Ranked):
    """``reactive``: the paper's method, ranking by S_s (Eq. 5)."""

    scoring = Scoring.COMBINED


class DistanceOnly(_Ranked):
    """``distance-only``: the paper's ablation ranking by S_d (Eq. 3)."""

    scoring = Scoring.DISTANCE_ONLY


class CommonsenseOnly(_Ranked):
    """``commonsense-only``: the paper's ablation ranking by S_c."""

    scoring = Scoring.COMMONSENSE_ONLY


def _opening_a_way(policy, context, rows, scoring) -> Candidate:
    """After ``trial_candidates`` relaxations in a row that gave no plan: the best-ranked
    candidate that alone gives one, else the one nearest the goal (Eq. 3 alone). The
    ranking kept choosing regions that lead nowhere: village's known-map pair 1 at
    ``304649e`` (its goal on a patch of sidewalk among streets without any) relaxed 50
    crosswalks in the first step, while only roads, one after another, lead there."""
    every = policy.ranked(rows, context.goal_xy_m, scoring, every=True)
    opening = policy.first_that_shortens(context, every, math.inf, len(every))
    if opening is not None:
        return opening
    return min(every, key=lambda c: (c.d_constraint_m, c.candidate.region)).candidate


def _long_detour(policy: RelaxationPolicy, context: PlanContext, d_robot_m: float) -> bool:
    """Whether the plan left is longer than ``long_detour_ratio`` times Eq. 2's d_min."""
    config = policy.config
    d_min_m = manhattan_m(context.agent_xy_m, context.goal_xy_m, config.manhattan_angle_rad)
    return d_robot_m > config.long_detour_ratio * d_min_m


def _relaxed_without_plan(policy: RelaxationPolicy) -> int:
    """How many of the last relaxations were made with no plan at all, in a row."""
    count = 0
    for decision in reversed(policy.decisions):
        if not math.isinf(decision.d_robot_m):
            break
        count += 1
    return count


METHOD_CLASSES: dict[str, type[RelaxationMethod]] = {
    "reactive": Reactive,
    "zero": Zero,
    "full": Full,
    "random": RandomCandidate,
    "distance-only": DistanceOnly,
    "commonsense-only": CommonsenseOnly,
}
