"""The relaxation methods in scripted situations on the kinematic world (paper Fig. 6)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rcr_sumo.errors import ConfigError, InputError
from rcr_sumo.ltl import parse, to_buchi
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.navigator import NavigationStatus, Navigator, NavigatorConfig
from rcr_sumo.planning.global_path import CostMapConfig
from rcr_sumo.planning.route import plan_route
from rcr_sumo.planning.task_policy import PlanContext
from rcr_sumo.regions.growing import grow_regions
from rcr_sumo.regions.transition_system import build_transition_system
from rcr_sumo.relaxation.config import RelaxationConfig
from rcr_sumo.relaxation.policies import RelaxationPolicy, constrained_classes
from rcr_sumo.relaxation.scores import unseen_share_of_line
from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.kinematic import KinematicWorld
from rcr_sumo.sim.perception import SensorConfig
from tests.relaxation.towns import NORTH_Y_M, SOUTH_Y_M, street
from tests.sim.towns import _fill

SIDEWALKS_ONLY = parse("F goal & G(!road & !crosswalk & !grass)")
FULL_VIEW = NavigatorConfig(sensor=SensorConfig(full=True))


def _run(smap, start_xy, goal_xy, method="reactive", config=FULL_VIEW, max_steps=2500, **relax):
    policy = RelaxationPolicy(
        RelaxationConfig(method=method, **relax), SIDEWALKS_ONLY, max(smap.size_m), config.cost_map
    )
    world = KinematicWorld(smap, Pose(start_xy[0], start_xy[1], 0.0))
    navigator = Navigator(world, policy.initial_task(), goal_xy, config, policy=policy)
    result = navigator.run(max_steps)
    return world, policy, result


def _relaxed_labels(policy):
    return [decision.chosen.label for decision in policy.decisions]


# The goal across the street, 43 m east; a crosswalk 40 m east of the start.
CROSSWALK_AHEAD = [(Label.CROSSWALK, 40.0, 44.0)]
START = (2.0, SOUTH_Y_M)
GOAL_ACROSS = (45.0, NORTH_Y_M)


def test_reactive_relaxes_the_crosswalk_never_the_road():
    world, policy, result = _run(street(100, CROSSWALK_AHEAD), START, GOAL_ACROSS)
    assert result.status is NavigationStatus.REACHED
    assert _relaxed_labels(policy) == ["crosswalk"]
    visited = set(world.visited_labels)
    assert Label.CROSSWALK in visited
    assert Label.ROAD not in visited and Label.GRASS not in visited
    first = policy.decisions[0]
    assert math.isinf(first.d_robot_m)  # no plan at all under "sidewalks only"
    assert first.d_min_m == pytest.approx(abs(45 - 2) + abs(NORTH_Y_M - SOUTH_Y_M), abs=0.5)
    assert first.candidates[0].candidate == first.chosen  # best first
    assert {c.candidate.label for c in first.candidates} >= {"road", "crosswalk"}


def test_zero_never_relaxes_and_fails():
    world, policy, result = _run(street(100, CROSSWALK_AHEAD), START, GOAL_ACROSS, "zero")
    assert result.status is NavigationStatus.NO_PLAN
    assert policy.decisions == []
    assert set(world.visited_labels) == {Label.SIDEWALK}


def test_full_drops_every_constraint_and_walks_straight_over_the_road():
    world, policy, result = _run(street(100, CROSSWALK_AHEAD), START, GOAL_ACROSS, "full")
    assert result.status is NavigationStatus.REACHED
    assert policy.initial_task() == parse("F goal")
    assert policy.decisions == []
    assert Label.ROAD in set(world.visited_labels)


def test_distance_only_takes_the_road():
    world, policy, result = _run(street(100, CROSSWALK_AHEAD), START, GOAL_ACROSS, "distance-only")
    assert result.status is NavigationStatus.REACHED
    assert _relaxed_labels(policy)[0] == "road"
    assert Label.ROAD in set(world.visited_labels)


def test_only_without_crosswalk_and_lawn_is_a_road_relaxed():
    world, policy, result = _run(street(100, []), START, GOAL_ACROSS)
    assert result.status is NavigationStatus.REACHED
    assert _relaxed_labels(policy) == ["road"]
    decision = policy.decisions[0]
    roads = [c for c in decision.candidates if c.candidate.label == "road"]
    # The stretch of road nearest the goal, and only a stretch: the street has several.
    assert len(roads) > 1
    assert decision.chosen == min(roads, key=lambda c: c.d_constraint_m).candidate
    assert Label.ROAD in set(world.visited_labels)


def test_a_relaxed_road_is_crossed_the_short_way_unless_roads_are_allowed():
    # the goal across the street, 43 m east, no crosswalk: reactive relaxes the road
    def road_m(method, relaxed_road_cost):
        cost_map = CostMapConfig(relaxed_road_cost=relaxed_road_cost)
        config = NavigatorConfig(sensor=SensorConfig(full=True), cost_map=cost_map)
        world, _, result = _run(street(100, []), START, GOAL_ACROSS, method, config=config)
        assert result.status is NavigationStatus.REACHED
        steps_on_road = sum(label == Label.ROAD for label in world.visited_labels)
        return steps_on_road * world.config.dt_s * config.dwa.max_speed_mps  # at most

    priced, plain = road_m("reactive", 3.0), road_m("reactive", 1.0)
    assert priced < 10.0 < 20.0 < plain  # across the 6 m street, not along it to the goal
    assert road_m("full", 3.0) == road_m("full", 1.0)  # a task that allows roads: unpriced


def _two_streets_town() -> SemanticMap:
    """Two streets (y [8, 14) and [17, 23)) between three sidewalks, a crosswalk on each
    (x [20, 24) and [30, 34)); the middle sidewalk ends at a wall at x = 100, the outer
    two meet on a plaza beyond the streets' end (x >= 108)."""
    labels = np.full((60, 240), Label.BUILDING, np.uint8)
    segments = np.full((60, 240), -1, np.int32)
    for segment, (label, x0, x1, y0, y1) in enumerate(
        [
            (Label.SIDEWALK, 0, 120, 5, 8),
            (Label.ROAD, 0, 20, 8, 14),
            (Label.CROSSWALK, 20, 24, 8, 14),
            (Label.ROAD, 24, 108, 8, 14),
            (Label.SIDEWALK, 0, 100, 14, 17),
            (Label.ROAD, 0, 30, 17, 23),
            (Label.CROSSWALK, 30, 34, 17, 23),
            (Label.ROAD, 34, 108, 17, 23),
            (Label.SIDEWALK, 0, 120, 23, 26),
            (Label.SIDEWALK, 108, 120, 8, 23),
        ]
    ):
        _fill(labels, segments, label, segment, x0, x1, y0, y1)
    return SemanticMap(labels, 0.5, (0.0, 0.0), {"net": "two streets"}, segments)


