"""The DWA: limits every step, and no collisions in scripted encounters."""

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from rcr_sumo.errors import ConfigError
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.planning.dwa import (
    Circle,
    DwaConfig,
    RobotState,
    distance_to_polyline,
    dwa_control,
    lookahead_point,
    moving_obstacle_clearance,
    turn_on_the_spot,
)
from rcr_sumo.planning.global_path import CostMapConfig, build_corridor
from rcr_sumo.regions.growing import grow_regions
from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.kinematic import KinematicWorld, ScriptedMover
from tests.sim.towns import open_field

CONFIG = DwaConfig()


def _corridor_of(smap):
    region_map = grow_regions(smap)
    walkable = [i for i, r in enumerate(region_map.regions) if r.label is Label.SIDEWALK]
    return build_corridor(region_map, walkable, CostMapConfig(robot_radius_m=CONFIG.robot_radius_m))


def _check_limits(before: RobotState, speed, yaw_rate, config=CONFIG):
    eps = 1e-9
    assert config.min_speed_mps - eps <= speed <= config.max_speed_mps + eps
    assert abs(yaw_rate) <= config.max_yaw_rate_radps + eps
    assert abs(speed - before.speed_mps) <= config.max_accel_mps2 * config.dt_s + eps
    assert abs(yaw_rate - before.yaw_rate_radps) <= config.max_yaw_accel_radps2 * config.dt_s + eps


@settings(max_examples=150, deadline=None)
@given(
    x=st.floats(5, 35),
    y=st.floats(5, 35),
    yaw=st.floats(-math.pi, math.pi),
    speed=st.floats(0, CONFIG.max_speed_mps),
    yaw_rate=st.floats(-CONFIG.max_yaw_rate_radps, CONFIG.max_yaw_rate_radps),
    target=st.tuples(st.floats(2, 38), st.floats(2, 38)),
    obstacle=st.tuples(st.floats(0, 40), st.floats(0, 40), st.floats(-3, 3), st.floats(-3, 3)),
)
def test_every_command_respects_the_limits(x, y, yaw, speed, yaw_rate, target, obstacle):
    state = RobotState(x, y, yaw, speed, yaw_rate)
    path = np.array([[x, y], target])
    circle = Circle(obstacle[0], obstacle[1], obstacle[2], obstacle[3], 0.5)
    command = dwa_control(state, path, _FIELD_CORRIDOR, [circle], CONFIG)
    _check_limits(state, command.speed_mps, command.yaw_rate_radps)


_FIELD_CORRIDOR = _corridor_of(open_field())


def _drive(smap, start: Pose, goal_xy, movers, max_steps=600, path=None):
    """Run DWA in the kinematic world; checks limits each step; returns the world."""
    world = KinematicWorld(smap, start, movers)
    corridor = _corridor_of(smap)
    path = np.array([[start.x_m, start.y_m], goal_xy]) if path is None else path
    for _ in range(max_steps):
        pose = world.agent_pose()
        if math.hypot(pose.x_m - goal_xy[0], pose.y_m - goal_xy[1]) < 0.5:
            break
        state = RobotState(
            pose.x_m, pose.y_m, pose.yaw_rad, world.agent_speed_mps(), world.agent_yaw_rate_radps()
        )
        circles = [
            Circle(cx, cy, o.vx_mps, o.vy_mps, r)
            for o in world.nearby_obstacles(CONFIG.obstacle_range_m)
            for cx, cy, r in o.covering_circles()
        ]
        command = dwa_control(state, path, corridor, circles, CONFIG)
        _check_limits(state, command.speed_mps, command.yaw_rate_radps)
        world.apply_command(command.speed_mps, command.yaw_rate_radps)
        world.step()
        assert not corridor.blocked_at(world.agent_pose().x_m, world.agent_pose().y_m)
    return world


def _reached(world, goal_xy, tolerance_m=0.6):
    pose = world.agent_pose()
    return math.hypot(pose.x_m - goal_xy[0], pose.y_m - goal_xy[1]) < tolerance_m


