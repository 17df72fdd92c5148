"""The navigator end to end on the kinematic world: synthetic town, grid and village."""

from collections import Counter

import numpy as np
import pytest
from scipy import ndimage

from rcr_sumo.ltl import parse
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.navigator import NavigationStatus, Navigator, NavigatorConfig, PlanContext
from rcr_sumo.regions.growing import split_instances
from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.kinematic import KinematicWorld, ScriptedMover
from rcr_sumo.sim.perception import SensorConfig
from tests.conftest import shipped_net_files
from tests.sim.towns import street_town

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
