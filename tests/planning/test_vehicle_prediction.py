"""Vehicles predicted along their routes: motion bounds against integration, conflicts
against geometry, and the guard's rules for turning, held and yielding vehicles."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rcr_sumo.planning.crossing import (
    CrossingConfig,
    PathSamples,
    find_stretch,
)
from rcr_sumo.planning.vehicle_conflicts import (
    SoonestWalk,
    box_distance_m,
    straight_line_conflict,
    vehicle_conflict,
)
from rcr_sumo.planning.vehicle_prediction import (
    body_points_along_route,
    can_stop_before,
    covering_s,
    earliest_arrival_s,
    earliest_close_many_s,
    earliest_close_s,
    fastest_state,
    first_close_m,
    route_circles,
)
from rcr_sumo.sim.interface import MovingObstacle, VehicleRoute
from tests.sim.towns import street_town

CONFIG = CrossingConfig()
# The agent's line across a street running along x at y in [18, 24], at x = 30.
LINE = np.stack([np.full(25, 30.0), np.linspace(18.0, 24.0, 25)], axis=1)


def _integrated_arrival_s(distance_m, speed_mps, top_mps, accel_mps2, dt_s=1e-4):
    """Full acceleration up to the top speed, integrated in small steps."""
    s, v, t = 0.0, speed_mps, 0.0
    top_mps = max(top_mps, speed_mps)
    while s < distance_m and t < 1e3:
        v_next = min(top_mps, v + accel_mps2 * dt_s)
        s += 0.5 * (v + v_next) * dt_s
        v, t = v_next, t + dt_s
    return t


@settings(max_examples=60, deadline=None)
@given(
    distance_m=st.floats(0.0, 80.0),
    speed_mps=st.floats(0.0, 15.0),
    top_mps=st.floats(1.0, 15.0),
    accel_mps2=st.floats(0.5, 4.0),
)
def test_earliest_arrival_matches_integrated_full_acceleration(
    distance_m, speed_mps, top_mps, accel_mps2
):
    exact = earliest_arrival_s(distance_m, speed_mps, top_mps, accel_mps2)
    assert exact == pytest.approx(
        _integrated_arrival_s(distance_m, speed_mps, top_mps, accel_mps2), abs=2e-3
    )


@settings(max_examples=60, deadline=None)
@given(
    distance_m=st.floats(0.0, 60.0),
    speed_mps=st.floats(0.1, 15.0),
    decel_mps2=st.floats(0.0, 4.0),
)
def test_covering_time_matches_integrated_even_braking(distance_m, speed_mps, decel_mps2):
    s, v, t, dt_s = 0.0, speed_mps, 0.0, 1e-4
    while s < distance_m and v > 0:
        v_next = max(0.0, v - decel_mps2 * dt_s)
        s += 0.5 * (v + v_next) * dt_s
        v, t = v_next, t + dt_s
    exact = covering_s(distance_m, speed_mps, decel_mps2)
    if s < distance_m - 1e-3:  # stopped short
        assert exact == math.inf
    elif math.isfinite(exact) and exact < 50:
        assert exact == pytest.approx(t, abs=2e-3)


def _route(path, speed_mps=10.0, **fields):
    defaults = dict(max_speed_mps=14.0, max_accel_mps2=2.6, length_m=5.0, width_m=1.8)
    defaults.update(fields)
    return VehicleRoute("car", np.array(path, float), speed_mps, **defaults)


@settings(max_examples=40, deadline=None)
@given(after_s=st.floats(0.0, 20.0), speed_mps=st.floats(0.0, 14.0))
def test_fastest_state_is_where_the_earliest_arrival_arrives(after_s, speed_mps):
    route = _route([(0, 0), (500, 0)], speed_mps)
    distance_m, _speed = fastest_state(route, after_s)
    assert earliest_arrival_s(
        distance_m, speed_mps, route.max_speed_mps, route.max_accel_mps2
    ) == pytest.approx(after_s, abs=1e-6)


def test_first_close_point_is_where_the_path_comes_within_reach_of_the_line():
    west = _route([(60.0, 21.0), (0.0, 21.0)])  # along the road, over the crossing
    assert first_close_m(LINE, west, 2.0, 0.25) == pytest.approx(60.0 - 32.0, abs=0.25)
    parallel = _route([(60.0, 40.0), (0.0, 40.0)])  # a street 16 m away
    assert first_close_m(LINE, parallel, 2.0, 0.25) is None


def test_a_red_light_delays_arrival_beyond_its_stop_line_only():
    route = _route([(60.0, 21.0), (0.0, 21.0)], speed_mps=0.0, stop_at_m=20.0, red_for_s=30.0)
    assert earliest_close_s(route, 10.0) == pytest.approx(earliest_arrival_s(10.0, 0, 14, 2.6))
    assert earliest_close_s(route, 28.0) == 30.0


def test_a_vehicle_can_stop_before_the_agent_only_with_room_to_brake():
    # 10 m/s, 4.5 m/s2: 0.5 s reaction (5 m) plus 11.1 m of braking plus the 2 m margin
    far = _route([(0, 0), (100, 0)], speed_mps=10.0, max_speed_mps=10.0)
    assert can_stop_before(far, 18.2, 0.0, 0.5, 2.0)
    assert not can_stop_before(far, 18.0, 0.0, 0.5, 2.0)
    # seen a second later it has driven 10 m further
    assert not can_stop_before(far, 25.0, 1.0, 0.5, 2.0)


def _car_box(x_m, y_m, heading_rad, speed_mps):
    return MovingObstacle(
        "car",
        x_m,
        y_m,
        speed_mps * math.cos(heading_rad),
        speed_mps * math.sin(heading_rad),
        heading_rad=heading_rad,
        length_m=5.0,
        width_m=1.8,
    )


def test_box_distance_is_the_distance_to_the_rectangle():
    car = _car_box(0.0, 0.0, 0.0, 0.0)  # x in [-2.5, 2.5], y in [-0.9, 0.9]
    points = np.array([[4.0, 0.0], [0.0, 2.0], [3.5, 1.9], [1.0, 0.5]])
    assert box_distance_m(car, points[:1]) == pytest.approx(1.5)
    assert box_distance_m(car, points[1:2]) == pytest.approx(1.1)
    assert box_distance_m(car, points[2:3]) == pytest.approx(math.hypot(1.0, 1.0))
    assert box_distance_m(car, points) == 0.0


# A car on a side street east of the crossing, driving north at x = 38, 25 m before the
# road: straight ahead it passes the crossing 8 m away; its route turns left (west) over it.
TURNING = [(38.0, -4.0), (38.0, 18.0), (36.5, 20.5), (34.0, 21.0), (-40.0, 21.0)]


def test_a_turning_car_conflicts_along_its_route_and_not_along_its_heading():
    car = _car_box(38.0, -6.5, math.pi / 2, 10.0)
    horizon_s = 8.0
    assert straight_line_conflict(LINE, [car], horizon_s, CONFIG) is None
    routes = {"car": _route(TURNING, 10.0)}
    assert vehicle_conflict(LINE, [car], horizon_s, CONFIG, routes) is car
    # a car whose route carries it straight on, past the crossing, is no conflict
    straight = {"car": _route([(38.0, -4.0), (38.0, 100.0)], 10.0)}
    assert vehicle_conflict(LINE, [car], horizon_s, CONFIG, straight) is None


def test_a_car_held_at_its_red_light_beside_the_crosswalk_is_no_conflict():
    # stopped with its front 1.5 m before the line, its light red for the next 40 s
    car = _car_box(31.5 + 2.5, 21.0, math.pi, 0.0)
    path = [(31.5, 21.0), (-40.0, 21.0)]
    held = {"car": _route(path, 0.0, stop_at_m=0.0, red_for_s=40.0)}
    assert vehicle_conflict(LINE, [car], 12.0, CONFIG, held) is None
    # ... unless the red ends before the agent is across, or it has none
    ending = {"car": _route(path, 0.0, stop_at_m=0.0, red_for_s=5.0)}
    assert vehicle_conflict(LINE, [car], 12.0, CONFIG, ending) is car
    assert vehicle_conflict(LINE, [car], 12.0, CONFIG, {"car": _route(path, 0.0)}) is car


def test_a_red_light_beyond_the_line_leaves_the_car_to_its_timing():
    # standing 150 m east of the line, its red 10 m past the line: flat out (2.6 m/s2 to
    # 14 m/s) it is at the line after 13.4 s, after the 12 s the agent needs
    car = _car_box(180.0 + 2.5, 21.0, math.pi, 0.0)
    path = [(180.0, 21.0), (-40.0, 21.0)]
    light_on = {"car": _route(path, 0.0, stop_at_m=160.0, red_for_s=40.0)}
    assert vehicle_conflict(LINE, [car], 12.0, CONFIG, light_on) is None
    assert vehicle_conflict(LINE, [car], 14.0, CONFIG, light_on) is car
    # moving at 14 m/s it is there within 12 s, whatever the light beyond
    fast = _car_box(180.0 + 2.5, 21.0, math.pi, 14.0)
    light_on_fast = {"car": _route(path, 14.0, stop_at_m=160.0, red_for_s=40.0)}
    assert vehicle_conflict(LINE, [fast], 12.0, CONFIG, light_on_fast) is fast


def test_on_a_crosswalk_a_car_that_can_stop_in_comfort_is_no_conflict():
    route = _route([(80.0, 21.0), (-40.0, 21.0)], 8.0, max_speed_mps=8.0)  # 48 m away
    car = _car_box(82.5, 21.0, math.pi, 8.0)
    assert vehicle_conflict(LINE, [car], 12.0, CONFIG, {"car": route}) is car
    assert vehicle_conflict(LINE, [car], 12.0, CONFIG, {"car": route}, seen_from_m=1.0) is None
    near = _route([(45.0, 21.0), (-40.0, 21.0)], 8.0, max_speed_mps=8.0)  # 13 m away
    close_car = _car_box(47.5, 21.0, math.pi, 8.0)
    assert vehicle_conflict(LINE, [close_car], 12.0, CONFIG, {"car": near}, 1.0) is close_car


def test_a_stretch_knows_how_far_its_first_crosswalk_part_runs():
    # from the south sidewalk north onto street_town's crosswalk (x 28-32, y 18-24), then
    # east along the road at y = 21: crosswalk from y = 18 to x = 32, then road
    town = street_town()
    path = np.array([(30.0, 16.0), (30.0, 21.0), (45.0, 21.0)])
    samples = PathSamples.of(path, CONFIG.sample_step_m)
    stretch = find_stretch(samples, 0.0, (30.0, 16.0), town.label_at, CONFIG)
    assert stretch.crosswalk and stretch.entry_m == pytest.approx(2.0, abs=0.25)
    assert stretch.crosswalk_m == pytest.approx(3.0 + 2.0, abs=0.3)  # y 18 -> 21, x 30 -> 32
    across = find_stretch(
        PathSamples.of(np.array([(30.0, 16.0), (30.0, 26.0)]), 0.25),
        0.0,
        (30.0, 16.0),
        town.label_at,
        CONFIG,
    )
    assert across.crosswalk_m == pytest.approx(across.length_m, abs=0.3)


def test_on_a_road_a_vehicle_sees_the_agent_from_the_road_s_first_cell():
    # the line runs 3 m up the crosswalk, then east along the road (y = 21) to x = 60; a car
    # comes west along the road at 8 m/s, 70 m from the line's far end
    line = np.vstack([LINE[:13], np.stack([np.linspace(30, 60, 61), np.full(61, 21.0)], 1)])
    route = _route([(130.0, 21.0), (-40.0, 21.0)], 8.0, max_speed_mps=8.0)
    car = _car_box(132.5, 21.0, math.pi, 8.0)
    routes = {"car": route}
    # seen once the agent is on the road, after 1 m + 3 m of crosswalk (4 s, 32 m of its
    # way): it stops in time, 13 m of reaction and braking before the line's end
    assert vehicle_conflict(line, [car], 40.0, CONFIG, routes, 1.0, crosswalk_m=3.0) is None
    # were it seen only once the agent is where its path meets the line (33 m on), it would not
    assert vehicle_conflict(line, [car], 40.0, CONFIG, routes, 1.0) is car


def test_on_a_road_a_vehicle_in_the_far_lane_sees_the_agent_only_in_its_lane():
    # the agent walks LINE north across a road (y 18-24, no crosswalk); a car drives west
    # at 10 m/s in the far lane (y = 22.5), its front 40 m east of the line
    route = _route([(70.0, 22.5), (-40.0, 22.5)], 10.0, max_speed_mps=10.0)
    car = _car_box(72.5, 22.5, math.pi, 10.0)
    routes = {"car": route}
    # seen once the agent is within half a lane of its path (y = 20.9: 1 m + 2.9 m, 3.9 s,
    # 39 m of its way), it cannot stop before the line
    assert vehicle_conflict(LINE, [car], 12.0, CONFIG, routes, 1.0, crosswalk_m=0.0) is car
    # a car in the near lane (y = 19.5) sees the agent from its first step onto the road
    near_lane = {"car": _route([(70.0, 19.5), (-40.0, 19.5)], 10.0, max_speed_mps=10.0)}
    near_car = _car_box(72.5, 19.5, math.pi, 10.0)
    assert vehicle_conflict(LINE, [near_car], 12.0, CONFIG, near_lane, 1.0, 0.0) is None
    # were every lane's vehicles to see the agent from the kerb (the old reading), the far
    # lane's car would have been taken to stop in time
    wide = CrossingConfig(lane_half_width_m=10.0)
    assert vehicle_conflict(LINE, [car], 12.0, wide, routes, 1.0, crosswalk_m=0.0) is None


# --- what the DWA sees: the body carried along the route -------------------------------
def test_body_points_follow_the_route_through_the_turn_and_the_body_axis_before_it():
    route = _route([(0.0, 0.0), (10.0, 0.0), (10.0, 10.0)], speed_mps=5.0)
    times = np.array([0.0, 1.0, 3.0, 5.0])
    points = body_points_along_route(route, 0.0, np.array([0.0, 2.0]), times)
    front, rear = points[0], points[1]
    np.testing.assert_allclose(front, [[0, 0], [5, 0], [10, 5], [10, 15]], atol=1e-9)
    # 2 m behind the front: on the body's axis at first, then on the path
    np.testing.assert_allclose(rear, [[-2, 0], [3, 0], [10, 3], [10, 13]], atol=1e-9)


def test_body_points_wait_at_a_red_stop_line_while_it_is_red():
    route = _route([(0.0, 0.0), (50.0, 0.0)], speed_mps=10.0, stop_at_m=15.0, red_for_s=2.0)
    points = body_points_along_route(route, 0.0, np.array([0.0]), np.array([1.0, 1.9, 2.0]))
    np.testing.assert_allclose(points[0][:, 0], [10.0, 15.0, 20.0])


def test_route_circles_cover_the_body_now_and_turn_with_the_route():
    car = _car_box(38.0, -6.5, math.pi / 2, 10.0)  # front bumper at (38, -4)
    route = _route(TURNING, 10.0)
    circles = route_circles(car, route, dt_s=0.1, steps=30)
    now = car.covering_circles()
    np.testing.assert_allclose([(c.x_m, c.y_m, c.radius_m) for c in circles], now)
    for circle in circles:
        assert circle.future_xy_m.shape == (30, 2)
        # after 3 s (30 m) every circle has left the straight line x = 38 and turned west
        assert circle.future_xy_m[-1, 0] < 37.0
    # a straight-line prediction would have kept them on x = 38
    assert all(abs(c.x_m + c.vx_mps * 3.0 - 38.0) < 1e-9 for c in circles)


def test_a_car_reaching_the_near_lanes_after_the_agent_has_passed_them_is_no_conflict():
    # The agent walks LINE north (y 18 -> 24) from 3 m before it: at the line's start after
    # 3 s plus the 2 s gap, at its end after 11 s. A car at 10 m/s in the near lane (y = 19)
    # comes within reach (half its width + clearance + margin: 2.4 m) of the line's first
    # 3.4 m, which the agent has passed 5 + 6 * 3.4 / 6 = 8.4 s from now.
    start_s, horizon_s = 5.0, 11.0
    reach_m = 0.9 + CONFIG.clearance_m + CONFIG.route_margin_m
    near_x_m = 30.0 - math.sqrt(reach_m**2 - 1.0**2)  # its front first within reach here

    def near_lane_car(arrives_s):
        x0 = near_x_m - 10.0 * arrives_s
        car = _car_box(x0 - 2.5, 19.0, 0.0, 10.0)
        return car, {"car": _route([(x0, 19.0), (100.0, 19.0)], 10.0, max_speed_mps=10.0)}

    late, late_routes = near_lane_car(9.0)
    assert vehicle_conflict(LINE, [late], horizon_s, CONFIG, late_routes) is late  # whole line
    walked = dict(seen_from_m=None, crosswalk_m=math.inf, line_start_s=start_s)
    assert vehicle_conflict(LINE, [late], horizon_s, CONFIG, late_routes, **walked) is None
    early, early_routes = near_lane_car(8.0)
    assert vehicle_conflict(LINE, [early], horizon_s, CONFIG, early_routes, **walked) is early
    # the far lane (y = 23) is the last the agent passes: a car there at 9 s is in its way
    far_x_m = 30.0 + math.sqrt(reach_m**2 - 1.0**2)
    x0 = far_x_m + 10.0 * 9.0
    far = _car_box(x0 + 2.5, 23.0, math.pi, 10.0)
    far_routes = {"car": _route([(x0, 23.0), (-40.0, 23.0)], 10.0, max_speed_mps=10.0)}
    assert vehicle_conflict(LINE, [far], horizon_s, CONFIG, far_routes, **walked) is far


@settings(max_examples=60, deadline=None)
@given(
    speed_mps=st.floats(0.0, 15.0),
    top_mps=st.floats(1.0, 15.0),
    accel_mps2=st.one_of(st.just(0.0), st.floats(0.1, 4.0)),  # none, or a vehicle's
    stop_at_m=st.one_of(st.none(), st.floats(0.0, 40.0)),
    red_for_s=st.floats(0.0, 30.0),
)
def test_the_arrivals_of_many_points_are_each_point_s_arrival(
    speed_mps, top_mps, accel_mps2, stop_at_m, red_for_s
):
    route = _route(
        [(0, 0), (500, 0)],
        speed_mps,
        max_speed_mps=top_mps,
        max_accel_mps2=accel_mps2,
        stop_at_m=stop_at_m,
        red_for_s=red_for_s,
    )
    close_m = np.array([0.0, 0.3, 5.0, 17.5, 42.0, 120.0, 480.0])
    one_by_one = [earliest_close_s(route, float(m)) for m in close_m]
    assert earliest_close_many_s(route, close_m).tolist() == pytest.approx(one_by_one, rel=1e-12)


def test_a_car_past_the_far_lane_before_the_agent_can_get_there_is_no_conflict():
    # The agent stands 5 m before LINE; at its top speed (1.4 m/s) it can be at the far
    # lane's part of the line (from y = 23 - 2.4 reach, 2.6 m along) after 7.6 / 1.4 =
    # 5.4 s. A car in the far lane (y = 23) at 10 m/s westwards, front at x = 45, comes
    # within reach from x = 32.2 to 27.8 (arc length 12.8 to 17.2); its rear is past that
    # 22.2 m ahead: after 2.4 s braking 0.5 m/s2 all the way, 2.4 + 2 s gap <= 5.4 s.
    soonest = SoonestWalk(5.0, 1.4)
    kerb = dict(seen_from_m=None, crosswalk_m=math.inf, line_start_s=5.0 / 1.0 + 2.0)

    def far_lane_car(front_x_m, **fields):
        car = _car_box(front_x_m + 2.5, 23.0, math.pi, 10.0)
        route = _route([(front_x_m, 23.0), (-40.0, 23.0)], 10.0, max_speed_mps=10.0, **fields)
        return car, {"car": route}

    car, routes = far_lane_car(45.0)
    assert vehicle_conflict(LINE, [car], 14.0, CONFIG, routes, **kerb) is car  # could slow
    assert vehicle_conflict(LINE, [car], 14.0, CONFIG, routes, **kerb, soonest=soonest) is None
    off = replace(CONFIG, passing_excused=False)
    assert vehicle_conflict(LINE, [car], 14.0, off, routes, **kerb, soonest=soonest) is car
    # braking now (3 m/s2) it stops short of the line: it may be there when the agent is
    braking, braking_routes = far_lane_car(45.0, accel_mps2=-3.0)
    assert (
        vehicle_conflict(LINE, [braking], 14.0, CONFIG, braking_routes, **kerb, soonest=soonest)
        is braking
    )
    # 10 m further back its rear is past after 3.5 s: within the gap of the agent's 5.4 s
    later, later_routes = far_lane_car(55.0)
    assert (
        vehicle_conflict(LINE, [later], 14.0, CONFIG, later_routes, **kerb, soonest=soonest)
        is later
    )
    # a red light on its way before the line holds it there, to go when it may
    held, held_routes = far_lane_car(45.0, stop_at_m=8.0, red_for_s=3.0)
    assert (
        vehicle_conflict(LINE, [held], 14.0, CONFIG, held_routes, **kerb, soonest=soonest) is held
    )
