"""When can a vehicle, driving along its own route, reach the agent's line across a street?

A straight-line prediction misses the vehicles that turn: downtown's crosswalk collisions
were cars that turned right into the crossing the agent had just stepped onto, whose
heading pointed past it a second before. The world tells where each vehicle is going
(:class:`~rcr_sumo.sim.interface.VehicleRoute`: its front bumper's path through the
junction and beyond); here that path is met with the agent's line, and the earliest time
the vehicle can be there is bounded by its motion: from its speed now, accelerating at its
maximum up to its top speed, and not past a red light before the light changes.

The bound is a lower bound on the arrival time, never an estimate: a gap is accepted only
if even the fastest vehicle the route allows arrives after the agent has cleared, or if
that vehicle can still stop comfortably once the agent is in its way (see
:func:`can_stop_before`).
"""

from __future__ import annotations

import math

import numpy as np

from rcr_sumo.planning.dwa import Circle, distance_to_polyline
from rcr_sumo.sim.interface import MovingObstacle, VehicleRoute


def earliest_arrival_s(
    distance_m: float, speed_mps: float, max_speed_mps: float, max_accel_mps2: float
) -> float:
    """The soonest a vehicle at ``speed_mps`` covers ``distance_m``, accelerating at
    ``max_accel_mps2`` until ``max_speed_mps`` (a vehicle already faster keeps its speed)."""
    if distance_m <= 0:
        return 0.0
    top_mps = max(max_speed_mps, speed_mps)
    if max_accel_mps2 <= 0 or top_mps <= speed_mps:
        return distance_m / speed_mps if speed_mps > 0 else math.inf
    to_top_s = (top_mps - speed_mps) / max_accel_mps2
    to_top_m = speed_mps * to_top_s + 0.5 * max_accel_mps2 * to_top_s**2
    if distance_m <= to_top_m:
        root = math.sqrt(speed_mps**2 + 2 * max_accel_mps2 * distance_m)
        return (root - speed_mps) / max_accel_mps2
    return to_top_s + (distance_m - to_top_m) / top_mps


def covering_s(distance_m: float, speed_mps: float, decel_mps2: float) -> float:
    """How long a vehicle at ``speed_mps`` braking evenly at ``decel_mps2`` takes to cover
    ``distance_m`` (inf if it stops short of it)."""
    if distance_m <= 0:
        return 0.0
    left = speed_mps**2 - 2 * max(decel_mps2, 0.0) * distance_m
    if speed_mps <= 0 or left < 0:
        return math.inf
    # the root of s = v t - b t^2 / 2 written without v - sqrt(...): no cancellation
    # for gentle braking
    return 2 * distance_m / (speed_mps + math.sqrt(left))


def fastest_state(route: VehicleRoute, after_s: float) -> tuple[float, float]:
    """(distance [m], speed [m/s]) of the vehicle after ``after_s`` seconds at full
    acceleration up to its top speed: the farthest and fastest it can be then."""
    top_mps = max(route.max_speed_mps, route.speed_mps)
    accel = max(route.max_accel_mps2, 0.0)
    to_top_s = min(after_s, (top_mps - route.speed_mps) / accel) if accel > 0 else 0.0
    distance_m = route.speed_mps * to_top_s + 0.5 * accel * to_top_s**2
    speed_mps = route.speed_mps + accel * to_top_s
    return distance_m + speed_mps * (after_s - to_top_s), speed_mps


