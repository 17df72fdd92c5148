"""Whether a vehicle can be in the agent's way on its line across a street: the rules
the crossing guard (:mod:`rcr_sumo.planning.crossing`) and the watch on the crossing
(:mod:`rcr_sumo.planning.crossing_watch`) share.

A vehicle whose route the world tells is met with the line along that route
(:mod:`rcr_sumo.planning.vehicle_prediction` bounds when it can get there); it is no
conflict if a red light holds it short of the line, if at its fastest it gets there only
after the agent is past (``line_start_s``), if it is past before the agent can get there
(``soonest``, :attr:`CrossingConfig.passing_excused`), or if it can still stop in comfort
once it sees the agent (``seen_from_m``, :attr:`CrossingConfig.vehicles_yield`). A
vehicle without a route is swept along a straight line at its velocity.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rcr_sumo.planning.dwa import distance_to_polyline
from rcr_sumo.planning.path_samples import PathSamples
from rcr_sumo.planning.vehicle_prediction import (
    can_stop_before,
    covering_s,
    earliest_close_many_s,
    earliest_close_s,
    first_within,
    path_samples,
)
from rcr_sumo.sim.interface import MovingObstacle, VehicleRoute

if TYPE_CHECKING:
    from rcr_sumo.planning.crossing import CrossingConfig


def vehicle_conflict(
    line_xy_m: np.ndarray,
    vehicles: Sequence[MovingObstacle],
    horizon_s: float,
    config: CrossingConfig,
    routes: Mapping[str, VehicleRoute] | None = None,
    seen_from_m: float | None = None,
    crosswalk_m: float = math.inf,
    line_start_s: float | None = None,
    soonest: SoonestWalk | None = None,
) -> MovingObstacle | None:
    """A vehicle that can come within ``clearance_m`` of the line within ``horizon_s``, or
    None: along its route where ``routes`` has one, else along a straight line.

    ``line_start_s``: the agent walks the line from its start (at this time) to its end (at
    ``horizon_s``) at an even pace; a routed vehicle is then in its way only where it can
    reach a part of the line before the agent has passed that part (a car bound for the far
    lanes that gets there after the agent is through them is no conflict). None: the whole
    line must stay clear until ``horizon_s``.

    ``soonest``: the soonest the agent can be at each part of the line; a routed vehicle
    that is past the parts it comes near before then (``passing_excused``) is no conflict.

    ``seen_from_m``: the simulator's vehicles yield to the agent on this line, which starts
    this far from it (None: they do not); a routed vehicle that could still stop comfortably
    once it sees the agent is then no conflict. On the line's first ``crosswalk_m`` (a
    crossing) a vehicle sees the agent once it is in its way, within its width; beyond, on
    a road lane, from the moment the agent steps onto the road (SUMO: a person on a lane is
    seen by every vehicle bound over it).
    """
    routes = routes or {}
    for vehicle in vehicles:
        route = routes.get(vehicle.obstacle_id)
        if route is not None and _route_conflicts(
            line_xy_m,
            vehicle,
            route,
            horizon_s,
            config,
            seen_from_m,
            crosswalk_m,
            line_start_s,
            soonest,
        ):
            return vehicle
    unrouted = [o for o in vehicles if o.obstacle_id not in routes]
    return straight_line_conflict(line_xy_m, unrouted, horizon_s, config)


def _route_conflicts(
    line_xy_m: np.ndarray,
    vehicle: MovingObstacle,
    route: VehicleRoute,
    horizon_s: float,
    config: CrossingConfig,
    seen_from_m: float | None,
    crosswalk_m: float,
    line_start_s: float | None = None,
    soonest: SoonestWalk | None = None,
) -> bool:
    """Whether a vehicle driving its route may be in the agent's way before it has crossed:
    its body is on the line now, or its front can come close to the line within the
    horizon (with ``line_start_s``: to a part of the line before the agent is past it),
    unless a red light holds it short of the line all that time, it is past the line
    before the agent can get there (with ``soonest``), or it would stop for the agent in
    comfort."""
    if not len(line_xy_m):
        return False
    s_m, points = path_samples(route, config.sample_step_m)
    distance_m = distance_to_polyline(points, line_xy_m) if len(s_m) else np.zeros(0)
    if route.stop_at_m is not None and route.red_for_s >= horizon_s:
        # held at its red light until the agent is across: only its body in the way counts
        if box_distance_m(vehicle, line_xy_m) < config.held_clearance_m:
            return True
        stops_close_m = first_within(s_m, distance_m, route.width_m / 2 + config.held_clearance_m)
        if stops_close_m is None or stops_close_m > route.stop_at_m:
            return False
        # its light is beyond the line: it gets there unheld, as every other vehicle does.
        # Called a conflict outright, a car passing town10hd's :719_c2 for a red 130 m on
        # held the agent at the kerb through whole greens.
    if box_distance_m(vehicle, line_xy_m) < config.contact_margin_m:
        return True
    near_reach_m = route.width_m / 2 + config.clearance_m + config.route_margin_m
    near_m = first_within(s_m, distance_m, near_reach_m)
    if near_m is None or earliest_close_s(route, near_m) > horizon_s:
        return False
    near = distance_m < near_reach_m
    if line_start_s is not None and _comes_after_agent(
        line_xy_m, s_m[near], points[near], route, near_reach_m, line_start_s, horizon_s
    ):
        return False
    if (
        soonest is not None
        and config.passing_excused
        and _passes_first(line_xy_m, s_m[near], points[near], route, near_reach_m, soonest, config)
    ):
        return False
    contact_m = first_within(s_m, distance_m, route.width_m / 2 + config.contact_margin_m)
    if seen_from_m is None or contact_m is None:
        return True
    seen_after_s = _time_to_reach_s(line_xy_m, route, contact_m, seen_from_m, crosswalk_m, config)
    return not can_stop_before(
        route, contact_m, seen_after_s, config.yield_reaction_s, config.yield_margin_m
    )


def _comes_after_agent(
    line_xy_m: np.ndarray,
    near_s_m: np.ndarray,
    near_points: np.ndarray,
    route: VehicleRoute,
    reach_m: float,
    line_start_s: float,
    horizon_s: float,
) -> bool:
    """Whether the vehicle's front reaches every part of the line it comes near (its path
    samples within ``reach_m`` of the line: arc lengths ``near_s_m``, points
    ``near_points``) only after the agent, walking the line evenly from ``line_start_s`` to
    ``horizon_s``, has passed the farthest point of the line within ``reach_m`` of it."""
    along_m, within = _line_parts_near(line_xy_m, near_points, reach_m)
    farthest_m = np.where(within, along_m[None, :], -np.inf).max(axis=1)
    share = farthest_m / along_m[-1] if along_m[-1] > 0 else np.ones(len(farthest_m))
    agent_past_s = line_start_s + (horizon_s - line_start_s) * share
    return bool(np.all(earliest_close_many_s(route, near_s_m) > agent_past_s))


def _line_parts_near(line_xy_m: np.ndarray, near_points: np.ndarray, reach_m: float):
    """(arc length of each line point, (samples, line points) mask): which points of the
    line each of the vehicle's path samples comes within ``reach_m`` of (at least its
    nearest one: a sample may be near a segment between two line points)."""
    line = np.asarray(line_xy_m, float).reshape(-1, 2)
    along_m = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(line, axis=0).T))])
    gap_m = np.hypot(
        near_points[:, None, 0] - line[None, :, 0], near_points[:, None, 1] - line[None, :, 1]
    )
    within = gap_m < reach_m
    if not within.any(axis=1).all():
        within |= gap_m <= gap_m.min(axis=1, keepdims=True)
    return along_m, within


@dataclass(frozen=True)
class SoonestWalk:
    """The soonest the agent can be at a point of its line: ``ahead_m`` before the line's
    start, walking at ``top_speed_mps`` from now."""

    ahead_m: float
    top_speed_mps: float

    def at_s(self, along_m: float) -> float:
        return (self.ahead_m + along_m) / self.top_speed_mps


def _passes_first(
    line_xy_m: np.ndarray,
    near_s_m: np.ndarray,
    near_points: np.ndarray,
    route: VehicleRoute,
    reach_m: float,
    soonest: SoonestWalk,
    config: CrossingConfig,
) -> bool:
    """Whether the vehicle's rear is past every sample of its path near the line (arc
    lengths ``near_s_m``, points ``near_points``) ``min_gap_s`` before the agent can reach
    the first part of the line they come near, braking all the way
    ``passing_decel_mps2`` harder than now and not held by a red light on the way."""
    if route.speed_mps <= config.moving_vehicle_mps or not len(near_s_m):
        return False
    rear_past_m = float(near_s_m.max()) + route.length_m
    if route.stop_at_m is not None and route.stop_at_m < rear_past_m:
        return False
    decel_mps2 = config.passing_decel_mps2 - min(route.accel_mps2, 0.0)
    past_s = covering_s(rear_past_m, route.speed_mps, decel_mps2)
    along_m, within = _line_parts_near(line_xy_m, near_points, reach_m)
    first_m = float(np.where(within, along_m[None, :], np.inf).min())
    return past_s + config.min_gap_s <= soonest.at_s(first_m)


def box_distance_m(vehicle: MovingObstacle, points_xy_m: np.ndarray) -> float:
    """The smallest distance from the points to the vehicle's box (its circle for a circle)."""
    points = np.asarray(points_xy_m, float).reshape(-1, 2)
    dx, dy = points[:, 0] - vehicle.x_m, points[:, 1] - vehicle.y_m
    if vehicle.length_m <= 0 or vehicle.width_m <= 0:
        return float(max(0.0, np.hypot(dx, dy).min() - vehicle.radius_m))
    c, s = math.cos(vehicle.heading_rad), math.sin(vehicle.heading_rad)
    along = np.maximum(np.abs(dx * c + dy * s) - vehicle.length_m / 2, 0.0)
    across = np.maximum(np.abs(-dx * s + dy * c) - vehicle.width_m / 2, 0.0)
    return float(np.hypot(along, across).min())


