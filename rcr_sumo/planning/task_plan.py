"""The task plan: a cheapest run of the product automaton TS x BA (Definition 3).

Product semantics, used everywhere in rcr-sumo:

- a run visits regions ``s0 s1 s2 ...`` (consecutive equal regions: the robot stayed) and
  reads the word ``L(s0) L(s1) L(s2) ...``; the first symbol is ``L(s0)``, the region the
  robot is in when it plans;
- the initial product states are ``(s0, q)`` for every Büchi edge ``q0 -[g]-> q`` with
  ``g(L(s0))`` (or, when the robot has already been moving, the Büchi states its run so far
  has reached, passed as ``start_states``);
- ``(s, q) -> (s', q')`` when ``s -> s'`` is a TS transition (the self-loop included) and a
  Büchi edge ``q -[g]-> q'`` has ``g(L(s'))``; it costs the transition's ``weight_m``;
- the plan is a cheapest path to an accepting product state ``(sF, qF)`` (``qF`` accepting)
  that lies on a cycle of the product: the lasso ``prefix . cycle^omega`` with
  ``prefix = s0 .. sF`` and ``cycle`` the regions after ``sF`` up to and including its return
  to ``sF``. For navigation tasks the cycle is ``[sF]``: the robot stays in the goal region.

The product is explored on the fly with Dijkstra (a binary heap over product states, which
are few: regions x Büchi states); guards are evaluated once per (Büchi state, projected
label), where the projection keeps only the propositions the automaton mentions.
"""

from __future__ import annotations

import heapq
import itertools
from collections.abc import Iterable
from dataclasses import dataclass

from rcr_sumo.ltl import BuchiAutomaton
from rcr_sumo.regions.transition_system import TransitionSystem

ProductState = tuple[str, int]


@dataclass(frozen=True)
class TaskPlan:
    """The outcome of a product search; ``found`` is False for "no plan" (with ``reason``)."""

    found: bool
    reason: str = ""
    states: tuple[ProductState, ...] = ()  # product states of the prefix, s0 first
    cycle_states: tuple[ProductState, ...] = ()  # after the last prefix state, back to it
    cost_m: float = float("inf")  # cost of the prefix
    cycle_cost_m: float = float("inf")
    expanded_states: int = 0

    @property
    def regions(self) -> tuple[str, ...]:
        """The prefix as a region sequence, stays collapsed."""
        return _collapse(s for s, _ in self.states)

    @property
    def cycle(self) -> tuple[str, ...]:
        return tuple(s for s, _ in self.cycle_states)

    @property
    def waypoints(self) -> tuple[str, ...]:
        """Regions the path must actually reach: where the Büchi state advances, and the end."""
        points = [
            s
            for (s, q), (_, q_prev) in zip(self.states[1:], self.states[:-1], strict=True)
            if q != q_prev
        ]
        if self.states and (not points or points[-1] != self.states[-1][0]):
            points.append(self.states[-1][0])
        return _collapse(points)

    @property
    def all_regions(self) -> frozenset[str]:
        return frozenset(self.regions) | frozenset(self.cycle)


class _Product:
    """On-the-fly product of a TS and a Büchi automaton over region *indices*.

    Guards are evaluated once per (Büchi state, projected label); a region's projected
    label keeps only the propositions the automaton mentions, so most regions share one.
    """

    def __init__(self, ts: TransitionSystem, buchi: BuchiAutomaton):
        self.ts = ts
        self.buchi = buchi
        self._regions = ts.region_map.regions
        mentioned = getattr(buchi, "propositions", None)
        self.symbols = ts.symbols(None if mentioned is None else frozenset(mentioned))
        self.targets_cache: dict[tuple[int, frozenset[str]], tuple[int, ...]] = {}

    def index(self, region: str) -> int:
        return self.ts.region_map.index_of_name[region]

    def buchi_targets(self, q: int, index: int) -> tuple[int, ...]:
        """Büchi states reachable from ``q`` on reading L(region ``index``)."""
        key = (q, self.symbols[index])
        targets = self.targets_cache.get(key)
        if targets is None:
            symbol = key[1]
            targets = tuple(
                dict.fromkeys(e.target for e in self.buchi.edges_from(q) if e.guard.holds(symbol))
            )
            self.targets_cache[key] = targets
        return targets

    def successors(self, state: tuple[int, int]):
        """((index, q), weight_m) pairs of the product's successors of ``state``."""
        index, q = state
        neighbours, weights = self.ts.successor_indices(index)
        out = []
        for next_index, weight in zip(neighbours, weights, strict=True):
            targets = self.targets_cache.get((q, self.symbols[next_index]))
            if targets is None:
                targets = self.buchi_targets(q, next_index)
            for next_q in targets:
                out.append(((next_index, next_q), weight))
        return out

    def named(self, states) -> tuple[ProductState, ...]:
        regions = self._regions
        return tuple((regions[i].name, q) for i, q in states)


def initial_buchi_states(
    ts: TransitionSystem, buchi: BuchiAutomaton, start_region: str
) -> frozenset[int]:
    """Büchi states after reading L(start_region) from the initial state."""
    product = _Product(ts, buchi)
    return frozenset(product.buchi_targets(buchi.initial, product.index(start_region)))