def test_a_way_over_two_crosswalks_opens_one_relaxation_at_a_time():
    # From the south sidewalk to the north one: round by the plaza 219 m, over both
    # crosswalks 60 m. Neither crosswalk alone shortens the walk (the middle sidewalk ends
    # at a wall), both together do: the first on that plan is relaxed, then the second.
    world, policy, result = _run(_two_streets_town(), (5.0, 6.5), (10.0, 24.5))
    assert result.status is NavigationStatus.REACHED
    assert [d.chosen.centre_xy_m[0] for d in policy.decisions] == pytest.approx([22.0, 32.0])
    assert not math.isinf(policy.decisions[0].d_robot_m)  # the plaza's way was a plan
    assert Label.ROAD not in set(world.visited_labels)
    assert len(world.visited_labels) * world.config.dt_s < 120.0  # not round the plaza


def _detour_town() -> SemanticMap:
    """``street(200, [])`` (road y [18, 24), no crosswalk) whose two sidewalks meet on a
    plaza at its east end (x >= 190), and a side street to the south (road y [9, 15)) with
    40 crosswalks (x 8-187) that each lead to a walled-in pocket of sidewalk."""
    smap = street(200, [])
    labels, segments = smap.labels.copy(), smap.segments.copy()
    segment = int(segments.max()) + 1
    _fill(labels, segments, Label.SIDEWALK, segment, 190, 200, 18, 24)
    x = 0.0
    for x0 in np.arange(8.0, 188.0, 4.5):
        _fill(labels, segments, Label.ROAD, segment + 1, x, x0, 9, 15)
        _fill(labels, segments, Label.CROSSWALK, segment + 2, x0, x0 + 3, 9, 15)
        _fill(labels, segments, Label.SIDEWALK, segment + 3, x0, x0 + 3, 6, 9)
        segment, x = segment + 3, x0 + 3
    _fill(labels, segments, Label.ROAD, segment + 1, x, 200, 9, 15)
    return SemanticMap(labels, smap.resolution_m, (0.0, 0.0), {"net": "detour"}, segments)


