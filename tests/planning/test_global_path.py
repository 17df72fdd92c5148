"""The global path: corridor, inflation, scipy Dijkstra, smoothing."""

import numpy as np
import pytest

from rcr_sumo.errors import ConfigError, PlanningError
from rcr_sumo.ltl import parse, to_buchi
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.planning.global_path import CostMapConfig, build_corridor, plan_global_path
from rcr_sumo.planning.task_plan import plan_task
from rcr_sumo.regions.growing import grow_regions
from rcr_sumo.regions.transition_system import build_transition_system
from tests.sim.towns import street_town


def _plan_and_path(task, start, goal):
    ts = build_transition_system(grow_regions(street_town()), goal_xy_m=goal)
    plan = plan_task(ts, to_buchi(parse(task)), ts.region_at(*start))
    assert plan.found, plan.reason
    path = plan_global_path(ts, plan.waypoints, plan.all_regions, start, goal)
    return ts, plan, path


def _labels_along(smap, xy, step_m=0.05):
    """Labels under a polyline, sampled finely."""
    points = []
    for a, b in zip(xy[:-1], xy[1:], strict=True):
        n = max(2, int(np.hypot(*(b - a)) / step_m) + 1)
        t = np.linspace(0, 1, n)[:, None]
        points.append(a + t * (b - a))
    points = np.concatenate(points)
    return set(smap.label_at(points[:, 0], points[:, 1]).tolist())


def test_sidewalk_path_stays_on_sidewalk_and_reaches_the_goal():
    ts, _, path = _plan_and_path(
        "F goal & G(!road & !crosswalk & !grass)", (5.0, 16.5), (55.0, 16.5)
    )
    assert path.found
    smap = ts.region_map.semantic_map
    assert _labels_along(smap, path.raw_xy_m) == {Label.SIDEWALK}
    assert _labels_along(smap, path.smoothed_xy_m) == {Label.SIDEWALK}
    assert np.allclose(path.smoothed_xy_m[-1], path.raw_xy_m[-1])
    assert np.hypot(*(path.raw_xy_m[-1] - (55.0, 16.5))) <= 0.5
    assert len(path.smoothed_xy_m) < len(path.raw_xy_m)  # shortcutting did something
    assert path.length_m == pytest.approx(50.0, abs=1.0)


def test_raw_path_is_eight_connected():
    _, _, path = _plan_and_path("F goal & G(!road & !grass)", (5.0, 16.5), (55.0, 25.5))
    steps = np.hypot(*np.diff(path.raw_xy_m, axis=0).T)
    assert np.all(steps <= 0.5 * np.sqrt(2) + 1e-9)


def test_crossing_path_uses_the_crosswalk_not_the_road():
    ts, _, path = _plan_and_path("F goal & G(!road & !grass)", (5.0, 16.5), (55.0, 25.5))
    labels = _labels_along(ts.region_map.semantic_map, path.smoothed_xy_m)
    assert Label.CROSSWALK in labels
    assert Label.ROAD not in labels and Label.GRASS not in labels


def test_sequence_plan_path_passes_its_waypoints_in_order():
    ts = build_transition_system(grow_regions(street_town()), goal_xy_m=(5.0, 25.5))
    crosswalk = next(r for r in ts.region_map.regions if r.label is Label.CROSSWALK)
    plan = plan_task(
        ts, to_buchi(parse(f"F({crosswalk.name} & F goal) & G !road")), ts.region_at(5, 16.5)
    )
    path = plan_global_path(ts, plan.waypoints, plan.all_regions, (5.0, 16.5), (5.0, 25.5))
    assert path.found
    on_crosswalk = ts.region_map.semantic_map.label_at(*path.raw_xy_m.T) == Label.CROSSWALK
    assert on_crosswalk.any()