def advance_buchi_states(
    ts: TransitionSystem, buchi: BuchiAutomaton, states: Iterable[int], region: str
) -> frozenset[int]:
    """Büchi states after reading L(region) from any of ``states`` (the run entered ``region``)."""
    product = _Product(ts, buchi)
    index = product.index(region)
    return frozenset(t for q in states for t in product.buchi_targets(q, index))


def corridor_regions(ts: TransitionSystem, buchi: BuchiAutomaton, plan: TaskPlan) -> frozenset[str]:
    """The plan's regions plus their neighbours that the task lets the robot enter.

    The local planner needs room beside the plan's own regions (to dodge, to round a
    corner), but only where entering does not break the task: a neighbour counts if, from
    some Büchi state of the plan, reading its label keeps the run alive. For
    ``G(!road & ...)`` tasks that is every neighbouring sidewalk, never a road.
    """
    if not plan.found:
        return frozenset()
    product = _Product(ts, buchi)
    states = {q for _, q in plan.states} | {q for _, q in plan.cycle_states}
    index_of = ts.region_map.index_of_name
    regions = ts.region_map.regions
    allowed = set(plan.all_regions)
    for name in plan.all_regions:
        neighbours, _ = ts.successor_indices(index_of[name])
        for j in neighbours:
            if regions[j].name not in allowed and any(product.buchi_targets(q, j) for q in states):
                allowed.add(regions[j].name)
    return frozenset(allowed)


def plan_task(
    ts: TransitionSystem,
    buchi: BuchiAutomaton,
    start_region: str,
    start_states: Iterable[int] | None = None,
) -> TaskPlan:
    """A cheapest accepting lasso of TS x BA from ``start_region`` (see module docstring).

    ``start_states`` are the Büchi states the run has reached having read L(start_region)
    (default: the successors of ``buchi.initial`` on it).
    """
    if start_region not in ts:
        return TaskPlan(False, f"start region {start_region!r} is not in the transition system")
    product = _Product(ts, buchi)
    start = product.index(start_region)
    if start_states is None:
        starts = product.buchi_targets(buchi.initial, start)
    else:
        starts = tuple(start_states)
    if not starts:
        return TaskPlan(
            False,
            f"the start region {start_region} already violates the task "
            f"(L = {{{', '.join(sorted(ts.props(start_region)))}}})",
        )
    accepting = frozenset(buchi.accepting)
    best: dict[tuple[int, int], float] = {}
    parent: dict[tuple[int, int], tuple[int, int] | None] = {}
    reached_accepting = 0
    no_cycle: set[tuple[int, int]] = set()
    seeds = [(0.0, (start, q), None) for q in starts]
    for cost, state in _cheapest_first(product, seeds, best, parent):
        if state[1] in accepting and state not in no_cycle:
            reached_accepting += 1
            cycle = _cheapest_cycle(product, state)
            if cycle is not None:
                cycle_states, cycle_cost = cycle
                return TaskPlan(
                    True,
                    states=product.named(_unwind(parent, state)),
                    cycle_states=product.named(cycle_states),
                    cost_m=cost,
                    cycle_cost_m=cycle_cost,
                    expanded_states=len(best),
                )
            no_cycle.add(state)
    if reached_accepting:
        reason = (
            f"accepting states are reachable from {start_region}, but none lies on an "
            f"accepting cycle (the task cannot be kept up forever)"
        )
    else:
        reason = (
            f"no accepting state is reachable from {start_region} through regions the task "
            f"allows ({len(best)} product states explored)"
        )
    return TaskPlan(False, reason, expanded_states=len(best))


def _cheapest_cycle(product: _Product, anchor: tuple[int, int]):
    """The cheapest product cycle through ``anchor`` as (states after anchor .. anchor, cost)."""
    region, q = anchor
    if q in product.buchi_targets(q, region):  # staying put is a cycle of cost 0
        return ((anchor,), 0.0)
    best: dict[tuple[int, int], float] = {}
    parent: dict[tuple[int, int], tuple[int, int] | None] = {}
    seeds = [(w, s, None) for s, w in product.successors(anchor)]
    for cost, state in _cheapest_first(product, seeds, best, parent):
        if state == anchor:
            return _unwind(parent, state), cost
    return None


def _cheapest_first(product: _Product, seeds: Iterable[tuple], best: dict, parent: dict):
    """Dijkstra over the product from ``seeds`` ((cost, state, previous state) triples).

    Yields each state once, cheapest first, as ``(cost, state)``, having recorded its cost
    in ``best`` and its predecessor in ``parent``; a state's successors are queued only
    when the caller asks for the next one, so stopping early explores no further. Ties go
    to the state queued first.
    """
    tie = itertools.count()
    heap = [(cost, next(tie), state, previous) for cost, state, previous in seeds]
    heapq.heapify(heap)
    while heap:
        cost, _, state, previous = heapq.heappop(heap)
        if state in best:
            continue
        best[state] = cost
        parent[state] = previous
        yield cost, state
        for successor, weight in product.successors(state):
            if successor not in best:
                heapq.heappush(heap, (cost + weight, next(tie), successor, state))


def _unwind(parent: dict, state) -> tuple:
    path = []
    while state is not None:
        path.append(state)
        state = parent[state]
    return tuple(reversed(path))


def _collapse(items: Iterable[str]) -> tuple[str, ...]:
    out: list[str] = []
    for item in items:
        if not out or out[-1] != item:
            out.append(item)
    return tuple(out)
