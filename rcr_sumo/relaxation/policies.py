"""Relaxation policies: when to relax (Eq. 2), which region (Eqs. 3-5), and the rewrite.

A :class:`RelaxationPolicy` plugs into the navigator as its task policy: after every plan
(or "no plan") it is shown what was planned, and it may answer with a relaxed task.

The trigger (Eq. 2), as this project reads it: relax when ``d_robot > d_min + threshold``,
where ``d_robot`` is the length of the best path the current task allows (the global grid
path; infinite when there is no plan) and ``d_min`` the Manhattan distance from the robot to
the goal. Manhattan, not straight-line: in a town of blocks, a walk that crosses at corners
is about as long as the Manhattan distance, so the trigger stays quiet for the usual detour
to a crosswalk and fires for the long way round a block or when there is no way at all.

The candidates are the regions the agent knows of whose class the task constrains (a class
proposition occurring negatively in the original task, e.g. ``road`` in ``G !road``), not
yet relaxed, on the frontier of what the agent can reach: touching the area it can walk to
under the current task. The paper's agent only ever knew its surroundings from its LiDAR;
scoring every crosswalk of a whole town instead relaxes them in a widening circle around
the goal (seen on downtown: 8-50 relaxations, two of five episodes out of relaxations
before the first step ended), while the frontier needed 2-6. A relaxed region stays
relaxed for the episode. Each decision is kept, with the trigger's distances and every
candidate's scores, for the logs.

Which candidate: the paper relaxes the best-scoring one and plans "a new task plan that
passes through the relaxed constraint region". Here the best ``trial_candidates`` are tried
in rank order and the first whose relaxation gives a plan through it that shortens the walk
by ``min_gain_m`` is relaxed (with no plan at all: any plan through it); a candidate the
plan would only brush is no use (relaxing a lawn whose edge the unchanged route touches
would be a violation for a corner cut). With a plan, if none does, the detour stands: a
relaxation that does not shorten it would be a violation for nothing. With no plan, if
none does, the best one is relaxed (getting anywhere may take two relaxations, one
crossing and then the next). Relaxing only the best when there was no plan, village's
known-map pairs 1, 9 and 14 at ``304649e`` relaxed 50 crosswalks of similar score in the
first step, one after another, none leading towards the goal, and ended with no plan.
Candidates found useless are not tried again until the agent has moved a few
metres, its map has grown, or the relaxed set has changed. ``random`` relaxes a random
candidate either way (the baseline). Where the methods differ, the episode's
:class:`~rcr_sumo.relaxation.methods.RelaxationMethod` answers.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from rcr_sumo.ltl import Formula, to_buchi
from rcr_sumo.maps.semantic_map import WALKABLE_CLASSES
from rcr_sumo.planning.global_path import CostMapConfig
from rcr_sumo.planning.route import instances_on, plan_route
from rcr_sumo.planning.task_policy import PlanContext
from rcr_sumo.relaxation.automata import RelaxedTaskAutomata
from rcr_sumo.relaxation.config import RelaxationConfig
from rcr_sumo.relaxation.plugins import method_class
from rcr_sumo.relaxation.rewrite import drop_constraints, negative_occurrences, relax_regions
from rcr_sumo.relaxation.scores import (
    Candidate,
    ScoredCandidate,
    Scoring,
    manhattan_m,
    score_arrays,
    unseen_share_of_line,
)

if TYPE_CHECKING:
    from rcr_sumo.relaxation.methods import Chooser

CANDIDATES_KEPT_IN_LOG = 25  # the best ones; a town can have thousands of candidates
# A candidate found useless is not tried again while the agent stays within this distance of
# where it was tried and nothing else was relaxed since: from further on it may help. (Each
# trial plans a route across the town, ~0.1 s on downtown; retrying every trigger check,
# whenever the growing map changed, took 85 of an episode's 115 s.)
USEFULNESS_RADIUS_M = 15.0


@dataclass(frozen=True)
class RelaxationDecision:
    """One relaxation: why it fired, what was considered, what was chosen."""

    time_s: float
    method: str
    d_robot_m: float  # inf when there was no plan
    d_min_m: float
    threshold_m: float
    chosen: Candidate
    candidates: tuple[ScoredCandidate, ...]  # best first (random: in the order considered)
    candidate_count: int
    task_before: str
    task_after: str
    # which reading fired: Eq. 2 ("out of sight": for the unseen ground alone), or the budget
    trigger: str = "paper"
    walked_m: float = 0.0  # walked since the allowance was set (the budget trigger's input)
    allowed_m: float = math.inf  # ... and the allowance then

    def as_record(self) -> dict:
        """A plain dict for the episode log."""
        return {
            "t_s": self.time_s,
            "method": self.method,
            "d_robot_m": None if math.isinf(self.d_robot_m) else self.d_robot_m,
            "d_min_m": self.d_min_m,
            "threshold_m": self.threshold_m,
            "trigger": self.trigger,
            "walked_m": self.walked_m,
            "allowed_m": None if math.isinf(self.allowed_m) else self.allowed_m,
            "chosen_region": self.chosen.region,
            "chosen_label": self.chosen.label,
            "candidate_count": self.candidate_count,
            "candidates": self._candidate_records(),
            "task_before": self.task_before,
            "task_after": self.task_after,
        }

    def _candidate_records(self) -> list[dict]:
        records = [{**c.as_record(), "chosen": c.candidate == self.chosen} for c in self.candidates]
        if not any(record["chosen"] for record in records):  # random: scores play no part
            chosen = self.chosen
            records.insert(
                0,
                {
                    "region": chosen.region,
                    "label": chosen.label,
                    "centre_xy_m": list(chosen.centre_xy_m),
                    "s_d": None,
                    "s_c": None,
                    "s_s": None,
                    "chosen": True,
                },
            )
        return records


def constrained_classes(task: Formula) -> tuple[str, ...]:
    """The walkable classes a task forbids somewhere (its constraints), in
    :data:`~rcr_sumo.maps.semantic_map.WALKABLE_CLASSES` order. A constraint on another
    proposition (e.g. ``goal``) is not a region class and is never relaxed."""
    negative = negative_occurrences(task)
    return tuple(label for label in WALKABLE_CLASSES if label in negative)


@dataclass
class RelaxationPolicy:
    """The relaxation method of one episode (see the module docstring).

    ``map_size_m`` is Eq. 3's ``l``: the larger side of the map the agent navigates.
    """

    config: RelaxationConfig
    original_task: Formula
    map_size_m: float
    cost_map: CostMapConfig = field(default_factory=CostMapConfig)  # the navigator's
    trial_candidates: int = 5
    min_gain_m: float = 1.0
    decisions: list[RelaxationDecision] = field(default_factory=list)
    relaxed: list[str] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._method = method_class(self.config.method).for_config(self.config)
        # tried and did not shorten the walk: region -> (x, y, (relaxations made, region
        # prices)) at the time
        self._useless: dict[str, tuple[float, float, tuple]] = {}
        self._classes = constrained_classes(self.original_task)
        self._weight = (
            self.config.weight_for_map(self.map_size_m) if self.config.uses_scores else 0.0
        )
        self._table_of = None  # the region map the candidate table was built for
        self._table: tuple = ()
        self._relaxed_by_label: dict[str, list[str]] = {}
        self._automata = RelaxedTaskAutomata(self.original_task)  # the trials' automata
        # the budget trigger's (walked then [m], allowed [m]): set at the first check
        self._allowance: tuple[float, float] | None = None

    @property
    def weight(self) -> float:
        """Eq. 5's ``w`` in use on this map."""
        return self._weight

    def initial_task(self) -> Formula:
        """The task the episode starts with: the original, or (``full``) none of its constraints."""
        return self._method.initial_task(self.original_task, self._classes)

    def priced_d_min_m(self, context: PlanContext) -> float:
        """Eq. 2's ``d_min`` priced like ``d_robot`` (:func:`d_min_at_unseen_price_m`)."""
        angle_rad = self.config.manhattan_angle_rad
        return d_min_at_unseen_price_m(context, self.cost_map.unseen_cost, angle_rad)

    def out_of_sight_only(self, context: PlanContext, d_robot_m: float) -> bool:
        """Whether Eq. 2 fires for the unseen ground alone (see ``relax_out_of_sight``)."""
        return not self.triggered(d_robot_m, self.priced_d_min_m(context))

    def triggered(self, d_robot_m: float, d_min_m: float) -> bool:
        """Eq. 2."""
        return d_robot_m > d_min_m + self.config.threshold_m

    def over_budget(self, d_robot_m: float, walked_m: float) -> bool:
        """The ``budget`` trigger: the walk since the allowance was set (at the first check
        and at each relaxation) plus the plan left exceeds what Eq. 2 allowed then."""
        if self.config.trigger != "budget" or self._allowance is None:
            return False
        walked_then_m, allowed_m = self._allowance
        return walked_m - walked_then_m + d_robot_m > allowed_m

    def revise(self, context: PlanContext) -> Formula | None:
        """After a plan: a relaxed task if the method relaxes, Eq. 2 fires and a candidate is
        left, else None (the :class:`~rcr_sumo.planning.task_policy.TaskPolicy` hook)."""
        return self._method.revise(self, context)

    def relax_if_triggered(self, context: PlanContext, choose: Chooser) -> Formula | None:
        """What the relaxing methods share: Eq. 2, the frontier, the rewrite, the log;
        ``choose`` picks the candidate (the method's part)."""
        if context.goal_xy_m is None:
            return None
        if len(self.relaxed) >= self.config.max_relaxations:
            return None
        d_robot = planned_distance_m(context)
        d_min = manhattan_m(context.agent_xy_m, context.goal_xy_m, self.config.manhattan_angle_rad)
        if self._allowance is None:
            self._allowance = (context.walked_m, d_min + self.config.threshold_m)
        eq2 = self.triggered(d_robot, d_min)
        if not (eq2 or self.over_budget(d_robot, context.walked_m)):
            return None
        rows = self._frontier(context, self._candidate_rows(context.transition_system.region_map))
        out_of_sight = eq2 and self.out_of_sight_only(context, d_robot)
        if out_of_sight:
            rows = self._of_classes(rows, self.config.relax_out_of_sight)
        if rows.size == 0:
            return None
        chosen, considered = choose(self, context, rows, d_robot)
        if chosen is None:
            return None
        relaxed_task = self._task_with(chosen)
        walked_then_m, allowed_m = self._allowance
        self._allowance = (context.walked_m, d_min + self.config.threshold_m)
        self.relaxed.append(chosen.region)
        self._relaxed_by_label.setdefault(chosen.label, []).append(chosen.region)
        self.decisions.append(
            RelaxationDecision(
                time_s=context.time_s,
                method=self.config.method,
                d_robot_m=d_robot,
                d_min_m=d_min,
                threshold_m=self.config.threshold_m,
                chosen=chosen,
                candidates=tuple(considered[:CANDIDATES_KEPT_IN_LOG]),
                candidate_count=int(rows.size),
                task_before=str(context.task),
                task_after=str(relaxed_task),
                trigger=("out of sight" if out_of_sight else "paper") if eq2 else "budget",
                walked_m=context.walked_m - walked_then_m,
                allowed_m=allowed_m,
            )
        )
        return relaxed_task

    def first_that_shortens(
        self, context: PlanContext, ranked: list[ScoredCandidate], d_robot_m: float, limit=None
    ) -> Candidate | None:
        """The best-ranked of the top ``limit`` candidates (``trial_candidates``) whose
        relaxation shortens the walk.

        A candidate the relaxed task's plan does not pass through is no use, and its grid
        path is not planned at all: on downtown 150 of 152 trials were such (the plan stayed
        the same), at 25 ms each.
        """
        x_m, y_m, state = _trial_place(self, context)
        tried = 0
        for scored in ranked:
            candidate = scored.candidate
            if self._known_useless(candidate.region, x_m, y_m, state):
                continue
            if tried == (self.trial_candidates if limit is None else limit):
                break
            tried += 1
            length_m = _planned_through_m(context, self._relaxed_with([candidate]), candidate, self)
            if length_m < d_robot_m - self.min_gain_m:
                return candidate
            self._useless[candidate.region] = (x_m, y_m, state)
        joint = [scored.candidate for scored in ranked[: self.trial_candidates]]
        return _first_on_joint_plan(self, context, joint, d_robot_m, (x_m, y_m, state))

    def _known_useless(self, region: str, x_m: float, y_m: float, state: tuple) -> bool:
        """Whether ``region`` was tried nearby in vain, with the same relaxations and the
        same regions priced (kerb waits: a crossing priced since may make it worth it)."""
        tried = self._useless.get(region)
        if tried is None:
            return False
        tried_x_m, tried_y_m, tried_state = tried
        if tried_state != state:
            return False
        return math.hypot(x_m - tried_x_m, y_m - tried_y_m) <= USEFULNESS_RADIUS_M

    def _task_with(self, candidate: Candidate) -> Formula:
        """The original task with the relaxed regions and ``candidate`` allowed.

        Rebuilt from the original each time (not rewritten step by step): the automaton's
        guards stay linear in the number of relaxed regions (see ``relax_regions``).
        """
        return relax_regions(self.original_task, self._relaxed_with([candidate]))

    def _relaxed_with(self, candidates: Iterable[Candidate]) -> dict[str, list[str]]:
        """{class: region names} of the regions relaxed so far and ``candidates``."""
        relaxed = {label: list(names) for label, names in self._relaxed_by_label.items()}
        for candidate in candidates:
            relaxed.setdefault(candidate.label, []).append(candidate.region)
        return relaxed

    def _candidate_table(self, region_map) -> tuple:
        """(candidates, names, centres, S_c) of every constrained region of a region map,
        one per instance (all pieces of a key, :attr:`Region.instance_name`).

        Built once per region map: the navigator keeps its RegionMap while no cell changes,
        so successive relaxations and trigger checks reuse it.
        """
        if self._table_of is not region_map:
            regions = region_map.regions
            candidates = [
                _instance_candidate([regions[i] for i in indices])
                for indices in region_map.indices_of_instance.values()
                if regions[indices[0]].class_name in self._classes
            ]
            names = np.array([c.region for c in candidates], dtype=object)
            centres = np.array([c.centre_xy_m for c in candidates], float).reshape(-1, 2)
            score = self.config.commonsense.score if self.config.uses_scores else None
            s_c = np.array([score(c.label) if score else 0.0 for c in candidates], float)
            self._table, self._table_of = (candidates, names, centres, s_c), region_map
        return self._table

    def _candidate_rows(self, region_map) -> np.ndarray:
        """Rows of the candidate table not relaxed yet, in region-map order."""
        names = self._candidate_table(region_map)[1]
        if not self.relaxed:
            return np.arange(names.size)
        return np.flatnonzero(~np.isin(names, np.array(self.relaxed, dtype=object)))

    def _frontier(self, context: PlanContext, rows: np.ndarray) -> np.ndarray:
        """The candidate rows on the frontier of what the agent can reach now
        (:func:`frontier_regions`)."""
        region_map = context.transition_system.region_map
        if rows.size == 0 or context.start_region not in region_map.index_of_name:
            return rows
        frontier = frontier_regions(context, self._classes, set(self.relaxed))
        names = self._candidate_table(region_map)[1]
        return rows[np.isin(names[rows], np.array(sorted(frontier), dtype=object))]

    def _of_classes(self, rows: np.ndarray, classes: tuple[str, ...]) -> np.ndarray:
        """The candidate rows whose class is one of ``classes``."""
        candidates = self._table[0]
        return rows[np.array([candidates[i].label in classes for i in rows], bool)]

    def _candidates(self, ts) -> Iterable[Candidate]:
        candidates = self._candidate_table(ts.region_map)[0]
        return [candidates[i] for i in self._candidate_rows(ts.region_map)]

    def candidate(self, row: int) -> Candidate:
        """The candidate in ``row`` of the current candidate table."""
        return self._table[0][row]

    def ranked(
        self, rows: np.ndarray, goal_xy_m: tuple[float, float], scoring: Scoring, every=False
    ) -> list[ScoredCandidate]:
        """The best few candidates of ``rows`` by ``scoring``, best first (enough for the log
        and the trials; ``every``: all of them)."""
        candidates, names, centres, s_c = self._table
        d_m, s_d, s_s, rank = score_arrays(
            centres[rows],
            s_c[rows],
            goal_xy_m,
            self.map_size_m,
            self._weight,
            scoring,
            self.config.manhattan_angle_rad,
        )
        # only the top k are ordered: by (-rank, region name), as sorting them all would
        keep = CANDIDATES_KEPT_IN_LOG + self.trial_candidates + len(self._useless)
        k = rows.size if every else min(keep, rows.size)
        cutoff = np.partition(rank, rows.size - k)[rows.size - k]
        top = np.flatnonzero(rank >= cutoff)
        top = top[np.lexsort((names[rows[top]], -rank[top]))][:k]
        considered = [
            ScoredCandidate(
                candidates[rows[i]],
                float(d_m[i]),
                float(s_d[i]),
                float(s_c[rows[i]]),
                float(s_s[i]),
                float(rank[i]),
            )
            for i in top
        ]
        return considered