def distances_along(
    line_xy_m: np.ndarray, route: VehicleRoute, sample_step_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """(arc length, distance to the line) of the vehicle's path read every
    ``sample_step_m``, from its front bumper now on."""
    s_m, samples = path_samples(route, sample_step_m)
    if not len(s_m) or not len(line_xy_m):
        return np.zeros(0), np.zeros(0)
    return s_m, distance_to_polyline(samples, line_xy_m)


def path_samples(route: VehicleRoute, sample_step_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(arc length, point) of the vehicle's path every ``sample_step_m``, front bumper first."""
    path = np.asarray(route.path_xy_m, float).reshape(-1, 2)
    if len(path) <= 1:
        return np.zeros(len(path)), path
    vertex_s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
    s_m = np.append(np.arange(0.0, vertex_s[-1], sample_step_m), vertex_s[-1])
    samples = np.stack(
        [np.interp(s_m, vertex_s, path[:, 0]), np.interp(s_m, vertex_s, path[:, 1])], 1
    )
    return s_m, samples


def first_within(s_m: np.ndarray, distance_m: np.ndarray, reach_m: float) -> float | None:
    """The first arc length whose distance is below ``reach_m``, or None."""
    close = np.flatnonzero(distance_m < reach_m)
    return float(s_m[close[0]]) if len(close) else None


def first_close_m(
    line_xy_m: np.ndarray, route: VehicleRoute, reach_m: float, sample_step_m: float
) -> float | None:
    """Arc length along the vehicle's path where its front first comes within ``reach_m``
    of the line (0 if it is there now), or None if its path never does."""
    return first_within(*distances_along(line_xy_m, route, sample_step_m), reach_m)


def earliest_close_s(route: VehicleRoute, close_m: float) -> float:
    """The soonest the vehicle's front reaches arc length ``close_m`` of its path, waiting
    first at its red light if the light stands before that point."""
    arrival_s = earliest_arrival_s(
        close_m, route.speed_mps, route.max_speed_mps, route.max_accel_mps2
    )
    if route.stop_at_m is not None and close_m > route.stop_at_m:
        arrival_s = max(arrival_s, route.red_for_s)
    return arrival_s


def earliest_close_many_s(route: VehicleRoute, close_m: np.ndarray) -> np.ndarray:
    """:func:`earliest_close_s` of each arc length in ``close_m`` (numpy, same arithmetic)."""
    close_m = np.asarray(close_m, float)
    v0, accel = route.speed_mps, route.max_accel_mps2
    top_mps = max(route.max_speed_mps, v0)
    if accel <= 0 or top_mps <= v0:
        arrival_s = close_m / v0 if v0 > 0 else np.full(close_m.shape, math.inf)
    else:
        to_top_s = (top_mps - v0) / accel
        to_top_m = v0 * to_top_s + 0.5 * accel * to_top_s**2
        rising_s = (np.sqrt(v0**2 + 2 * accel * np.minimum(close_m, to_top_m)) - v0) / accel
        arrival_s = np.where(
            close_m <= to_top_m, rising_s, to_top_s + (close_m - to_top_m) / top_mps
        )
    arrival_s = np.where(close_m <= 0, 0.0, arrival_s)
    if route.stop_at_m is not None:
        arrival_s = np.where(
            close_m > route.stop_at_m, np.maximum(arrival_s, route.red_for_s), arrival_s
        )
    return arrival_s


def can_stop_before(
    route: VehicleRoute,
    contact_m: float,
    seen_after_s: float,
    reaction_s: float,
    margin_m: float,
) -> bool:
    """Whether the vehicle, were it to accelerate flat out until ``seen_after_s`` (when
    it first sees the agent in its way), could still stop at its comfortable deceleration,
    after ``reaction_s``, ``margin_m`` before arc length ``contact_m`` of its path."""
    if route.decel_mps2 <= 0:
        return False
    distance_m, speed_mps = fastest_state(route, seen_after_s)
    braking_m = speed_mps * reaction_s + speed_mps**2 / (2 * route.decel_mps2)
    return distance_m + braking_m + margin_m <= contact_m


def expected_front_s_m(route: VehicleRoute, times_s: np.ndarray) -> np.ndarray:
    """Arc length of the vehicle's front along its path at each time, driving on at its
    speed now (the expected motion, not the bound above: the DWA dodges what is likely)
    and waiting at its red light while the light stays red."""
    s_m = route.speed_mps * np.asarray(times_s, float)
    if route.stop_at_m is not None:
        s_m = np.where(times_s < route.red_for_s, np.minimum(s_m, route.stop_at_m), s_m)
    return s_m


def body_points_along_route(
    route: VehicleRoute,
    heading_rad: float,
    behind_front_m: np.ndarray,
    times_s: np.ndarray,
) -> np.ndarray:
    """(points, times, 2): where points of the vehicle's body, each ``behind_front_m``
    behind its front bumper, will be at each time, the front following its route. A point
    not yet at the route's start (behind where the front is now) is on the body's axis
    now; past the route's end, the path goes straight on along its last piece."""
    path = np.asarray(route.path_xy_m, float).reshape(-1, 2)
    behind = np.asarray(behind_front_m, float)
    s_m = expected_front_s_m(route, times_s)[None, :] - behind[:, None]
    axis = np.array([math.cos(heading_rad), math.sin(heading_rad)])
    if len(path) < 2:
        return path[0] + s_m[..., None] * axis
    piece = np.hypot(*np.diff(path, axis=0).T)
    vertex_s = np.concatenate([[0.0], np.cumsum(piece)])
    on_path = np.stack(
        [np.interp(s_m, vertex_s, path[:, 0]), np.interp(s_m, vertex_s, path[:, 1])], -1
    )
    last = path[-1] - path[-2]
    last_axis = last / max(float(np.hypot(*last)), 1e-9)
    before = path[0] + np.minimum(s_m, 0.0)[..., None] * axis
    beyond = path[-1] + np.maximum(s_m - vertex_s[-1], 0.0)[..., None] * last_axis
    past_end = (s_m > vertex_s[-1])[..., None]
    return np.where((s_m < 0)[..., None], before, np.where(past_end, beyond, on_path))


def route_circles(
    vehicle: MovingObstacle, route: VehicleRoute, dt_s: float, steps: int
) -> list[Circle]:
    """The vehicle's covering circles for the DWA, each carried along the route (at the
    vehicle's speed now) over the rollouts' ``steps`` times, instead of along its velocity."""
    times_s = np.arange(1, steps + 1) * dt_s
    circles = vehicle.covering_circles()
    ux, uy = math.cos(vehicle.heading_rad), math.sin(vehicle.heading_rad)
    # how far each circle's centre lies behind the front bumper, along the body's axis
    behind = np.array(
        [
            vehicle.length_m / 2 - ((cx - vehicle.x_m) * ux + (cy - vehicle.y_m) * uy)
            for cx, cy, _ in circles
        ]
    )
    futures = body_points_along_route(route, vehicle.heading_rad, behind, times_s)
    return [
        Circle(cx, cy, vehicle.vx_mps, vehicle.vy_mps, r, futures[i])
        for i, (cx, cy, r) in enumerate(circles)
    ]
