"""The product-automaton plan: semantics, optimality against brute force, "no plan" reasons."""

import networkx as nx
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rcr_sumo.ltl import parse, to_buchi
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.planning.task_plan import initial_buchi_states, plan_task
from rcr_sumo.regions.growing import RegionConfig, grow_regions
from rcr_sumo.regions.transition_system import build_transition_system
from tests.sim.towns import street_town

SIDEWALK_ONLY = "F goal & G(!road & !crosswalk & !grass)"
PROPS = ("road", "sidewalk", "crosswalk", "grass", "goal")
WALKABLE = (Label.SIDEWALK, Label.CROSSWALK, Label.ROAD, Label.GRASS)


def _street_ts(goal_xy_m):
    return build_transition_system(grow_regions(street_town()), goal_xy_m=goal_xy_m)


def test_sidewalk_plan_stays_on_sidewalks_and_ends_in_the_goal():
    ts = _street_ts((55.0, 16.5))
    plan = plan_task(ts, to_buchi(parse(SIDEWALK_ONLY)), ts.region_at(5.0, 16.5))
    assert plan.found
    assert all(ts.region_map.region(r).label is Label.SIDEWALK for r in plan.regions)
    assert plan.regions[-1] == ts.goal_region
    assert plan.cycle == (ts.goal_region,)  # the robot stays in the goal region
    assert plan.cost_m > 0


def test_goal_across_the_road_has_no_sidewalk_plan_but_a_crosswalk_plan():
    ts = _street_ts((55.0, 25.5))
    start = ts.region_at(5.0, 16.5)
    none = plan_task(ts, to_buchi(parse(SIDEWALK_ONLY)), start)
    assert not none.found
    assert "no accepting state is reachable" in none.reason
    crossing = plan_task(ts, to_buchi(parse("F goal & G(!road & !grass)")), start)
    assert crossing.found
    labels = [ts.region_map.region(r).label for r in crossing.regions]
    assert Label.CROSSWALK in labels and Label.ROAD not in labels


def test_start_region_violating_the_task_is_explained():
    ts = _street_ts((55.0, 16.5))
    plan = plan_task(ts, to_buchi(parse(SIDEWALK_ONLY)), ts.region_at(10.0, 21.0))
    assert not plan.found and "already violates" in plan.reason


def test_unsatisfiable_task_reports_no_plan():
    ts = _street_ts((55.0, 16.5))
    plan = plan_task(ts, to_buchi(parse("F road & G !road")), ts.region_at(5.0, 16.5))
    assert not plan.found and plan.reason


def test_sequence_task_visits_waypoints_in_order():
    ts = _street_ts((55.0, 25.5))
    crosswalk = next(r.name for r in ts.region_map.regions if r.label is Label.CROSSWALK)
    task = parse(f"F({crosswalk} & F goal) & G !road")
    plan = plan_task(ts, to_buchi(task), ts.region_at(5.0, 16.5))
    assert plan.found
    assert plan.waypoints[-1] == ts.goal_region
    assert crosswalk in plan.regions
    assert plan.regions.index(crosswalk) < plan.regions.index(ts.goal_region)


# --- optimality against brute force ----------------------------------------------------


def _random_ts(seed: int):
    rng = np.random.default_rng(seed)
    labels = rng.choice(np.array(WALKABLE, np.uint8), size=(4, 5))
    smap = SemanticMap(labels, 1.0, (0.0, 0.0))
    region_map = grow_regions(smap, RegionConfig(tile_size_m=100.0))
    goal_region = region_map.regions[int(rng.integers(len(region_map.regions)))].name
    ts = build_transition_system(region_map, extra_props={goal_region: {"goal"}})
    start = region_map.regions[int(rng.integers(len(region_map.regions)))].name
    return ts, start