@pytest.mark.parametrize("ratio", [1.5, math.inf])
def test_a_long_detour_no_ranked_candidate_shortens_opens_by_the_free_plan(ratio):
    # The goal across the street from the start; the only sidewalk way is round the plaza
    # (about 380 m). Eq. 5's w at 0.5 weighs a metre as little as the paper's w does on a
    # 1.5 km town (village): every crosswalk ranks above every road, and the 40 crosswalks
    # lead nowhere, more than the trials get through (5 a check) before the agent has
    # walked far enough to try the first ones again. With the last resort the road is
    # relaxed at once and crossed; without it, the detour stands.
    world, policy, result = _run(
        _detour_town(), (3.0, SOUTH_Y_M), (6.0, NORTH_Y_M), max_steps=4000,
        long_detour_ratio=ratio, weight=0.5,
    )
    assert result.status is NavigationStatus.REACHED
    if ratio == math.inf:
        assert policy.decisions == [] and Label.ROAD not in set(world.visited_labels)
        assert result.time_s > 250.0
    else:
        assert _relaxed_labels(policy) == ["road"]
        ranked = policy.decisions[0].candidates
        assert {c.candidate.label for c in ranked} == {"crosswalk"}  # the road ranked below
        assert result.time_s < 20.0


def test_the_free_plan_counts_its_road_metres_at_the_relaxed_road_cost():
    # The same detour, the road priced so that its 6 m across cost more than the plaza's
    # 380 m (70 x 6 = 420 m): the free plan is no gain, and the detour stands.
    config = NavigatorConfig(
        sensor=SensorConfig(full=True), cost_map=CostMapConfig(relaxed_road_cost=70.0)
    )
    world, policy, result = _run(
        _detour_town(), (3.0, SOUTH_Y_M), (6.0, NORTH_Y_M), config=config, max_steps=4000,
        weight=0.5,
    )
    assert result.status is NavigationStatus.REACHED
    assert policy.decisions == [] and Label.ROAD not in set(world.visited_labels)


# A lawn crosses the street next to the goal; a crosswalk either far away or close by.
LAWN = (Label.GRASS, 110.0, 120.0)
GOAL_BY_LAWN = (116.0, NORTH_Y_M)
D_30 = {"weight": None, "grass_over_crosswalk_m": 30.0}


def test_reactive_prefers_the_lawn_to_a_crosswalk_beyond_d():
    far = street(140, [(Label.CROSSWALK, 20.0, 24.0), LAWN])
    world, policy, result = _run(far, START, GOAL_BY_LAWN, **D_30)
    assert result.status is NavigationStatus.REACHED
    assert _relaxed_labels(policy) == ["grass"]
    assert Label.CROSSWALK not in set(world.visited_labels)