def test_inflation_keeps_the_path_off_the_edges_where_there_is_room():
    labels = np.full((40, 80), Label.BUILDING, np.uint8)
    labels[5:35, :] = Label.SIDEWALK  # a 15 m wide strip
    ts = build_transition_system(
        grow_regions(SemanticMap(labels, 0.5, (0.0, 0.0))), goal_xy_m=(38.0, 2.9)
    )
    start = (1.0, 2.9)  # right at the southern edge
    plan = plan_task(ts, to_buchi(parse("F goal")), ts.region_at(*start))
    config = CostMapConfig(robot_radius_m=0.6)
    path = plan_global_path(ts, plan.waypoints, plan.all_regions, start, (38.0, 2.9), config)
    middle = path.raw_xy_m[len(path.raw_xy_m) // 2]
    assert middle[1] >= 2.5 + 0.6  # at least a radius away from the building edge at y = 2.5
    corridor = path.corridor
    assert corridor.cost_at(20.0, 2.75) > corridor.cost_at(20.0, 8.0) == 1.0
    assert corridor.blocked_at(20.0, 1.0) and not corridor.blocked_at(20.0, 8.0)


def test_start_far_outside_the_corridor_is_no_path():
    ts = build_transition_system(grow_regions(street_town()), goal_xy_m=(55.0, 16.5))
    plan = plan_task(ts, to_buchi(parse("F goal & G !road")), ts.region_at(5.0, 16.5))
    path = plan_global_path(ts, plan.waypoints, plan.all_regions, (5.0, 35.0), (55.0, 16.5))
    assert not path.found and "not within" in path.reason


def test_config_and_empty_corridor_are_validated():
    with pytest.raises(ConfigError, match="robot_radius_m = 0.0: must be a positive number"):
        CostMapConfig(robot_radius_m=0.0)
    with pytest.raises(PlanningError):
        build_corridor(grow_regions(street_town()), [], CostMapConfig())


def _square_with_an_unseen_middle():
    """A 40 m x 20 m sidewalk (buildings round it) whose middle 10 m x 12 m the agent has
    not seen: its labels are UNKNOWN there, and ``known`` is False."""
    labels = np.full((40, 80), Label.SIDEWALK, np.uint8)
    labels[0, :] = labels[-1, :] = labels[:, 0] = labels[:, -1] = Label.BUILDING
    known = np.ones(labels.shape, bool)
    known[8:32, 30:50] = False  # y [4, 16), x [15, 25)
    labels[~known] = Label.UNKNOWN
    regions = grow_regions(SemanticMap(labels, 0.5, (0.0, 0.0)), known=known)
    return regions, (2.0, 10.0), (38.0, 10.0)


@pytest.mark.parametrize("unseen_cost", [1.0, 3.0])
def test_unseen_ground_is_walked_through_at_its_price(unseen_cost):
    regions, start, goal = _square_with_an_unseen_middle()
    ts = build_transition_system(regions, goal_xy_m=goal, unseen_cost=unseen_cost)
    every_region = [r.name for r in regions.regions]
    config = CostMapConfig(unseen_cost=unseen_cost)
    plan = plan_task(ts, to_buchi(parse("F goal")), ts.region_at(*start))
    path = plan_global_path(ts, plan.waypoints, every_region, start, goal, config)
    assert path.found
    if unseen_cost == 1.0:
        # straight on, 10 m of it over the unseen middle, priced as it is
        assert path.length_m == pytest.approx(36.0, abs=0.5)
        assert path.unseen_m == pytest.approx(10.0, abs=0.5)
        assert path.priced_length_m == path.length_m
    else:
        # round the unseen middle: longer, but cheaper than 10 m at three times the price
        assert path.unseen_m == 0.0
        assert 36.5 < path.length_m < 36.0 + 2 * 10.0
        assert path.priced_length_m == path.length_m


def test_the_priced_length_counts_each_unseen_metre_at_its_cost():
    regions, start, goal = _square_with_an_unseen_middle()
    ts = build_transition_system(regions, goal_xy_m=goal)
    # a corridor of the unseen middle and the sidewalk, the way straight through it only
    names = [r.name for r in regions.regions]
    priced = CostMapConfig(unseen_cost=2.5)
    plan = plan_task(ts, to_buchi(parse("F goal")), ts.region_at(*start))
    path = plan_global_path(ts, plan.waypoints, names, start, goal, CostMapConfig())
    dear = plan_global_path(ts, plan.waypoints, names, start, goal, priced)
    assert dear.priced_length_m == pytest.approx(dear.length_m + 1.5 * dear.unseen_m)
    # the same path would have cost more at the higher price: the search avoided that
    assert dear.priced_length_m <= path.length_m + 1.5 * path.unseen_m + 1e-9


def test_unseen_cost_below_one_is_refused():
    with pytest.raises(ConfigError, match="unseen_cost = 0.5: must be a number >= 1"):
        CostMapConfig(unseen_cost=0.5)


def test_grid_graph_holds_each_step_once_with_its_mean_cost_and_no_cut_corner():
    """The CSR graph, built with numpy, against the edges listed one by one."""
    import math

    from rcr_sumo.planning.global_path import Corridor, _grid_graph

    rng = np.random.default_rng(5)
    allowed = rng.random((9, 11)) < 0.7
    cost = np.where(allowed, 1.0 + rng.random(allowed.shape), np.inf)
    corridor = Corridor(2, 3, allowed, cost, 0.5, (0.0, 0.0))
    graph, local_of_window, window_of_local = _grid_graph(corridor)
    assert [tuple(rc) for rc in window_of_local] == [tuple(rc) for rc in np.argwhere(allowed)]
    expected = {}
    for r, c in np.argwhere(allowed):
        for dr, dc in ((0, 1), (1, -1), (1, 0), (1, 1)):
            r2, c2 = r + dr, c + dc
            if not (0 <= r2 < 9 and 0 <= c2 < 11 and allowed[r2, c2]):
                continue
            if dr and dc and not (allowed[r2, c] and allowed[r, c2]):
                continue  # a diagonal between two blocked cells
            weight = 0.5 * math.hypot(dr, dc) * (cost[r, c] + cost[r2, c2]) / 2
            expected[(local_of_window[r, c], local_of_window[r2, c2])] = weight
    coo = graph.tocoo()
    got = {(int(i), int(j)): float(v) for i, j, v in zip(coo.row, coo.col, coo.data, strict=True)}
    assert got == expected
    assert graph.has_sorted_indices