def d_min_at_unseen_price_m(
    context: PlanContext, unseen_cost: float, axes_angle_rad: float
) -> float:
    """Eq. 2's ``d_min`` priced like ``d_robot``: the Manhattan distance to the goal with the
    straight line's unseen share at ``unseen_cost`` (the plain distance at 1)."""
    d_min = manhattan_m(context.agent_xy_m, context.goal_xy_m, axes_angle_rad)
    if unseen_cost == 1.0:
        return d_min
    smap = context.transition_system.region_map.semantic_map
    share = unseen_share_of_line(smap, context.agent_xy_m, context.goal_xy_m)
    return d_min * (1.0 + (unseen_cost - 1.0) * share)


def frontier_regions(context: PlanContext, classes, relaxed: set[str]) -> set[str]:
    """The constrained regions (of ``classes``, not in ``relaxed``) the agent could enter next.

    Walking from the agent's region through regions the task allows (unconstrained,
    relaxed, or not yet seen), the constrained regions met on the way are the ones the
    agent could enter next; a crosswalk it cannot get to is no use relaxing.
    """
    ts = context.transition_system
    regions = ts.region_map.regions
    index = ts.region_map.index_of_name[context.start_region]
    seen, stack, frontier = {index}, [index], set()
    while stack:
        neighbours, _ = ts.successor_indices(stack.pop())
        for j in neighbours:
            if j in seen:
                continue
            seen.add(j)
            region = regions[j]
            if region.class_name in classes and region.instance_name not in relaxed:
                frontier.add(region.instance_name)
            else:
                stack.append(j)
    return frontier