def test_reactive_takes_a_crosswalk_within_d():
    near = street(140, [(Label.CROSSWALK, 96.0, 100.0), LAWN])  # 18 m farther than the lawn
    world, policy, result = _run(near, START, GOAL_BY_LAWN, **D_30)
    assert result.status is NavigationStatus.REACHED
    assert _relaxed_labels(policy) == ["crosswalk"]
    assert Label.GRASS not in set(world.visited_labels)


# Crosswalks that lead nowhere (to a walled-off sidewalk) and a lawn that leads to the goal.
def _useless_crosswalks_town():
    # twelve crosswalks, more than the candidates tried at once (trial_candidates, 5):
    # ranked by commonsense alone, the lawn is not among the first few tried until most
    # crosswalks have been relaxed
    pieces = [(Label.CROSSWALK, x, x + 4.0) for x in np.arange(8.0, 90.0, 7.0)]
    smap = street(180, [*pieces, (Label.GRASS, 160.0, 170.0)])
    labels = smap.labels.copy()
    # Buildings cut the north sidewalk at x = 100 m: the crosswalks' side never reaches the goal.
    labels[48:54, 200:204] = Label.BUILDING
    return smap.with_labels(labels, smap.segments)


def test_commonsense_only_fails_to_reach_a_far_goal_that_reactive_reaches():
    town = _useless_crosswalks_town()
    goal = (166.0, NORTH_Y_M)
    _, commonsense, failed = _run(town, START, goal, "commonsense-only", max_relaxations=5)
    assert failed.status is NavigationStatus.NO_PLAN
    assert _relaxed_labels(commonsense) == ["crosswalk"] * 5  # top score, no sense of distance
    world, reactive, reached = _run(town, START, goal, max_relaxations=5)
    assert reached.status is NavigationStatus.REACHED
    assert _relaxed_labels(reactive) == ["grass"]


def test_with_no_plan_a_crosswalk_that_leads_on_comes_before_a_better_scored_one():
    # A wall across the north sidewalk at x [138, 140); the goal just east of it. The
    # crosswalk whose centre is nearest the goal (x [132, 136)) lands west of the wall,
    # nowhere; the one 1 m further (x [147, 151)) lands on the goal's side.
    smap = street(180, [(Label.CROSSWALK, 132.0, 136.0), (Label.CROSSWALK, 147.0, 151.0)])
    labels = smap.labels.copy()
    labels[48:54, 276:280] = Label.BUILDING
    town, goal = smap.with_labels(labels, smap.segments), (141.0, NORTH_Y_M)
    # a threshold that lets the walk back from the far crosswalk (16 m) stand
    world, policy, result = _run(town, START, goal, threshold_m=20.0)
    assert result.status is NavigationStatus.REACHED
    assert len(policy.decisions) == 1  # relaxing the best-scored first took two
    first = policy.decisions[0]
    assert math.isinf(first.d_robot_m)
    best = first.candidates[0].candidate
    assert best.label == "crosswalk" and best.centre_xy_m[0] == pytest.approx(134.0)
    assert first.chosen.label == "crosswalk" and 147.0 <= first.chosen.centre_xy_m[0] <= 151.0
    assert Label.ROAD not in set(world.visited_labels)


def test_a_goal_on_an_island_between_roads_is_reached_once_crosswalks_open_no_way():
    # Twelve crosswalks at x [94, 148) of a 300 m street, and the goal on an island of
    # sidewalk in the road east of them, at x [150, 156): only a road leads there. After
    # five crosswalks in a row that gave no plan, every candidate is tried: the road
    # around the island is the first that gives one (before: nine crosswalks first).
    crosswalks = [(Label.CROSSWALK, x, x + 4.0) for x in 94.0 + 4.5 * np.arange(12)]
    smap = street(300, crosswalks)
    labels, segments = smap.labels.copy(), smap.segments.copy()
    labels[40:44, 300:312] = Label.SIDEWALK
    segments[40:44, 300:312] = segments.max() + 1
    town = smap.with_labels(labels, segments)
    world, policy, result = _run(town, START, (153.0, 21.0), max_relaxations=8)
    assert result.status is NavigationStatus.REACHED
    assert _relaxed_labels(policy) == ["crosswalk"] * 5 + ["road"]
    assert all(math.isinf(d.d_robot_m) for d in policy.decisions)


