"""The navigator end to end on the kinematic world: synthetic town, grid and village."""

import math
from collections import Counter
from dataclasses import replace

import numpy as np
import pytest
from scipy import ndimage

from rcr_sumo.errors import ConfigError
from rcr_sumo.ltl import parse
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.navigator import NavigationStatus, Navigator, NavigatorConfig
from rcr_sumo.planning.crossing import CrossingConfig
from rcr_sumo.planning.task_policy import PlanContext
from rcr_sumo.planning.vehicle_conflicts import box_distance_m
from rcr_sumo.regions.growing import split_instances
from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.kinematic import KinematicWorld, PathMover, ScriptedMover, ScriptedSignal
from rcr_sumo.sim.perception import SensorConfig
from tests.conftest import shipped_net_files
from tests.sim.towns import open_field, street_town

SIDEWALK_ONLY = "F goal & G(!road & !crosswalk & !grass)"
FORBIDDEN = {Label.ROAD, Label.CROSSWALK, Label.GRASS}
FULL = NavigatorConfig(sensor=SensorConfig(full=True))
PARTIAL = NavigatorConfig(sensor=SensorConfig(range_m=15.0))


def _navigate(smap, start_xy, goal_xy, task=SIDEWALK_ONLY, config=FULL, max_steps=3000, **kwargs):
    """Run a navigator to the end; ``kwargs``: ``policy``, ``ground_instances``."""
    world = KinematicWorld(smap, Pose(start_xy[0], start_xy[1], 0.0))
    navigator = Navigator(world, task, goal_xy, config, **kwargs)
    result = navigator.run(max_steps)
    return world, navigator, result


def _distance(world, goal_xy):
    pose = world.agent_pose()
    return float(np.hypot(pose.x_m - goal_xy[0], pose.y_m - goal_xy[1]))


@pytest.mark.parametrize("config", [FULL, PARTIAL], ids=["full", "partial"])
def test_street_town_goal_on_the_same_sidewalk_is_reached(config):
    world, _, result = _navigate(street_town(), (5.0, 16.5), (55.0, 16.5), config=config)
    assert result.status is NavigationStatus.REACHED
    assert _distance(world, (55.0, 16.5)) <= config.goal_tolerance_m + 0.1
    assert set(world.visited_labels) == {Label.SIDEWALK}
    assert world.collisions == []


@pytest.mark.parametrize("config", [FULL, PARTIAL], ids=["full", "partial"])
def test_street_town_goal_across_the_road_is_no_plan(config):
    world, _, result = _navigate(street_town(), (5.0, 16.5), (55.0, 25.5), config=config)
    assert result.status is NavigationStatus.NO_PLAN
    assert "no accepting state" in result.reason
    assert not FORBIDDEN & set(world.visited_labels)


def test_standing_obstacles_on_the_sidewalk_are_walked_around():
    movers = [
        ScriptedMover("bin", 25.0, 16.5, radius_m=0.5),
        ScriptedMover("walker", 45.0, 16.0, vx_mps=-0.8, radius_m=0.35),
    ]
    world = KinematicWorld(street_town(), Pose(5.0, 16.5, 0.0), movers)
    result = Navigator(world, SIDEWALK_ONLY, (55.0, 16.5), FULL).run(1500)
    assert result.status is NavigationStatus.REACHED
    assert world.collisions == []
    assert set(world.visited_labels) == {Label.SIDEWALK}


class _AllowCrosswalks:
    """A stand-in for the next issue's relaxation: on "no plan", allow every crosswalk."""

    def __init__(self):
        self.contexts: list[PlanContext] = []

    def revise(self, context: PlanContext):
        self.contexts.append(context)
        if context.plan.found:
            return None
        return context.task.substitute({"crosswalk": parse("false")})


def test_a_policy_can_change_the_task_and_the_navigator_replans():
    policy = _AllowCrosswalks()
    world, navigator, result = _navigate(
        street_town(), (5.0, 16.5), (55.0, 25.5), config=PARTIAL, policy=policy
    )
    assert result.status is NavigationStatus.REACHED
    assert len(result.tasks) == 2 and navigator.task == result.tasks[-1]
    labels = set(world.visited_labels)
    assert Label.CROSSWALK in labels and not {Label.ROAD, Label.GRASS} & labels
    assert any(not c.plan.found and c.path is None for c in policy.contexts)
    assert policy.contexts[-1].path.found