ENCOUNTERS = {
    "head_on": [ScriptedMover("walker", 30.0, 20.0, vx_mps=-1.0, radius_m=0.4)],
    "crossing": [ScriptedMover("cyclist", 20.0, 8.0, vy_mps=1.5, radius_m=0.5)],
    "overtaking": [ScriptedMover("slow", 9.0, 20.0, vx_mps=0.3, radius_m=0.4)],
    "car_crossing": [ScriptedMover("car", 22.0, 2.5, vy_mps=3.0, length_m=4.5, width_m=1.8)],
    "two_walkers": [
        ScriptedMover("a", 28.0, 21.0, vx_mps=-0.9, radius_m=0.4),
        ScriptedMover("b", 18.0, 10.0, vy_mps=1.2, radius_m=0.4),
    ],
}


@pytest.mark.parametrize("name", sorted(ENCOUNTERS))
def test_encounters_without_collision(name):
    goal = (35.0, 20.0)
    world = _drive(open_field(), Pose(5.0, 20.0, 0.0), goal, ENCOUNTERS[name])
    assert world.collisions == []
    assert _reached(world, goal)


def test_standing_obstacle_on_the_path_is_never_hit():
    """Alone, the DWA may wait in front of it (the navigator reroutes the path around it)."""
    world = _drive(
        open_field(), Pose(5.0, 20.0, 0.0), (35.0, 20.0), [ScriptedMover("post", 20.0, 20.0)]
    )
    assert world.collisions == []


def test_obstacles_in_a_corridor_are_never_hit():
    labels = np.full((20, 120), Label.BUILDING, np.uint8)
    labels[5:15, :] = Label.SIDEWALK  # a 5 m wide corridor between buildings, y in [2.5, 7.5)
    smap = SemanticMap(labels, 0.5, (0.0, 0.0))
    goal = (55.0, 5.0)
    movers = [
        ScriptedMover("bin", 25.0, 5.0, radius_m=0.6),
        ScriptedMover("walker", 50.0, 4.0, vx_mps=-0.8),
    ]
    world = _drive(smap, Pose(3.0, 5.0, 0.0), goal, movers, max_steps=900)
    assert world.collisions == []
    assert set(world.visited_labels) == {Label.SIDEWALK}


def test_a_robot_standing_outside_its_corridor_walks_back_into_it():
    # a sidewalk (y 2.5-7.5) beside a lawn its plan does not use; the robot stands stopped
    # 0.2 m onto the lawn (the plan changed under it), facing away from its path: no
    # braking run can end inside the corridor, yet it must not stand there for ever
    labels = np.full((20, 120), Label.GRASS, np.uint8)
    labels[5:15, :] = Label.SIDEWALK
    smap = SemanticMap(labels, 0.5, (0.0, 0.0))
    corridor = _corridor_of(smap)
    world = KinematicWorld(smap, Pose(10.0, 2.3, -math.pi / 2), [])
    assert corridor.blocked_at(10.0, 2.3)
    path = np.array([[10.0, 4.0], [40.0, 5.0]])
    for _ in range(300):
        pose = world.agent_pose()
        state = RobotState(
            pose.x_m, pose.y_m, pose.yaw_rad, world.agent_speed_mps(), world.agent_yaw_rate_radps()
        )
        command = dwa_control(state, path, corridor, [], CONFIG)
        _check_limits(state, command.speed_mps, command.yaw_rate_radps)
        world.apply_command(command.speed_mps, command.yaw_rate_radps)
        world.step()
    pose = world.agent_pose()
    assert not corridor.blocked_at(pose.x_m, pose.y_m)
    assert pose.x_m > 20.0  # on its way along the path, 30 s on


def test_no_admissible_motion_means_braking_within_limits():
    state = RobotState(20.0, 20.0, 0.0, 1.0, 0.5)
    wall = [
        Circle(20.0 + dx, 20.0 + dy, 0.0, 0.0, 0.4)
        for dx in (-1, 0, 1)
        for dy in (-1, 0, 1)
        if dx or dy
    ]
    command = dwa_control(state, np.array([[20.0, 20.0], [30.0, 20.0]]), None, wall, CONFIG)
    assert command.admissible_samples == 0
    assert command.speed_mps == pytest.approx(1.0 - CONFIG.max_accel_mps2 * CONFIG.dt_s)
    _check_limits(state, command.speed_mps, command.yaw_rate_radps)