def _instance_candidate(pieces) -> Candidate:
    """The candidate for one instance's pieces, centred at their cells' centroid."""
    first = pieces[0]
    if len(pieces) == 1:
        return Candidate(first.instance_name, first.class_name, first.centre_xy_m)
    area_m2 = np.array([piece.area_m2 for piece in pieces])
    centres = np.array([piece.centre_xy_m for piece in pieces])
    x_m, y_m = (area_m2 @ centres) / area_m2.sum()
    return Candidate(first.instance_name, first.class_name, (float(x_m), float(y_m)))


def planned_distance_m(context: PlanContext) -> float:
    """``d_robot``: the length of the planned path to the goal, its unseen metres at their
    price (``CostMapConfig.unseen_cost``; 1: the plain length); inf when there is none."""
    if not context.plan.found or context.path is None or not context.path.found:
        return math.inf
    return float(context.path.priced_length_m)


def _trial_place(policy, context: PlanContext) -> tuple[float, float, tuple]:
    """Where and in what state a trial is made (x, y, (relaxations made, region prices)):
    a trial found useless is not repeated nearby in the same state."""
    x_m, y_m = context.agent_xy_m
    return x_m, y_m, (len(policy.relaxed), dict(context.transition_system.region_prices))


def _plan_from_here(policy, context: PlanContext, automaton, through_region=None):
    """The (plan, grid path) of a task's ``automaton`` from where the agent stands, as the
    navigator plans."""
    return plan_route(
        context.transition_system,
        automaton,
        context.start_region,
        context.agent_xy_m,
        context.goal_xy_m,
        policy.cost_map,
        through_region=through_region,
    )