def test_set_task_forces_a_replan():
    world = KinematicWorld(street_town(), Pose(5.0, 16.5, 0.0))
    navigator = Navigator(world, SIDEWALK_ONLY, (55.0, 25.5), FULL)
    assert navigator.step().status is NavigationStatus.NO_PLAN
    navigator.set_task("F goal & G(!road & !grass)")
    report = navigator.step()
    assert report.replanned and report.status is NavigationStatus.RUNNING
    assert navigator.task_plan.found


# --- real towns (the lead's rasteriser) --------------------------------------------------


@pytest.fixture(scope="module")
def grid_map() -> SemanticMap:
    from rcr_sumo.maps.rasterise import rasterise_net

    return rasterise_net(shipped_net_files("grid"), resolution_m=0.5)


@pytest.fixture(scope="module")
def village_map() -> SemanticMap:
    from rcr_sumo.maps.rasterise import rasterise_net

    return rasterise_net(shipped_net_files("village"), resolution_m=0.5)


@pytest.fixture(scope="module")
def village_instances(village_map) -> SemanticMap:
    return split_instances(village_map)


def _nearest_cell_xy(smap, label, x_m, y_m):
    rows, cols = np.nonzero(smap.labels == label)
    xs, ys = smap.cell_centre(rows, cols)
    i = int(np.argmin((xs - x_m) ** 2 + (ys - y_m) ** 2))
    return float(xs[i]), float(ys[i])


def test_grid_sidewalk_goal_around_the_corner_is_reached(grid_map):
    # Block (0, 0) of the 100 m grid: from its southern sidewalk to its eastern one.
    start = _nearest_cell_xy(grid_map, Label.SIDEWALK, 50.0, 4.0)
    goal = _nearest_cell_xy(grid_map, Label.SIDEWALK, 96.0, 50.0)
    world, _, result = _navigate(grid_map, start, goal)
    assert result.status is NavigationStatus.REACHED, result.reason
    assert not FORBIDDEN & set(world.visited_labels)
    assert _distance(world, goal) <= FULL.goal_tolerance_m + 0.1


def test_grid_sidewalk_goal_across_the_street_is_no_plan(grid_map):
    # The eastern street's far sidewalk belongs to block (1, 0): only crosswalks lead there.
    start = _nearest_cell_xy(grid_map, Label.SIDEWALK, 50.0, 4.0)
    goal = _nearest_cell_xy(grid_map, Label.SIDEWALK, 104.0, 50.0)
    world, _, result = _navigate(grid_map, start, goal)
    assert result.status is NavigationStatus.NO_PLAN
    assert not FORBIDDEN & set(world.visited_labels)


def _sidewalk_areas(smap):
    """4-connected sidewalk areas (the planner does not cut corners), largest first."""
    area, _ = ndimage.label(smap.labels == Label.SIDEWALK)
    sizes = np.bincount(area.ravel())
    sizes[0] = 0
    return area, np.argsort(sizes)[::-1]


def _sidewalk_pair(smap, rng, distance_m=(80.0, 140.0)):
    """A start and a goal cell in one 4-connected sidewalk area, ``distance_m`` apart."""
    area, largest_first = _sidewalk_areas(smap)
    rows, cols = np.nonzero(area == largest_first[0])
    xs, ys = smap.cell_centre(rows, cols)
    for _ in range(1000):
        i, j = rng.integers(len(xs), size=2)
        if distance_m[0] <= np.hypot(xs[i] - xs[j], ys[i] - ys[j]) <= distance_m[1]:
            return (float(xs[i]), float(ys[i])), (float(xs[j]), float(ys[j]))
    raise AssertionError("no sidewalk pair found")