def test_lookahead_point_walks_along_the_path_and_waits_at_sharp_corners():
    path = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [11.0, 12.0]])
    assert lookahead_point(path, (2.0, 1.0), 3.0) == pytest.approx([5.0, 0.0])
    assert lookahead_point(path, (8.0, 0.0), 3.0) == pytest.approx([10.0, 0.0])  # the corner
    assert lookahead_point(path, (9.5, 0.0), 3.0) == pytest.approx([10.0, 2.5])  # round it
    # A gentle bend (27 degrees) does not stop the look-ahead.
    end = lookahead_point(path, (10.0, 9.0), 5.0)
    assert end == pytest.approx([11.0, 12.0])


@pytest.mark.parametrize(
    "bad",
    [
        {"max_speed_mps": 0.0},
        {"dt_s": -1.0},
        {"predict_time_s": 0.01},
        {"speed_samples": 1},
        {"min_speed_mps": 2.0},
        {"safety_margin_m": -0.1},
    ],
)
def test_config_is_validated(bad):
    with pytest.raises(ConfigError, match=rf"DwaConfig\.{next(iter(bad))} = "):
        DwaConfig(**bad)


@settings(max_examples=200, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    vertices=st.integers(1, 60),
    step_m=st.floats(0.1, 30.0),
    spread_m=st.floats(0.0, 40.0),
)
def test_distance_to_polyline_is_the_distance_to_its_nearest_segment(
    seed, vertices, step_m, spread_m
):
    # The nearest segment is searched among the segments near the points only: it must be
    # the nearest of all of them, as shapely measures it.
    rng = np.random.default_rng(seed)
    path = np.cumsum(rng.normal(0.0, step_m, (vertices, 2)), axis=0)
    centre = path[rng.integers(vertices)] + rng.normal(0.0, 5.0, 2)
    points = centre + rng.normal(0.0, spread_m + 1e-3, (int(rng.integers(1, 200)), 2))
    line = shapely.Point(path[0]) if vertices == 1 else shapely.LineString(path)
    expected = shapely.distance(line, shapely.points(points))
    assert np.allclose(distance_to_polyline(points, path), expected, rtol=0, atol=1e-9)


def test_an_obstacle_s_known_future_replaces_its_velocity_in_the_clearance():
    config = DwaConfig()
    # one rollout standing still at the origin
    x = np.zeros((1, config.steps))
    y = np.zeros((1, config.steps))
    away = Circle(5.0, 0.0, 5.0, 0.0, 0.5)  # driving away along +x
    assert moving_obstacle_clearance(x, y, [away], config)[0] > 4.0
    # the same circle, known to turn back through the origin at the last step
    future = np.column_stack([np.linspace(5.0, 0.0, config.steps), np.zeros(config.steps)])
    coming = Circle(5.0, 0.0, 5.0, 0.0, 0.5, future)
    assert moving_obstacle_clearance(x, y, [coming], config)[0] < 0.0


@pytest.mark.parametrize(
    "yaw_rad, yaw_rate_radps, heading_rad",
    [(0.0, 0.0, 0.9 * math.pi), (0.0, -1.5, -0.3), (1.0, 1.5, -2.5)],
)
def test_turning_on_the_spot_settles_on_the_heading_without_spinning(
    yaw_rad, yaw_rate_radps, heading_rad
):
    config = DwaConfig()
    state = RobotState(0.0, 0.0, yaw_rad, 0.5, yaw_rate_radps)
    for _ in range(60):
        command = turn_on_the_spot(state, heading_rad, config)
        yaw = state.yaw_rad + command.yaw_rate_radps * config.dt_s
        state = RobotState(0.0, 0.0, yaw, command.speed_mps, command.yaw_rate_radps)
    assert abs(math.remainder(state.yaw_rad - heading_rad, math.tau)) < 0.05
    assert abs(state.yaw_rate_radps) < 0.2 and state.speed_mps == 0.0  # stopped, not spinning
