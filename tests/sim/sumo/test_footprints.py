"""Vehicles as boxes from SUMO's front bumpers and angles (no SUMO needed)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rcr_sumo.sim.sumo.footprints import (
    VehicleTrails,
    sumo_angle_deg,
    vehicle_obstacle,
    yaw_from_sumo_angle,
)


def test_sumo_angles_and_front_bumpers_become_yaws_and_box_centres():
    for yaw in (0.0, 0.5, math.pi / 2, -2.0, math.pi):
        back = yaw_from_sumo_angle(sumo_angle_deg(yaw))
        assert math.isclose(math.cos(back), math.cos(yaw), abs_tol=1e-12)
        assert math.isclose(math.sin(back), math.sin(yaw), abs_tol=1e-12)
    assert sumo_angle_deg(0.0) == 90.0  # east
    assert sumo_angle_deg(math.pi / 2) == 0.0  # north
    # a car heading east with its front bumper at (10, 0): its centre is half a length back
    car = vehicle_obstacle("c", (10.0, 0.0), 90.0, 5.0, 4.0, 1.8)
    assert (car.x_m, car.y_m) == pytest.approx((8.0, 0.0))
    assert (car.vx_mps, car.vy_mps, car.heading_rad) == pytest.approx((5.0, 0.0, 0.0))
    north = vehicle_obstacle("n", (0.0, 10.0), 0.0, 2.0, 5.0, 2.0)
    assert (north.x_m, north.y_m, north.vy_mps) == pytest.approx((0.0, 7.5, 2.0))


def test_a_turning_cars_rear_follows_its_path_not_its_angle():
    # the front came north up x = 0, then turned east on a tight curve (radius 2 m) to
    # (2, 2): SUMO's angle is east, but the car's rear is still on the northbound part
    trails = VehicleTrails(spacing_m=0.1)
    path = [(0.0, y) for y in np.arange(-6.0, 0.0, 0.1)]
    path += [(2 - 2 * math.cos(a), 2 * math.sin(a)) for a in np.linspace(0, math.pi / 2, 30)]
    for front in path:
        trails.update({"car": front}, {"car": 4.0})
    front = path[-1]
    rear = trails.rear("car", front, 4.0)
    # 4 m back along the trail: the quarter circle is pi m long, the rest on x = 0
    assert rear == pytest.approx((0.0, -(4.0 - math.pi)), abs=0.05)
    car = vehicle_obstacle("car", front, 90.0, 3.0, 4.0, 1.8, rear)
    assert (car.x_m, car.y_m) == pytest.approx(((front[0] + rear[0]) / 2, (front[1] + rear[1]) / 2))
    assert car.heading_rad == pytest.approx(math.atan2(front[1] - rear[1], front[0] - rear[0]))
    assert (car.vx_mps, car.vy_mps) == pytest.approx((3.0, 0.0))  # moving the way it faces
    # along SUMO's angle the rear would swing out to (-2, 2), over the kerb west of x = 0
    swung = vehicle_obstacle("car", front, 90.0, 3.0, 4.0, 1.8)
    assert swung.x_m == pytest.approx(0.0) and car.x_m > 0.9
    # a trail shorter than the car: no rear (the box lies along SUMO's angle); forgotten
    # once the vehicle leaves the subscription
    assert trails.rear("car", front, 40.0) is None
    trails.update({}, {})
    assert trails.rear("car", front, 4.0) is None


def test_a_car_first_seen_has_its_body_straight_back_and_keeps_it_there_as_it_turns():
    # SUMO inserts a car at a lane's start heading east (angle 90), its front at (0, 0);
    # in its first metre it turns north (angle 0) onto a junction's lane
    trails = VehicleTrails(spacing_m=0.1)
    trails.update({"car": (0.0, 0.0)}, {"car": 5.0}, {"car": 90.0})
    assert trails.rear("car", (0.0, 0.0), 5.0) == pytest.approx((-5.0, 0.0))
    turn = [(0.3, 0.1), (0.6, 0.35), (0.8, 0.7), (0.9, 1.1)]
    for front in turn:
        trails.update({"car": front}, {"car": 5.0}, {"car": 0.0})
    front = turn[-1]
    rear = trails.rear("car", front, 5.0)
    walked_m = sum(math.dist(a, b) for a, b in zip([(0.0, 0.0), *turn[:-1]], turn, strict=True))
    assert rear == pytest.approx((-(5.0 - walked_m), 0.0), abs=1e-6)  # still on y = 0
    # along SUMO's angle now (north) the rear would be 5 m south of the front, sideways
    # across whatever stands there
    assert vehicle_obstacle("car", front, 0.0, 3.0, 5.0, 1.8).y_m == pytest.approx(1.1 - 2.5)


def test_a_lane_change_jump_restarts_the_trail_straight_back_from_the_new_lane():
    # driving west along y = 0 (angle 270), then SUMO moves it one lane over (y = 3.2)
    # in one step, 0.5 m on, and it stops there
    trails = VehicleTrails(spacing_m=0.1)
    for x in np.arange(20.0, 10.0, -0.5):
        trails.update({"car": (float(x), 0.0)}, {"car": 5.0}, {"car": 270.0})
    trails.update({"car": (9.5, 3.2)}, {"car": 5.0}, {"car": 270.0})
    assert trails.rear("car", (9.5, 3.2), 5.0) == pytest.approx((14.5, 3.2))  # in its lane
    # a tight turn is no jump: 0.25 m steps round a 2 m radius keep the trail
    turning = VehicleTrails(spacing_m=0.1)
    for a in np.linspace(0.0, math.pi / 2, 13):
        front = (2 * math.sin(a), 2 - 2 * math.cos(a))  # east, then turning north
        angle = 90.0 - math.degrees(a)  # SUMO's angle along the curve
        turning.update({"car": front}, {"car": 5.0}, {"car": angle})
    rear = turning.rear("car", front, 5.0)
    assert rear[0] < 0.0 and rear[1] == pytest.approx(0.0, abs=1e-6)  # back on y = 0