@pytest.mark.slow
def test_village_sidewalk_goal_is_reached_on_sidewalks(village_map, village_instances):
    start, goal = _sidewalk_pair(village_map, np.random.default_rng(7), distance_m=(50.0, 90.0))
    world = KinematicWorld(village_map, Pose(start[0], start[1], 0.0))
    navigator = Navigator(world, SIDEWALK_ONLY, goal, FULL, ground_instances=village_instances)
    assert navigator.step().status is NavigationStatus.RUNNING
    # The sidewalk route may be far longer than the straight line; budget twice its length.
    budget_s = 2 * navigator.global_path.length_m / FULL.dwa.max_speed_mps + 20.0
    result = navigator.run(int(budget_s / world.config.dt_s))
    assert result.status is NavigationStatus.REACHED, result.reason
    visited = Counter(world.visited_labels)
    assert not FORBIDDEN & set(visited), visited
    assert world.collisions == []


def test_village_goal_on_an_unconnected_sidewalk_is_no_plan(village_map, village_instances):
    start, _ = _sidewalk_pair(village_map, np.random.default_rng(7))
    area, largest_first = _sidewalk_areas(village_map)
    rows, cols = np.nonzero(area == largest_first[1])  # another sidewalk area: across a road
    xs, ys = village_map.cell_centre(rows, cols)
    goal = (float(xs[len(xs) // 2]), float(ys[len(ys) // 2]))
    world, _, result = _navigate(village_map, start, goal, ground_instances=village_instances)
    assert result.status is NavigationStatus.NO_PLAN
    assert not FORBIDDEN & set(world.visited_labels)


# --- safety in traffic: the crossing guard ---------------------------------------------

CROSSWALKS_ALLOWED = "F goal & G(!road & !grass)"
TRAFFIC = {Label.ROAD, Label.CROSSWALK}
CROSS_START, CROSS_GOAL = (15.0, 16.5), (45.0, 25.5)  # over street_town's crosswalk


def _light(green_s, red_s, offset_s):
    return ScriptedSignal("cw", 28.0, 32.0, 18.0, 24.0, green_s, red_s, offset_s)


class _HeadingOnlyWorld(KinematicWorld):
    """A world that only tells the light its agent's heading points into (no signal_at)."""

    pedestrian_signal_at = None


def _cross(
    signals=(), movers=(), config=FULL, max_steps=1500, world_type=KinematicWorld, route=None
):
    """Walk over the crosswalk; per step (report, label under the agent, light state)."""
    start, goal = route or (CROSS_START, CROSS_GOAL)
    world = world_type(street_town(), Pose(*start, 0.0), list(movers), signals=list(signals))
    navigator = Navigator(world, CROSSWALKS_ALLOWED, goal, config)
    steps = []
    for _ in range(max_steps):
        report = navigator.step()
        steps.append((report, world.visited_labels[-1], world.signal_state("cw")))
        if report.status is not NavigationStatus.RUNNING:
            break
    return world, steps


def _entries(steps):
    """Indices of the steps that took the agent from off the street onto it."""
    labels = [Label.SIDEWALK] + [label for _, label, _ in steps]
    return [i for i in range(len(steps)) if labels[i + 1] in TRAFFIC and labels[i] not in TRAFFIC]


@pytest.mark.parametrize("world_type", [KinematicWorld, _HeadingOnlyWorld])
@pytest.mark.parametrize(
    "route",
    [(CROSS_START, CROSS_GOAL), ((45.0, 16.5), (15.0, 25.5)), ((5.0, 25.5), (50.0, 16.5))],
    ids=["south-west", "south-east", "north-west"],
)
def test_the_agent_waits_at_the_kerb_on_red_and_crosses_on_green(world_type, route):
    # red from t = 0 to 30 s: the agent reaches the kerb at about 10 s
    light = _light(green_s=20.0, red_s=30.0, offset_s=20.0)
    world, steps = _cross([light], world_type=world_type, route=route)
    assert steps[-1][0].status is NavigationStatus.REACHED
    assert any(report.waiting == "red signal" for report, _, _ in steps)
    entries = _entries(steps)
    assert len(entries) == 1
    for report, label, (green, _) in steps:
        if label in TRAFFIC and not green:
            raise AssertionError(f"on the street on red at {report.time_s:.1f} s")
    assert steps[entries[0]][0].time_s >= 30.0
    # it waited at the kerb: stopped on the sidewalk, the configured margin before the street
    waits = [world.trace[i + 1] for i, (r, _, _) in enumerate(steps) if r.waiting]
    kerb_y = 18.0 if route[0][1] < 20.0 else 24.0
    assert min(abs(p.y_m - kerb_y) for p in waits) < FULL.crossing.kerb_margin_m + 1.0
    reach_m = FULL.crossing.kerb_margin_m + 1.0
    assert all(28.0 - reach_m <= p.x_m <= 32.0 + reach_m for p in waits[-10:])
    assert world.collisions == []


def test_the_agent_does_not_start_on_a_green_about_to_end():
    # green until 16 s (the agent is at the kerb at about 9 s: the rest of the green is too
    # short for the walk from there, 3 m back, across), then red till 24 s
    world, steps = _cross([_light(green_s=16.0, red_s=8.0, offset_s=0.0)])
    assert steps[-1][0].status is NavigationStatus.REACHED
    assert any(report.waiting == "signal about to change" for report, _, _ in steps)
    (entry,) = _entries(steps)
    green, left_s = steps[entry][2]
    assert green and left_s >= 6.0 / FULL.crossing.walk_speed_mps  # time for the 6 m across
    assert steps[entry][0].time_s >= 24.0


def test_an_agent_on_the_crossing_when_the_light_turns_red_keeps_going():
    # a guard that believes the agent crosses in no time lets it start 1 s before red
    hasty = replace(FULL, crossing=CrossingConfig(walk_speed_mps=50.0, signal_margin_s=0.0))
    world, steps = _cross([_light(green_s=11.0, red_s=30.0, offset_s=0.0)], config=hasty)
    assert steps[-1][0].status is NavigationStatus.REACHED
    on_street = [(r, g) for r, label, (g, _) in steps if label in TRAFFIC]
    assert any(not green for _, green in on_street), "the light never turned red mid-crossing"
    assert all(r.waiting == "" for r, _ in on_street)
    assert min(r.speed_mps for r, _ in on_street) > 0.3  # never stops in the middle


def _car(x_m, vx_mps):
    return ScriptedMover("car", x_m, 21.0, vx_mps=vx_mps, length_m=4.5, width_m=1.8)


def _clearance_m(world, mover):
    """Smallest distance from the agent's centre to the car's footprint circles."""
    gaps = []
    for step, pose in enumerate(world.trace):
        for cx, cy, r in mover.at(step * world.config.dt_s).covering_circles():
            gaps.append(math.hypot(cx - pose.x_m, cy - pose.y_m) - r)
    return min(gaps)


def test_an_approaching_vehicle_makes_the_agent_wait_until_it_has_passed():
    car = _car(-60.0, 8.0)  # at the crosswalk at about 11 s, when the agent is at the kerb
    world, steps = _cross(movers=[car])
    assert steps[-1][0].status is NavigationStatus.REACHED
    assert any(report.waiting == "vehicle approaching" for report, _, _ in steps)
    (entry,) = _entries(steps)
    assert car.at(steps[entry][0].time_s).x_m > 32.0  # the car was past when it stepped on
    assert _clearance_m(world, car) > FULL.crossing.clearance_m
    assert world.collisions == []


@pytest.mark.parametrize("car", [_car(36.0, 8.0), _car(-15.0, 1.5)], ids=["away", "far"])
def test_a_vehicle_moving_away_or_far_away_does_not_make_the_agent_wait(car):
    world, steps = _cross(movers=[car])
    assert steps[-1][0].status is NavigationStatus.REACHED
    assert all(report.waiting == "" for report, _, _ in steps)
    assert world.collisions == []


def test_without_the_guard_the_agent_walks_into_the_red():
    off = replace(FULL, crossing=CrossingConfig(enabled=False))
    _, steps = _cross([_light(green_s=20.0, red_s=30.0, offset_s=20.0)], config=off)
    assert any(label in TRAFFIC and not green for _, label, (green, _) in steps)


# --- the relaxation trigger as the agent moves ------------------------------------------


class _Recorder:
    """Keeps every context; returns ``task`` once, at the first check after ``at_s``."""

    def __init__(self, at_s=math.inf, task=None):
        self.contexts: list[PlanContext] = []
        self.at_s, self.task = at_s, task

    def revise(self, context: PlanContext):
        self.contexts.append(context)
        if context.time_s >= self.at_s and self.task is not None:
            task, self.task = self.task, None
            return task
        return None


def test_the_policy_sees_the_path_left_every_trigger_interval():
    policy = _Recorder()
    world = KinematicWorld(street_town(), Pose(5.0, 16.5, 0.0))
    navigator = Navigator(world, SIDEWALK_ONLY, (55.0, 16.5), FULL, policy=policy)
    for _ in range(100):  # 10 s
        navigator.step()
    assert navigator.replans == 1
    times = [c.time_s for c in policy.contexts]
    assert len(times) == 5 and np.diff(times) == pytest.approx([2.0] * 4)
    lengths = [c.path.length_m for c in policy.contexts]
    assert all(a > b + 1.0 for a, b in zip(lengths, lengths[1:], strict=False))
    for context in policy.contexts[1:]:
        first = context.path.smoothed_xy_m[0]
        assert math.dist(first, context.agent_xy_m) < 0.5
        assert context.path.smoothed_xy_m[-1] == pytest.approx((55.0, 16.5), abs=0.5)
        assert context.plan is policy.contexts[0].plan  # no replan behind it


def test_a_task_revised_between_plans_is_planned_for_at_once():
    policy = _Recorder(at_s=3.0, task=parse(CROSSWALKS_ALLOWED))
    world = KinematicWorld(street_town(), Pose(5.0, 16.5, 0.0))
    navigator = Navigator(world, SIDEWALK_ONLY, (55.0, 16.5), FULL, policy=policy)
    reports = [navigator.step() for _ in range(50)]
    assert navigator.task == parse(CROSSWALKS_ALLOWED)
    assert navigator.replans == 2
    assert [r.replanned for r in reports].count(True) == 2
    assert all(r.status is NavigationStatus.RUNNING for r in reports)


def test_bad_trigger_interval_is_refused():
    with pytest.raises(ConfigError, match=r"NavigatorConfig\.trigger_check_interval_s = 0\.0"):
        NavigatorConfig(trigger_check_interval_s=0.0)


def _walk_across(smap, config, max_steps=2000):
    """Walk west to east across a 100 m field; (navigator, world, replan times, reports)."""
    world = KinematicWorld(smap, Pose(5.0, 50.0, 0.0))
    navigator = Navigator(world, SIDEWALK_ONLY, (95.0, 50.0), config)
    replans_s, reports = [], []
    for _ in range(max_steps):
        report = navigator.step()
        reports.append(report)
        if report.replanned:
            replans_s.append(report.time_s)
        if report.status is not NavigationStatus.RUNNING:
            break
    return navigator, world, replans_s, reports


SENSED_15_M = NavigatorConfig(sensor=SensorConfig(range_m=15.0))


def test_ground_that_confirms_the_plan_waits_for_the_periodic_replan():
    # open sidewalk all the way: what the sensor reveals is what the plan assumed
    navigator, world, replans_s, reports = _walk_across(open_field(100.0), SENSED_15_M)
    assert reports[-1].status is NavigationStatus.REACHED
    walk_s = reports[-1].time_s
    assert walk_s > 50.0
    assert len(replans_s) <= walk_s / SENSED_15_M.periodic_replan_s + 2
    assert min(np.diff(replans_s)) >= SENSED_15_M.periodic_replan_s - 0.15


def test_a_wall_seen_across_the_path_replans_within_the_far_interval():
    field = open_field(100.0)
    wall = (slice(int(20 / 0.5), int(80 / 0.5)), slice(int(50 / 0.5), int(52 / 0.5)))
    labels = field.labels.copy()
    labels[wall] = Label.BUILDING
    field = field.with_labels(labels, None)
    world = KinematicWorld(field, Pose(5.0, 50.0, 0.0))
    navigator = Navigator(world, SIDEWALK_ONLY, (95.0, 50.0), SENSED_15_M)
    seen_s = None
    replans_after_s = []
    for _ in range(3000):
        report = navigator.step()
        if seen_s is None and navigator.sensor.agent_map.known[wall].any():
            seen_s = report.time_s
        elif seen_s is not None and report.replanned:
            replans_after_s.append(report.time_s - seen_s)
        if report.status is not NavigationStatus.RUNNING:
            break
    assert report.status is NavigationStatus.REACHED
    assert Label.BUILDING not in world.visited_labels
    # seen 15 m off, beyond far_change_distance_m: replanned for after at most the far
    # interval (from the last plan), not only at the periodic replan
    assert seen_s is not None and replans_after_s
    assert replans_after_s[0] <= SENSED_15_M.far_replan_interval_s + 0.15


# A car on a side street from the south at x = 38 that sets off at 6 s, turns left onto the
# road at y = 21 and drives west over the crosswalk (x 28-32) while the agent would be on
# it: its heading points past the crosswalk until it turns, so only its route tells.
TURNING_PATH = ((38.0, -20.0), (38.0, 18.0), (36.5, 20.5), (34.0, 21.0), (-40.0, 21.0))


class _NoRoutesWorld(KinematicWorld):
    """A world that tells no routes: its vehicles are predicted along straight lines."""

    vehicle_routes = None


def _turning_car():
    return PathMover("turner", TURNING_PATH, speed_mps=8.0, start_s=6.0)


def _min_box_clearance_m(world, mover):
    return min(
        box_distance_m(mover.at(step * world.config.dt_s), np.array([[pose.x_m, pose.y_m]]))
        for step, pose in enumerate(world.trace)
    )


def test_a_car_turning_into_the_crosswalk_makes_the_agent_wait():
    car = _turning_car()
    world, steps = _cross(movers=[car])
    assert steps[-1][0].status is NavigationStatus.REACHED
    assert any(report.waiting == "vehicle approaching" for report, _, _ in steps)
    (entry,) = _entries(steps)
    assert car.at(steps[entry][0].time_s).x_m < 28.0  # it had passed when the agent stepped on
    assert world.collisions == []
    assert _min_box_clearance_m(world, car) > FULL.crossing.clearance_m


NO_WATCH = replace(FULL, crossing=replace(FULL.crossing, watch_on_crossing=False))


def test_predicted_along_a_straight_line_the_turning_car_is_missed():
    car = _turning_car()
    world, steps = _cross(movers=[car], world_type=_NoRoutesWorld, config=NO_WATCH)
    assert not any(report.waiting for report, _, _ in steps)
    assert world.collisions
    # watching once on the crosswalk, the agent escapes it even so
    car = _turning_car()
    world, steps = _cross(movers=[car], world_type=_NoRoutesWorld)
    assert any(report.escape for report, _, _ in steps)
    assert steps[-1][0].status is NavigationStatus.REACHED and world.collisions == []


def _speeder():
    """A car at 20 m/s in the far (westbound) lane, 90 m east of the crosswalk, out of the
    guard's sight, as the agent steps on at about 10.4 s; at the crosswalk 4.5 s later."""
    return PathMover("speeder", ((120.0, 22.5), (-60.0, 22.5)), speed_mps=20.0, start_s=8.9)


def test_on_the_crosswalk_the_agent_steps_back_from_a_car_that_cannot_stop():
    world, steps = _cross(movers=[_speeder()], config=NO_WATCH)
    assert len(_entries(steps)) == 1 and world.collisions  # walking on, it is hit
    world, steps = _cross(movers=[_speeder()])
    moves = [report.escape for report, _, _ in steps if report.escape]
    assert moves and moves[0] == "step back"
    # it turned on the spot, in the near lane, and never reached the car's lane before the
    # car had passed; then it crossed
    passed_s = 8.9 + (120.0 - 26.0) / 20.0
    trace = zip(world.trace[1:], steps, strict=True)
    before_passed = [pose for pose, (report, _, _) in trace if report.time_s < passed_s]
    assert all(p.y_m < 21.0 - 0.3 for p in before_passed)
    assert steps[-1][0].status is NavigationStatus.REACHED
    assert world.collisions == []
