"""Crossings that do not clear: a long wait at a kerb prices the crossing, another way wins."""

from dataclasses import replace

import numpy as np
import pytest

from rcr_sumo.errors import ConfigError, PlanningError
from rcr_sumo.ltl import parse, to_buchi
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.navigation.kerb_waits import KerbWaits, crossing_regions
from rcr_sumo.navigator import NavigationStatus, Navigator, NavigatorConfig
from rcr_sumo.planning.crossing import (
    RED_SIGNAL,
    VEHICLE_APPROACHING,
    CrossingConfig,
    CrossingDecision,
    CrossingStretch,
)
from rcr_sumo.planning.global_path import CostMapConfig, plan_global_path
from rcr_sumo.planning.task_plan import corridor_regions, plan_task
from rcr_sumo.regions.growing import grow_regions
from rcr_sumo.regions.transition_system import build_transition_system
from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.kinematic import KinematicWorld, PathMover
from rcr_sumo.sim.perception import SensorConfig
from tests.sim.towns import RESOLUTION_M, street_town

CROSSWALKS_ALLOWED = "F goal & G(!road & !grass)"
NEAR_X_M, FAR_X_M = (28.0, 32.0), (48.0, 52.0)  # the two crosswalks' x ranges
START, GOAL = (20.0, 16.5), (30.0, 25.5)  # south of the near crosswalk, goal across it


def _two_crosswalks() -> SemanticMap:
    """``street_town`` with a second crosswalk 20 m east of the first (segment 6)."""
    town = street_town()
    labels, segments = town.labels.copy(), town.segments.copy()
    rows = slice(int(18 / RESOLUTION_M), int(24 / RESOLUTION_M))
    cols = slice(int(FAR_X_M[0] / RESOLUTION_M), int(FAR_X_M[1] / RESOLUTION_M))
    labels[rows, cols] = Label.CROSSWALK
    segments[rows, cols] = 6
    return SemanticMap(labels, RESOLUTION_M, (0.0, 0.0), {"net": "two_crosswalks"}, segments)


def _waiting_at(line_xy_m, reason=VEHICLE_APPROACHING) -> CrossingDecision:
    line = np.asarray(line_xy_m, float)
    length_m = float(np.sum(np.hypot(*np.diff(line, axis=0).T)))
    stretch = CrossingStretch(1.0, 1.0 + length_m, line, False, True, length_m)
    return CrossingDecision(True, reason, stretch)


NEAR_LINE = [(30.0, 18.25 + 0.5 * k) for k in range(12)]  # over the near crosswalk, 5.5 m


def test_the_regions_of_a_line_across_are_the_streets_road_and_crosswalk_regions_near_it():
    regions = grow_regions(_two_crosswalks())
    near = regions.region_at(30.0, 21.0).name
    west, east = regions.region_at(20.0, 21.0).name, regions.region_at(40.0, 21.0).name
    assert crossing_regions(regions, NEAR_LINE, 0.3) == [near]
    # the street within 15 m: the road on both sides, not the crosswalk 18 m on
    assert crossing_regions(regions, NEAR_LINE, 15.0) == sorted([near, west, east])
    # a line from the sidewalk over the road: the sidewalks are no part of the crossing
    over_road = [(10.0, 16.5), (10.0, 21.0), (10.0, 25.5)]
    assert crossing_regions(regions, over_road, 1.0) == [regions.region_at(10.0, 21.0).name]
    assert crossing_regions(regions, np.zeros((0, 2)), 15.0) == []


def test_a_crossing_is_priced_after_the_wait_and_again_as_it_grows():
    regions = grow_regions(_two_crosswalks())
    near = regions.region_at(30.0, 21.0).name
    config = CrossingConfig(reroute_after_s=30.0, waiting_price_m_per_s=1.0, priced_within_m=0.3)
    waits = KerbWaits(config)
    changes = []
    for step in range(901):  # 90 s at 0.1 s, waiting all the time
        if waits.note(step * 0.1, _waiting_at(NEAR_LINE), regions):
            changes.append(round(step * 0.1, 1))
    assert changes == [30.0, 60.0, 90.0]
    length_m = 5.5
    assert waits.prices[near] == pytest.approx(1.0 + 90.0 / length_m)
    assert waits.waited_s[near] == pytest.approx(90.0)
    assert list(waits.prices) == [near]