def _time_to_reach_s(
    line_xy_m: np.ndarray,
    route: VehicleRoute,
    contact_m: float,
    seen_from_m: float,
    crosswalk_m: float,
    config: CrossingConfig,
) -> float:
    """When the vehicle sees the agent, at the reckoned pace from ``seen_from_m`` before
    the line: on the crosswalk part, as the agent reaches the line's point nearest the
    vehicle's contact point (within its width); on the road part beyond, as it steps into
    the vehicle's lane (within ``lane_half_width_m`` of its path, and not before the road
    begins). SUMO's vehicles see a person on their own lane only: on town10hd (reactive 90
    at ``04c1889``) a car in the next lane drove on at 14.6 m/s while the agent crossed the
    lane beside it and braked once the agent stepped into its lane, 13 m ahead, too late."""
    path = PathSamples.of(route.path_xy_m, config.sample_step_m)
    line = PathSamples.of(line_xy_m, config.sample_step_m)
    along_m = line.locate(path.point_at(contact_m)) if len(line_xy_m) > 1 else 0.0
    if along_m <= crosswalk_m:
        return (seen_from_m + along_m) / config.walk_speed_mps
    in_lane = distance_to_polyline(line.xy_m, path.path_xy_m) <= config.lane_half_width_m
    in_lane &= line.s_m >= crosswalk_m
    lane_m = float(line.s_m[np.argmax(in_lane)]) if in_lane.any() else along_m
    return (seen_from_m + max(crosswalk_m, min(lane_m, along_m))) / config.walk_speed_mps