def test_a_goal_two_roads_away_is_reached_by_steering_for_it():
    # As above, but the sidewalks end at x = 150 and the road beyond is two regions, split
    # at x = 200 (and by region growing); the island (x [250, 256)) touches only the last,
    # which touches no sidewalk. No single relaxation gives a plan: after five crosswalks
    # in vain the candidate nearest the goal is relaxed, road after road, until one gives
    # a plan (before, crosswalks until a road outranked them: more than eight).
    crosswalks = [(Label.CROSSWALK, x, x + 4.0) for x in 94.0 + 4.5 * np.arange(12)]
    smap = street(300, crosswalks)
    labels, segments = smap.labels.copy(), smap.segments.copy()
    labels[30:36, 300:] = labels[48:54, 300:] = Label.BUILDING
    segments[30:36, 300:] = segments[48:54, 300:] = -1
    segments[36:48, 400:] = segments.max() + 1
    labels[40:44, 500:512] = Label.SIDEWALK
    segments[40:44, 500:512] = segments.max() + 1
    town = smap.with_labels(labels, segments)
    world, policy, result = _run(town, START, (253.0, 21.0), max_relaxations=8)
    assert result.status is NavigationStatus.REACHED
    labels = _relaxed_labels(policy)
    assert labels[:5] == ["crosswalk"] * 5 and set(labels[5:]) == {"road"}
    roads_x_m = [d.chosen.centre_xy_m[0] for d in policy.decisions[5:]]
    assert roads_x_m == sorted(roads_x_m) and roads_x_m[-1] > 200.0  # each nearer the goal


@pytest.mark.slow
def test_random_relaxes_reproducibly_by_seed():
    town = street(100, CROSSWALK_AHEAD)
    runs = [_run(town, START, GOAL_ACROSS, "random", seed=seed)[1] for seed in (1, 1, 2, 3, 4)]
    chosen = [[d.chosen.region for d in policy.decisions] for policy in runs]
    assert chosen[0] == chosen[1]
    assert len({tuple(c) for c in chosen[1:]}) > 1  # other seeds, other choices


def test_partial_sensing_finds_the_need_to_relax_on_the_way():
    # the paper's optimism: unseen ground is as good as a sidewalk
    optimist = CostMapConfig(unseen_cost=1.0)
    partial = NavigatorConfig(sensor=SensorConfig(range_m=12.0), cost_map=optimist)
    world, policy, result = _run(street(100, CROSSWALK_AHEAD), START, GOAL_ACROSS, config=partial)
    assert result.status is NavigationStatus.REACHED
    assert policy.decisions, "the agent must relax once it sees the street"
    first = policy.decisions[0]
    assert first.time_s > 0.0  # not at the start: unseen ground looked passable
    assert _relaxed_labels(policy) == ["crosswalk"]
    assert Label.ROAD not in set(world.visited_labels)


def test_a_relaxed_region_stays_relaxed_and_decisions_are_logged():
    _, policy, _ = _run(street(100, []), START, GOAL_ACROSS)
    record = policy.decisions[0].as_record()
    assert record["chosen_region"] == policy.relaxed[0]
    assert record["task_after"].count(policy.relaxed[0]) == 1
    assert sum(c["chosen"] for c in record["candidates"]) == 1
    assert len(set(policy.relaxed)) == len(policy.relaxed)