def test_only_the_steps_held_at_the_kerb_count_and_zero_turns_it_off():
    regions = grow_regions(_two_crosswalks())
    waits = KerbWaits(CrossingConfig(reroute_after_s=30.0))
    walking = CrossingDecision(False)
    for step in range(600):  # 60 s, held every other second only
        decision = _waiting_at(NEAR_LINE) if (step // 10) % 2 else walking
        waits.note(step * 0.1, decision, regions)
    near = regions.region_at(30.0, 21.0).name
    assert waits.waited_s[near] == pytest.approx(30.0, abs=0.2)
    # a red light alone does not count: it ends within a cycle; after a green that passed
    # unused (a vehicle held the agent through it), the reds count too
    red = KerbWaits(CrossingConfig(reroute_after_s=30.0))
    on_red = _waiting_at(NEAR_LINE, RED_SIGNAL)
    assert not any([red.note(k * 0.1, on_red, regions) for k in range(900)])
    held = [_waiting_at(NEAR_LINE)] * 20 + [on_red] * 300  # 2 s of a green, then the red
    changed = [red.note(90 + k * 0.1, d, regions) for k, d in enumerate(held)]
    # 30 s: the 2 s of green and the 28 s of red after (a step counts the 0.1 s before it)
    assert changed.index(True) == 299
    off = KerbWaits(CrossingConfig(reroute_after_s=0.0))
    assert not any(off.note(step * 0.1, _waiting_at(NEAR_LINE), regions) for step in range(3000))
    assert off.prices == {}


def test_waits_at_two_kerbs_with_a_crossing_between_do_not_add_up():
    """The legs of one junction crossed one after the other: two reds of 70 s are two waits,
    not one of 140 s (the street's regions near both lines are the same)."""
    regions = grow_regions(_two_crosswalks())
    waits = KerbWaits(CrossingConfig(reroute_after_s=120.0))
    across = CrossingStretch(0.0, 5.0, np.asarray(NEAR_LINE), True, True)
    on_street = CrossingDecision(False, "", across)
    steps = [_waiting_at(NEAR_LINE)] * 700 + [on_street] * 60 + [_waiting_at(NEAR_LINE)] * 700
    assert not any(waits.note(k * 0.1, d, regions) for k, d in enumerate(steps))
    assert waits.prices == {}
    # without the crossing between, the same waits price the street
    waits = KerbWaits(CrossingConfig(reroute_after_s=120.0))
    steps = [_waiting_at(NEAR_LINE)] * 2500
    assert sum([waits.note(k * 0.1, d, regions) for k, d in enumerate(steps)]) == 2
    learned = dict(waits.prices)  # priced at 120 s and 240 s
    # over the street, then held 130 s again: a price learned is never lowered
    steps = [on_street] * 10 + [_waiting_at(NEAR_LINE)] * 1300
    assert not any([waits.note(250 + k * 0.1, d, regions) for k, d in enumerate(steps)])
    assert waits.prices == learned


def test_a_negative_wait_setting_is_refused():
    with pytest.raises(ConfigError, match="reroute_after_s = -1"):
        CrossingConfig(reroute_after_s=-1.0)


def _plan(ts, start, goal):
    buchi = to_buchi(parse(CROSSWALKS_ALLOWED))
    plan = plan_task(ts, buchi, ts.region_at(*start))
    corridor = corridor_regions(ts, buchi, plan)
    return plan, plan_global_path(ts, plan.waypoints, corridor, start, goal, CostMapConfig())


def test_a_priced_crosswalk_loses_to_another_and_the_plan_counts_the_price():
    regions = grow_regions(_two_crosswalks())
    near = regions.region_at(30.0, 21.0).name
    # the far crosswalk, cut in two by the regions' 50 m tiling
    far = {regions.region_at(49.0, 21.0).name, regions.region_at(51.0, 21.0).name}
    plain = build_transition_system(regions, goal_xy_m=GOAL)
    plan, path = _plan(plain, START, GOAL)
    assert near in plan.regions and path.priced_length_m == pytest.approx(path.length_m)
    # priced a little: still the way, and its length counts the price of the metres in it
    mild = build_transition_system(regions, goal_xy_m=GOAL, region_prices={near: 2.0})
    plan, path = _plan(mild, START, GOAL)
    assert near in plan.regions
    on_crosswalk_m = path.priced_length_m - path.length_m
    assert 5.0 < on_crosswalk_m < 7.0  # ~6 m of crosswalk, each costing one metre more
    # priced at a long wait: the far crosswalk, 40 m of walk more, is cheaper
    dear = build_transition_system(regions, goal_xy_m=GOAL, region_prices={near: 20.0})
    plan, path = _plan(dear, START, GOAL)
    assert far & set(plan.regions) and near not in plan.regions
    xs = path.smoothed_xy_m[:, 0]
    assert xs.max() > FAR_X_M[0]
    # the transition system's weights price the region's half of each transition
    for other, weight in dear.successors(near):
        if other != near:
            assert weight > next(w for o, w in plain.successors(near) if o == other)


def test_a_price_below_one_is_refused_and_one_of_an_unknown_region_ignored():
    regions = grow_regions(_two_crosswalks())
    near = regions.region_at(30.0, 21.0).name
    with pytest.raises(PlanningError, match="must be a number >= 1"):
        build_transition_system(regions, region_prices={near: 0.5})
    ts = build_transition_system(regions, region_prices={"crosswalk_999999": 3.0})
    assert ts.region_prices == {}


def car_stream(end_x_m: float, count: int = 32, every_s: float = 3.0) -> list[PathMover]:
    """Cars every ``every_s`` along the street's lane from x = 0, each stopping at
    ``end_x_m``: the near crosswalk never has the gap a walk across needs (3 s between
    cars at 8 m/s), the far one beyond ``end_x_m`` has no car coming."""
    lane = ((0.0, 21.0), (end_x_m, 21.0))
    return [PathMover(f"car{k}", lane, 8.0, 4.5, 1.8, start_s=k * every_s) for k in range(count)]


def _walk(config: NavigatorConfig, max_steps: int):
    world = KinematicWorld(_two_crosswalks(), Pose(*START, 0.0), car_stream(45.0))
    navigator = Navigator(world, CROSSWALKS_ALLOWED, GOAL, config)
    reports = [navigator.step() for _ in range(max_steps)]
    return world, navigator, reports


FULL_MAP = NavigatorConfig(sensor=SensorConfig(full=True))


def test_a_street_that_never_clears_sends_the_agent_to_the_other_crosswalk():
    crossing = replace(FULL_MAP.crossing, reroute_after_s=20.0)
    world, _, reports = _walk(replace(FULL_MAP, crossing=crossing), 1800)
    statuses = [r.status for r in reports]
    assert NavigationStatus.REACHED in statuses
    reached = statuses.index(NavigationStatus.REACHED)
    held_s = sum(1 for r in reports[:reached] if r.waiting == VEHICLE_APPROACHING) * 0.1
    # it waited at the near kerb until the wait priced that crossing over the detour
    # (about 40 m there and back: one or two prices of 20 s), then went round
    assert 19.0 <= held_s <= 61.0
    crossed_at = [
        p.x_m
        for p, label in zip(world.trace, world.visited_labels, strict=True)
        if label == Label.CROSSWALK
    ]
    assert crossed_at and min(crossed_at) > FAR_X_M[0] - 0.5
    assert world.collisions == []


def test_without_the_price_the_agent_waits_at_the_kerb_to_the_end():
    crossing = replace(FULL_MAP.crossing, reroute_after_s=0.0)
    world, _, reports = _walk(replace(FULL_MAP, crossing=crossing), 900)  # while cars come
    assert reports[-1].status is NavigationStatus.RUNNING
    assert reports[-1].waiting == VEHICLE_APPROACHING
    assert Label.CROSSWALK not in world.visited_labels
    assert world.collisions == []
