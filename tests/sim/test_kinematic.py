"""The kinematic stand-in world."""

import math

import pytest

from rcr_sumo.errors import SimulationError
from rcr_sumo.maps.semantic_map import Label
from rcr_sumo.sim.interface import MovingObstacle, Pose, World
from rcr_sumo.sim.kinematic import KinematicConfig, KinematicWorld, ScriptedMover
from tests.sim.towns import open_field


def test_kinematic_world_implements_the_interface():
    assert isinstance(KinematicWorld(open_field(), Pose(5.0, 5.0, 0.0)), World)


def test_unicycle_integration_and_clock():
    world = KinematicWorld(open_field(), Pose(5.0, 5.0, 0.0), config=KinematicConfig(dt_s=0.1))
    world.apply_command(1.0, 0.0)
    for _ in range(10):
        world.step()
    pose = world.agent_pose()
    assert pose.x_m == pytest.approx(6.0) and pose.y_m == pytest.approx(5.0)
    assert world.time_s == pytest.approx(1.0)
    assert world.agent_speed_mps() == 1.0
    world.apply_command(0.0, math.pi / 2)
    for _ in range(10):
        world.step()
    assert world.agent_pose().yaw_rad == pytest.approx(math.pi / 2)
    assert world.visited_labels[-1] is Label.SIDEWALK


def test_movers_move_and_collisions_are_recorded():
    mover = ScriptedMover("car", 10.0, 5.0, vx_mps=-2.0, length_m=4.0, width_m=2.0)
    world = KinematicWorld(open_field(), Pose(5.0, 5.0, 0.0), [mover])
    assert [o.obstacle_id for o in world.nearby_obstacles(6.0)] == ["car"]
    assert world.nearby_obstacles(4.0) == []
    for _ in range(20):
        world.step()
    assert world.collisions and world.collisions[0][1] == "car"


def test_box_obstacles_are_covered_by_circles():
    box = MovingObstacle("bus", 0.0, 0.0, 0.0, 0.0, heading_rad=0.0, length_m=12.0, width_m=2.5)
    circles = box.covering_circles()
    assert len(circles) == 5
    for x in (-6.0, 6.0):  # the box's corners are covered
        assert any(math.hypot(cx - x, cy - 1.25) <= r + 1e-9 for cx, cy, r in circles)


def test_non_finite_commands_are_refused():
    world = KinematicWorld(open_field(), Pose(5.0, 5.0, 0.0))
    with pytest.raises(SimulationError):
        world.apply_command(float("nan"), 0.0)
