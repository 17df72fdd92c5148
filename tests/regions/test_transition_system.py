"""The transition system: propositions, transitions, costs, goal."""

import math

import numpy as np
import pytest

from rcr_sumo.errors import PlanningError
from rcr_sumo.maps.semantic_map import Label, SemanticMap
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


def test_a_transition_weighs_its_half_in_an_unseen_region_at_the_unseen_cost():
    labels = np.full((20, 40), Label.SIDEWALK, np.uint8)
    known = np.ones(labels.shape, bool)
    known[:, 20:] = False  # the east half unseen
    labels[~known] = Label.UNKNOWN
    regions = grow_regions(SemanticMap(labels, 0.5, (0.0, 0.0)), known=known)
    plain = build_transition_system(regions).graph
    dear = build_transition_system(regions, unseen_cost=3.0).graph
    sidewalk = next(r for r in regions.regions if r.label == Label.SIDEWALK)
    unseen = next(r for r in regions.regions if r.label == Label.UNKNOWN)
    # centres 5 m either side of the boundary at x = 10
    assert plain.edges[sidewalk.name, unseen.name]["weight_m"] == pytest.approx(10.0)
    assert dear.edges[sidewalk.name, unseen.name]["weight_m"] == pytest.approx(5.0 + 3 * 5.0)