def _formulas():
    atoms = st.sampled_from(PROPS)

    def extend(inner):
        return st.one_of(
            inner.map(lambda f: f"!({f})"),
            inner.map(lambda f: f"F({f})"),
            inner.map(lambda f: f"G({f})"),
            inner.map(lambda f: f"X({f})"),
            st.tuples(inner, inner).map(lambda p: f"({p[0]}) & ({p[1]})"),
            st.tuples(inner, inner).map(lambda p: f"({p[0]}) | ({p[1]})"),
            st.tuples(inner, inner).map(lambda p: f"({p[0]}) U ({p[1]})"),
        )

    return st.recursive(atoms, extend, max_leaves=4)


def _explicit_product_optimum(ts, buchi, start):
    """Cheapest cost to an accepting product state on a cycle, via a fully built product."""
    graph = nx.DiGraph()
    states = [(s, q) for s in ts.regions for q in buchi.states]
    graph.add_nodes_from(states)
    for s, q in states:
        for s2, weight in ts.successors(s):
            for q2 in buchi.successors(q, ts.props(s2)):
                graph.add_edge((s, q), (s2, q2), weight=weight)
    sources = {(start, q) for q in buchi.successors(buchi.initial, ts.props(start))}
    if not sources:
        return None
    distance = nx.multi_source_dijkstra_path_length(graph, sources, weight="weight")
    on_cycle = set()
    for component in nx.strongly_connected_components(graph):
        if len(component) > 1:
            on_cycle |= component
    on_cycle |= {u for u, v in nx.selfloop_edges(graph)}
    costs = [
        d for state, d in distance.items() if state[1] in buchi.accepting and state in on_cycle
    ]
    return min(costs) if costs else None


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), formula=_formulas())
def test_plan_is_optimal_against_the_explicit_product(seed, formula):
    ts, start = _random_ts(seed)
    buchi = to_buchi(parse(formula))
    plan = plan_task(ts, buchi, start)
    expected = _explicit_product_optimum(ts, buchi, start)
    if expected is None:
        assert not plan.found
    else:
        assert plan.found
        assert plan.cost_m == pytest.approx(expected)
        # The plan is a genuine accepting lasso of the task.
        prefix = [ts.props(s) for s, _ in plan.states]
        cycle = [ts.props(s) for s, _ in plan.cycle_states]
        assert buchi.accepts_lasso(prefix, cycle)


def _walks(ts, start, length):
    """All region sequences of ``length`` transitions from ``start`` (stays included)."""
    walks = [((start,), 0.0)]
    for _ in range(length):
        walks = [(w + (s2,), c + weight) for w, c in walks for s2, weight in ts.successors(w[-1])]
    return walks


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), formula=_formulas())
def test_no_bounded_lasso_beats_the_plan(seed, formula):
    """Exhaustive lassos (prefix <= 3 moves, cycle <= 2 regions) checked with the BA alone."""
    ts, start = _random_ts(seed)
    buchi = to_buchi(parse(formula))
    plan = plan_task(ts, buchi, start)
    cheapest = None
    for length in range(4):
        for walk, cost in _walks(ts, start, length):
            last = walk[-1]
            cycles = [((last,), 0.0)] + [
                ((s2, last), 2 * w) for s2, w in ts.successors(last) if s2 != last
            ]
            for cycle, cycle_cost in cycles:
                prefix = [ts.props(s) for s in walk]
                if buchi.accepts_lasso(prefix, [ts.props(s) for s in cycle]):
                    total = cost + cycle_cost
                    cheapest = total if cheapest is None else min(cheapest, total)
    if cheapest is not None:
        assert plan.found
        assert plan.cost_m <= cheapest + 1e-9
    if not plan.found:
        assert cheapest is None


def test_initial_buchi_states_read_the_start_label():
    ts = _street_ts((55.0, 16.5))
    buchi = to_buchi(parse(SIDEWALK_ONLY))
    assert initial_buchi_states(ts, buchi, ts.region_at(5.0, 16.5))
    assert not initial_buchi_states(ts, buchi, ts.region_at(10.0, 21.0))


def test_search_explores_only_what_the_task_allows():
    ts = _street_ts((55.0, 16.5))
    plan = plan_task(ts, to_buchi(parse(SIDEWALK_ONLY)), ts.region_at(5.0, 16.5))
    assert plan.expanded_states <= 2 * sum(r.label is Label.SIDEWALK for r in ts.region_map.regions)
