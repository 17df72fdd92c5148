"""The transition system: propositions, transitions, costs, goal."""

import math

import pytest

from rcr_sumo.errors import PlanningError
from rcr_sumo.regions.growing import grow_regions
from rcr_sumo.regions.transition_system import GOAL_PROP, build_transition_system
from tests.sim.towns import street_town


@pytest.fixture(scope="module")
def ts():
    return build_transition_system(grow_regions(street_town()), goal_xy_m=(55.0, 25.5))


def test_props_hold_class_name_and_goal(ts):
    goal = ts.region_at(55.0, 25.5)
    assert ts.goal_region == goal
    assert ts.props(goal) == frozenset({"sidewalk", goal, GOAL_PROP})
    start = ts.region_at(5.0, 16.5)
    assert ts.props(start) == frozenset({"sidewalk", start})


def test_every_region_has_a_free_self_loop(ts):
    for region in ts.regions:
        assert (region, 0.0) in ts.successors(region)


def test_transitions_are_symmetric_with_metric_costs(ts):
    regions = ts.region_map
    for region in ts.regions:
        for other, cost in ts.successors(region):
            assert (region, cost) in ts.successors(other)
            if other != region:
                a = regions.region(region).centre_xy_m
                b = regions.region(other).centre_xy_m
                assert cost >= math.dist(a, b) - 1e-9


def test_networkx_view_matches(ts):
    graph = ts.graph
    assert set(graph.nodes) == set(ts.regions)
    for region in ts.regions:
        assert graph.nodes[region]["props"] == ts.props(region)
        assert graph.has_edge(region, region)


def test_goal_in_a_building_is_a_planning_error():
    with pytest.raises(PlanningError):
        build_transition_system(grow_regions(street_town()), goal_xy_m=(30.0, 5.0))


def test_extra_props_are_attached(ts):
    region_map = ts.region_map
    name = region_map.regions[0].name
    extended = build_transition_system(region_map, extra_props={name: {"shop"}})
    assert "shop" in extended.props(name)
    with pytest.raises(PlanningError):
        build_transition_system(region_map, extra_props={"nowhere_1": {"shop"}})