def test_constrained_classes_of_tasks():
    assert constrained_classes(SIDEWALKS_ONLY) == ("road", "crosswalk", "grass")
    assert constrained_classes(parse("F goal & G !road")) == ("road",)
    assert constrained_classes(parse("F(road & F goal)")) == ()


@pytest.mark.parametrize(
    ("settings", "message"),
    [
        ({"method": "sideways"}, "method = 'sideways': must be one of reactive, zero, full"),
        ({"threshold_m": -1.0}, "threshold_m = -1.0: must be a number >= 0"),
        ({"weight": 1.0, "grass_over_crosswalk_m": 30.0}, "left out when weight is given"),
        ({"max_relaxations": 0}, "max_relaxations = 0: must be an integer >= 1"),
        ({"seed": -1}, "seed = -1: must be an integer >= 0"),
    ],
)
def test_bad_relaxation_settings_fail_before_any_run(settings, message):
    with pytest.raises(ConfigError, match=message):
        RelaxationConfig(**settings)


def test_a_commonsense_source_without_a_needed_label_fails_at_load():
    from rcr_sumo.relaxation.commonsense import PaperScores

    with pytest.raises(InputError, match="no commonsense score for label 'road'"):
        RelaxationConfig(commonsense=PaperScores({"crosswalk": 0.59, "grass": 0.44}))


def test_the_trigger_and_the_distance_score_measure_along_the_configured_axes():
    world, policy, result = _run(
        street(100, CROSSWALK_AHEAD), START, GOAL_ACROSS, manhattan_angle_deg=30.0
    )
    assert result.status is NavigationStatus.REACHED
    first = policy.decisions[0]
    turned = math.radians(30.0)
    dx, dy = GOAL_ACROSS[0] - START[0], GOAL_ACROSS[1] - START[1]
    want = abs(dx * math.cos(turned) + dy * math.sin(turned)) + abs(
        dy * math.cos(turned) - dx * math.sin(turned)
    )
    assert first.d_min_m == pytest.approx(want, abs=0.5)  # the agent has barely moved
    for scored in first.candidates:
        centre = scored.candidate.centre_xy_m
        ex, ey = GOAL_ACROSS[0] - centre[0], GOAL_ACROSS[1] - centre[1]
        assert scored.d_constraint_m == pytest.approx(
            abs(ex * math.cos(turned) + ey * math.sin(turned))
            + abs(ey * math.cos(turned) - ex * math.sin(turned))
        )
    with pytest.raises(ConfigError, match="manhattan_angle_deg = nan: must be a finite"):
        RelaxationConfig(manhattan_angle_deg=math.nan)


# --- the budget trigger: a walk that turns out long --------------------------------------
def _context_over_an_unseen_gap(walked_m: float):
    """The agent at the start of a street whose road it has seen but for x [46, 50): the
    sidewalk-only plan crosses there (58 m, within Eq. 2's 52 + 10 m), past the crosswalk
    at x [40, 44) it may not use."""
    truth = street(100, CROSSWALK_AHEAD)
    known = np.ones(truth.shape, bool)
    rows, cols = np.indices(truth.shape)
    x_m, y_m = truth.cell_centre(rows, cols)
    known[(x_m >= 46.0) & (x_m < 50.0) & (y_m >= 18.0) & (y_m < 24.0)] = False
    labels = np.where(known, truth.labels, Label.UNKNOWN).astype(np.uint8)
    partial = truth.with_labels(labels, np.where(known, truth.segments, -1))
    ts = build_transition_system(grow_regions(partial, known=known), goal_xy_m=GOAL_ACROSS)
    start = ts.region_at(*START)
    plan, path = plan_route(
        ts, to_buchi(SIDEWALKS_ONLY), start, START, GOAL_ACROSS, CostMapConfig()
    )
    assert plan.found and path.found
    return PlanContext(SIDEWALKS_ONLY, plan, ts, start, path, START, GOAL_ACROSS, 1.0, walked_m)


