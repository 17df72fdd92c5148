"""The footprint checks against shapely's exact distances on random scenes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely import affinity
from shapely.geometry import Point, box

from rcr_sumo.errors import ConfigError
from rcr_sumo.sim.interface import MovingObstacle
from rcr_sumo.sim.safety import (
    SafetyConfig,
    check_safety,
    clearances_m,
    point_box_distances_m,
)


def _random_vehicles(rng: np.random.Generator, count: int) -> list[MovingObstacle]:
    vehicles = []
    for i in range(count):
        heading = rng.uniform(-math.pi, math.pi)
        speed = rng.uniform(0, 15)
        vehicles.append(MovingObstacle(
            f"v{i}", rng.uniform(-10, 10), rng.uniform(-10, 10),
            speed * math.cos(heading), speed * math.sin(heading),
            heading_rad=heading, length_m=rng.uniform(2, 12), width_m=rng.uniform(1.5, 2.6),
        ))
    return vehicles


def _shapely_box(o: MovingObstacle):
    rectangle = box(-o.length_m / 2, -o.width_m / 2, o.length_m / 2, o.width_m / 2)
    rectangle = affinity.rotate(rectangle, o.heading_rad, origin=(0, 0), use_radians=True)
    return affinity.translate(rectangle, o.x_m, o.y_m)


@pytest.mark.parametrize("seed", range(5))
def test_clearances_match_shapely(seed):
    rng = np.random.default_rng(seed)
    vehicles = _random_vehicles(rng, 40)
    for _ in range(25):
        x, y, radius = rng.uniform(-12, 12), rng.uniform(-12, 12), rng.uniform(0.2, 0.6)
        expected = [max(Point(x, y).distance(_shapely_box(o)) - radius, 0.0) for o in vehicles]
        assert clearances_m(x, y, radius, vehicles) == pytest.approx(expected, abs=1e-9)


def test_point_inside_a_box_is_at_distance_zero():
    centres = np.array([[0.0, 0.0], [10.0, 0.0]])
    distances = point_box_distances_m(
        0.5, 0.2, centres, np.array([0.3, 0.0]), np.array([4.0, 4.0]), np.array([2.0, 2.0])
    )
    assert distances[0] == 0.0 and distances[1] == pytest.approx(10.0 - 2.0 - 0.5)


@pytest.mark.parametrize("seed", range(5))
def test_collisions_and_near_misses_match_shapely(seed):
    rng = np.random.default_rng(100 + seed)
    config = SafetyConfig(robot_radius_m=0.35, near_miss_margin_m=1.0)
    vehicles = _random_vehicles(rng, 30)
    for _ in range(25):
        x, y = rng.uniform(-12, 12), rng.uniform(-12, 12)
        disc = Point(x, y)
        report = check_safety(x, y, vehicles, config)
        gaps = {o.obstacle_id: disc.distance(_shapely_box(o)) - config.robot_radius_m
                for o in vehicles}
        assert set(report.collision_ids) == {i for i, g in gaps.items() if g <= 0}
        assert set(report.near_miss_ids) == {i for i, g in gaps.items() if 0 < g < 1.0}
        assert report.min_clearance_m == pytest.approx(max(min(gaps.values()), 0.0), abs=1e-9)
        assert report.collision == bool(report.collision_ids)


def test_round_obstacles_and_an_empty_scene():
    walker = MovingObstacle("p", 3.0, 4.0, 0.0, 0.0, radius_m=0.5)
    report = check_safety(0.0, 0.0, [walker], SafetyConfig(robot_radius_m=0.3))
    assert report.min_clearance_m == pytest.approx(5.0 - 0.5 - 0.3)
    assert report.closest_id == "p" and not report.collision and not report.near_miss
    empty = check_safety(0.0, 0.0, [])
    assert empty.min_clearance_m == math.inf and empty.closest_id is None


def test_a_touching_car_is_a_collision_and_a_close_one_a_near_miss():
    car = MovingObstacle("car", 0.0, 0.0, 0.0, 0.0, heading_rad=0.0, length_m=4.0, width_m=2.0)
    config = SafetyConfig(robot_radius_m=0.3, near_miss_margin_m=1.0)
    assert check_safety(2.3, 0.0, [car], config).collision
    near = check_safety(0.0, 1.0 + 0.3 + 0.5, [car], config)
    assert near.near_miss_ids == ("car",) and not near.collision
    assert not check_safety(0.0, 1.0 + 0.3 + 1.5, [car], config).near_miss


def test_config_is_validated():
    with pytest.raises(ConfigError, match="robot_radius_m"):
        SafetyConfig(robot_radius_m=0.0)
    with pytest.raises(ConfigError, match="near_miss_margin_m = -1.0: must be a number >= 0"):
        SafetyConfig(near_miss_margin_m=-1.0)