def _planned_through_m(context: PlanContext, relaxed, candidate: Candidate, policy) -> float:
    """The priced length of the plan through ``candidate`` of the task with ``relaxed``
    ({class: region names}, ``candidate`` among them) allowed (inf: none)."""
    automaton = policy._automata.automaton(relaxed)
    _, path = _plan_from_here(policy, context, automaton, candidate.region)
    return path.priced_length_m if path is not None and path.found else math.inf


def _first_on_joint_plan(policy, context, candidates, d_robot_m, where) -> Candidate | None:
    """Of ``candidates`` (none of which shortens the walk alone), the first the plan passes
    through when all of them are relaxed together, if that plan shortens the walk; else
    None. A way that takes two relaxations (a junction's crosswalks, one after the other)
    opens one at a time so: on village's pair 2 at ``304649e`` each of a junction's
    crosswalks alone gave no plan, and the agent followed a plan across the unseen end of a
    main road instead, 400 m away from its goal."""
    x_m, y_m, state = where
    key = "together: " + " ".join(candidate.region for candidate in candidates)
    if len(candidates) < 2 or policy._known_useless(key, x_m, y_m, state):
        return None
    automaton = policy._automata.automaton(policy._relaxed_with(candidates))
    plan, path = _plan_from_here(policy, context, automaton)
    if path is not None and path.found and path.priced_length_m < d_robot_m - policy.min_gain_m:
        by_region = {candidate.region: candidate for candidate in candidates}
        for region in instances_on(context.transition_system, plan):
            if region in by_region:
                return by_region[region]
    policy._useless[key] = (x_m, y_m, state)
    return None