@pytest.mark.parametrize("trigger", ["paper", "budget"])
def test_the_budget_trigger_sees_a_walk_grown_long_that_eq2_does_not(trigger):
    policy = RelaxationPolicy(RelaxationConfig(trigger=trigger), SIDEWALKS_ONLY, 100.0)
    first = _context_over_an_unseen_gap(walked_m=0.0)
    d_min = abs(GOAL_ACROSS[0] - START[0]) + abs(GOAL_ACROSS[1] - START[1])
    assert d_min < first.path.length_m <= d_min + policy.config.threshold_m  # Eq. 2 quiet
    assert policy.revise(first) is None  # the allowance: d_min + 10 m, from here
    # 20 m walked (away and back, say) with the same walk left: 20 + 58 m > 62 m
    later = _context_over_an_unseen_gap(walked_m=20.0)
    revised = policy.revise(later)
    if trigger == "paper":
        assert revised is None and not policy.decisions
        return
    (decision,) = policy.decisions
    assert decision.trigger == "budget" and decision.chosen.label == "crosswalk"
    assert decision.walked_m == pytest.approx(20.0)
    assert decision.allowed_m == pytest.approx(d_min + policy.config.threshold_m)
    assert decision.as_record()["trigger"] == "budget"
    # the allowance starts again from the relaxation: the same walk left is within it
    assert policy.over_budget(later.path.length_m, walked_m=20.0) is False


def test_an_unknown_trigger_is_refused():
    with pytest.raises(ConfigError, match="trigger"):
        RelaxationConfig(trigger="eq3")


# --- d_min at the plan's price: the unknown every way to the goal crosses ----------------
def _context_goal_out_of_sight(unseen_cost: float):
    """The agent at the start of the street, everything from x = 30 m on unseen: the goal
    across the street and the crosswalk before it are out of sight, and the sidewalk-only
    plan crosses the street somewhere in the unseen part."""
    truth = street(100, CROSSWALK_AHEAD)
    rows, cols = np.indices(truth.shape)
    x_m, _ = truth.cell_centre(rows, cols)
    known = x_m < 30.0
    labels = np.where(known, truth.labels, Label.UNKNOWN).astype(np.uint8)
    partial = truth.with_labels(labels, np.where(known, truth.segments, -1))
    ts = build_transition_system(
        grow_regions(partial, known=known), goal_xy_m=GOAL_ACROSS, unseen_cost=unseen_cost
    )
    start = ts.region_at(*START)
    cost_map = CostMapConfig(unseen_cost=unseen_cost)
    plan, path = plan_route(ts, to_buchi(SIDEWALKS_ONLY), start, START, GOAL_ACROSS, cost_map)
    assert plan.found and path.found and path.unseen_m > 10.0
    context = PlanContext(SIDEWALKS_ONLY, plan, ts, start, path, START, GOAL_ACROSS, 1.0)
    return context, cost_map


def test_unseen_share_of_a_line_counts_the_unknown_cells_along_it():
    context, _ = _context_goal_out_of_sight(1.0)
    smap = context.transition_system.region_map.semantic_map
    assert unseen_share_of_line(smap, (2.0, 16.5), (58.0, 16.5)) == pytest.approx(0.5, abs=0.02)
    assert unseen_share_of_line(smap, (2.0, 16.5), (28.0, 25.5)) == 0.0
    assert unseen_share_of_line(smap, (40.0, 16.5), (60.0, 25.5)) == 1.0
    assert unseen_share_of_line(smap, (2.0, 16.5), (2.1, 16.5)) == 0.0  # under a cell