def straight_line_conflict(
    line_xy_m: np.ndarray,
    vehicles: Sequence[MovingObstacle],
    horizon_s: float,
    config: CrossingConfig,
) -> MovingObstacle | None:
    """A vehicle whose constant-velocity path passes within ``clearance_m`` of the line
    within ``horizon_s``, or None. Vehicles are covered by their circles (their size)."""
    circles = [(o, c) for o in vehicles for c in o.covering_circles()]
    if not circles or not len(line_xy_m):
        return None
    cx = np.array([c[0] for _, c in circles])
    cy = np.array([c[1] for _, c in circles])
    reach = np.array([c[2] for _, c in circles]) + config.clearance_m
    vx = np.array([o.vx_mps for o, _ in circles])
    vy = np.array([o.vy_mps for o, _ in circles])
    now = distance_to_polyline(np.stack([cx, cy], 1), line_xy_m)
    # A moving vehicle this close may be turning into the crossing: its heading says little
    # about where it goes next (seen in SUMO: turning cars hit agents the prediction cleared).
    # Only one closing in on the line counts: a car turning away or driving off does not.
    moving = np.hypot(vx, vy) > config.moving_vehicle_mps
    soon = distance_to_polyline(np.stack([cx + vx * 0.5, cy + vy * 0.5], 1), line_xy_m)
    turning_in = moving & (now < reach + config.moving_vehicle_margin_m) & (soon < now)
    if turning_in.any():
        return circles[int(np.argmax(turning_in))][0]
    # Cheap cut first: circles that cannot reach the line within the horizon at their speed.
    near = now - np.hypot(vx, vy) * horizon_s < reach
    if not near.any():
        return None
    idx = np.flatnonzero(near & _sweep_may_touch(line_xy_m, cx, cy, vx, vy, horizon_s, reach))
    if not idx.size:
        return None
    t = np.append(np.arange(0.0, horizon_s, config.prediction_step_s), horizon_s)
    px = cx[idx][:, None] + vx[idx][:, None] * t[None, :]
    py = cy[idx][:, None] + vy[idx][:, None] * t[None, :]
    gap = distance_to_polyline(np.stack([px.ravel(), py.ravel()], 1), line_xy_m)
    hit = (gap.reshape(px.shape) < reach[idx][:, None]).any(axis=1)
    if not hit.any():
        return None
    return circles[int(idx[np.argmax(hit)])][0]


def _sweep_may_touch(line_xy_m, cx, cy, vx, vy, horizon_s: float, reach) -> np.ndarray:
    """Per circle, whether its straight sweep over the horizon passes within ``reach`` of the
    line's bounding box: the ones that do not cannot come within ``reach`` of the line at
    any predicted time, and need no sampling (most of a crossing's vehicles)."""
    x_lo, y_lo = line_xy_m.min(axis=0)
    x_hi, y_hi = line_xy_m.max(axis=0)
    ex, ey = cx + vx * horizon_s, cy + vy * horizon_s
    dx = np.maximum(0.0, np.maximum(np.minimum(cx, ex) - x_hi, x_lo - np.maximum(cx, ex)))
    dy = np.maximum(0.0, np.maximum(np.minimum(cy, ey) - y_hi, y_lo - np.maximum(cy, ey)))
    return np.hypot(dx, dy) < reach + 1e-9