def first_on_free_plan(policy, context: PlanContext, rows: np.ndarray, d_robot_m: float):
    """The first region off limits on the plan that ignores the task's constraints (full
    relaxation's plan from here, roads at ``relaxed_road_cost`` as for every plan), if it
    is one of the candidate ``rows`` and that plan shortens the walk with its road metres
    at ``relaxed_road_cost`` (walking a street a third as long as the sidewalk way is no
    gain); else None.

    The last resort for a long detour that none of the best-ranked candidates shortens,
    alone or together: on village's known map at ``a1a031a`` six of the first 60 pairs
    planned sidewalk detours of 860-1430 m (1.9-4.7 times d_min) and walked them to the
    time limit, every road ranked below the frontier's many crosswalks, more than the
    trials get through before the agent has walked far enough to try the first again.
    Remembered like a single trial (not tried again nearby with nothing changed).
    """
    where = _trial_place(policy, context)
    key = "free plan"
    if policy._known_useless(key, *where):
        return None
    constrained = set(policy._classes)
    free_task = drop_constraints(policy.original_task, constrained)
    plan, path = _plan_from_here(policy, context, to_buchi(free_task))
    found = path is not None and path.found
    if found and _road_priced_m(path, policy) < d_robot_m - policy.min_gain_m:
        by_region = {c.region: c for c in (policy.candidate(int(row)) for row in rows)}
        relaxed, ts = set(policy.relaxed), context.transition_system
        for name, region in zip(plan.regions, instances_on(ts, plan), strict=True):
            if region in by_region:
                return by_region[region]
            if region not in relaxed and ts.props(name) & constrained:
                break  # the first region off limits is no candidate (out of sight)
    policy._useless[key] = where
    return None


def _road_priced_m(path, policy) -> float:
    """The path's priced length with each metre on road at the cost map's relaxed_road_cost."""
    return path.priced_length_m + (policy.cost_map.relaxed_road_cost - 1.0) * path.road_m