@pytest.mark.parametrize("out_of_sight", [("crosswalk", "grass"), ("crosswalk", "grass", "road")])
def test_a_goal_out_of_sight_relaxes_no_road_for_the_unseen_ground_alone(out_of_sight):
    # At unseen_cost 2 the plan through the unseen part is priced over Eq. 2's plain
    # allowance, where the only candidates in sight are road: on the grid's SUMO episode the
    # street was then crossed on the road before the crosswalk 40 m on was even seen. With
    # d_min priced like d_robot (the line's unseen share at the same price) Eq. 2 would be
    # quiet: the length is the unknown's, and only crosswalks and lawns may be relaxed.
    context, cost_map = _context_goal_out_of_sight(2.0)
    config = RelaxationConfig(method="random", relax_out_of_sight=out_of_sight)
    policy = RelaxationPolicy(config, SIDEWALKS_ONLY, 100.0, cost_map)
    plain_d_min = abs(GOAL_ACROSS[0] - START[0]) + abs(GOAL_ACROSS[1] - START[1])
    share = unseen_share_of_line(
        context.transition_system.region_map.semantic_map, START, GOAL_ACROSS
    )
    assert 0.2 < share < 0.5
    assert policy.priced_d_min_m(context) == pytest.approx(plain_d_min * (1.0 + share))
    d_robot = context.path.priced_length_m
    assert plain_d_min + 10.0 < d_robot < plain_d_min * (1.0 + share) + 10.0
    assert policy.out_of_sight_only(context, d_robot)
    revised = policy.revise(context)
    if "road" in out_of_sight:  # Eq. 2 alone: the random method relaxes the road in sight
        (decision,) = policy.decisions
        assert revised is not None and decision.chosen.label == "road"
        assert decision.trigger == "out of sight"
    else:
        assert revised is None and not policy.decisions


def test_the_priced_d_min_is_the_papers_manhattan_distance_at_unseen_cost_1():
    context, cost_map = _context_goal_out_of_sight(1.0)
    policy = RelaxationPolicy(RelaxationConfig(), SIDEWALKS_ONLY, 100.0, cost_map)
    assert policy.priced_d_min_m(context) == abs(GOAL_ACROSS[0] - START[0]) + abs(
        GOAL_ACROSS[1] - START[1]
    )
    assert not policy.out_of_sight_only(context, math.inf)


def test_an_unknown_class_to_relax_out_of_sight_is_refused():
    with pytest.raises(ConfigError, match="relax_out_of_sight"):
        RelaxationConfig(relax_out_of_sight=("crosswalk", "lava"))


def test_a_crossing_priced_by_its_wait_makes_a_candidate_tried_in_vain_worth_trying_again():
    """A street that never clears at the crosswalk reactive relaxed first: once the wait
    has priced that crossing over the detour, the crosswalk 30 m on, tried in vain while
    the price was low, is tried again and relaxed (trials in vain are kept per agent place,
    relaxations and prices)."""
    from dataclasses import replace

    from tests.navigation.test_kerb_waits import car_stream

    town = street(100, [(Label.CROSSWALK, 40.0, 44.0), (Label.CROSSWALK, 70.0, 74.0)])
    crossing = replace(FULL_VIEW.crossing, reroute_after_s=15.0)
    config = replace(FULL_VIEW, crossing=crossing)
    policy = RelaxationPolicy(RelaxationConfig(), SIDEWALKS_ONLY, 100.0, config.cost_map)
    world = KinematicWorld(town, Pose(30.0, SOUTH_Y_M, 0.0), car_stream(58.0, count=40))
    navigator = Navigator(world, policy.initial_task(), GOAL_ACROSS, config, policy=policy)
    result = navigator.run(2500)
    assert result.status is NavigationStatus.REACHED
    near, far = (navigator.transition_system.region_at(x, 21.0) for x in (42.0, 72.0))
    assert policy.relaxed[:1] == [near] and far in policy.relaxed
    assert policy.decisions[-1].time_s > 15.0  # relaxed once the wait had priced the near one
    crossed = [
        p.x_m
        for p, label in zip(world.trace, world.visited_labels, strict=True)
        if label == Label.CROSSWALK
    ]
    assert crossed and min(crossed) >= 69.5
