"""On the crossing, keep watching: hurry on or step back from a vehicle that may not stop.

The guard (:mod:`rcr_sumo.planning.crossing`) lets the agent onto a road or crosswalk only
with a gap that holds; once it is on, a vehicle can still come that the gap did not
foresee (one out of sight at the kerb, one speeding up). Standing still in a lane is the
worst answer: the agent either hurries on to the far side or turns and steps back to the
kerb it came from, whichever clears the vehicle's way sooner.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from rcr_sumo.planning.crossing import (
    IS_TRAFFIC_LABEL,
    CrossingConfig,
    CrossingStretch,
    LabelLookup,
    PathSamples,
    stopping_distance_m,
)
from rcr_sumo.planning.dwa import DwaConfig
from rcr_sumo.planning.vehicle_conflicts import SoonestWalk, vehicle_conflict
from rcr_sumo.planning.vehicle_prediction import earliest_arrival_s
from rcr_sumo.sim.interface import MovingObstacle, VehicleRoute

HURRY = "hurry"
STEP_BACK = "step back"
HOLD = "hold"


@dataclass(frozen=True)
class CrossingEscape:
    """What the agent on a crossing does about a vehicle that may reach its line before it
    has cleared it at the reckoned pace: ``move`` is HURRY (on to the far side at top
    speed) or STEP_BACK (back to the kerb it came from), whichever clears sooner with no
    vehicle in the way; if neither is free, HOLD (stop where braking now ends) when no
    vehicle comes there, else the sooner of the two. ``back_to_s_m``: the path's arc
    length to walk back to (STEP_BACK)."""

    move: str
    vehicle_id: str
    clear_s: float
    back_to_s_m: float = 0.0


def entered_m(
    samples: PathSamples, agent_s_m: float, label_at: LabelLookup, config: CrossingConfig
) -> float:
    """How far back along the path the agent stepped onto the road or crosswalk it is on:
    the distance to the last sample behind it that is neither (at most ``max_crossing_m``).

    ``math.inf`` where the path shows no way back off the street: no such sample behind
    the agent (a path replanned on the road starts where the agent stands), or the point
    it would step back to (:func:`step_back_to_s`) is on the street again (the path ran
    along the street's edge). Stepping back there meant staying in the lane: on village's
    living street an agent whose path began where it stood "stepped back" to that spot for
    9 s until a car drove into it (reactive 66 at ``5a40653``), another turned on the spot
    in the lane to step back to a road point behind it (reactive 90)."""
    s_all = samples.s_m
    lo = int(np.searchsorted(s_all, agent_s_m - config.max_crossing_m))
    hi = int(np.searchsorted(s_all, agent_s_m, side="right"))
    if hi <= lo:
        return math.inf
    points = samples.xy_m[lo:hi]
    off_road = np.flatnonzero(~IS_TRAFFIC_LABEL[label_at(points[:, 0], points[:, 1])])
    if not len(off_road):
        return math.inf
    back_m = float(agent_s_m - s_all[lo + int(off_road[-1])])
    x_m, y_m = samples.point_at(step_back_to_s(agent_s_m, back_m, config))
    if IS_TRAFFIC_LABEL[label_at(np.array([x_m]), np.array([y_m]))[0]]:
        return math.inf
    return back_m


def step_back_to_s(agent_s_m: float, back_m: float, config: CrossingConfig) -> float:
    """The path's arc length a step back goes to: ``kerb_clearance_m`` behind the kerb the
    agent stepped on from, ``back_m`` behind it (or the path's start, if that is nearer)."""
    return max(0.0, agent_s_m - back_m - config.kerb_clearance_m)


def cover_s(distance_m: float, speed_mps: float, dwa: DwaConfig) -> float:
    """The soonest the agent covers ``distance_m`` from ``speed_mps`` within its limits."""
    return earliest_arrival_s(distance_m, speed_mps, dwa.max_speed_mps, dwa.max_accel_mps2)


def _bearing_rad(from_xy, to_xy) -> float:
    return math.atan2(to_xy[1] - from_xy[1], to_xy[0] - from_xy[0])


def _turn_s(angle_rad: float, dwa: DwaConfig, aligned_rad: float = math.radians(30.0)) -> float:
    """How long turning on the spot by ``angle_rad`` takes (0 within ``aligned_rad``: the
    DWA turns that much while walking)."""
    angle = abs(math.remainder(angle_rad, math.tau))
    return 0.0 if angle <= aligned_rad else angle / dwa.max_yaw_rate_radps


def watch_crossing(
    samples: PathSamples,
    agent_s_m: float,
    agent_yaw_rad: float,
    agent_speed_mps: float,
    stretch: CrossingStretch,
    back_m: float,
    vehicles: Sequence[MovingObstacle],
    routes_for: Callable[[float], Mapping[str, VehicleRoute]] | None,
    config: CrossingConfig,
    dwa: DwaConfig,
) -> CrossingEscape | None:
    """On a crossing (``stretch.on_crossing``, ``back_m`` in from its kerb): None while no
    vehicle can reach the line ahead before the agent has cleared it at the reckoned pace,
    else the way out that clears sooner (see :class:`CrossingEscape`). The vehicles' yielding
    is judged as at the kerb, with the agent already on the line."""
    if not config.enabled or not stretch.on_crossing:
        return None
    if config.vehicles_yield:
        # a vehicle standing (held for the agent in its way, or at its light) does not set
        # off into a person in its way: only moving ones may not stop
        vehicles = [
            v for v in vehicles if math.hypot(v.vx_mps, v.vy_mps) > config.moving_vehicle_mps
        ]
    if not vehicles:
        return None
    ahead_line = stretch.line_xy_m
    pace_s = stretch.exit_m / config.walk_speed_mps
    back_to_s = step_back_to_s(agent_s_m, back_m, config)
    here = samples.point_at(agent_s_m)
    ahead_rad = _bearing_rad(here, samples.point_at(agent_s_m + min(1.0, stretch.exit_m)))
    back_rad = _bearing_rad(here, samples.point_at(back_to_s))
    # each way: turn on the spot to face it (from a standstill), then walk it at top speed
    turn_ahead_s = _turn_s(ahead_rad - agent_yaw_rad, dwa)
    speed_ahead_mps = agent_speed_mps if turn_ahead_s == 0.0 else 0.0
    hurry_s = turn_ahead_s + cover_s(stretch.exit_m, speed_ahead_mps, dwa)
    if back_m > config.max_step_back_m:
        back_s = math.inf  # too far in to turn round (or no kerb behind): on it is
    else:
        back_s = _turn_s(back_rad - agent_yaw_rad, dwa) + cover_s(back_m, 0.0, dwa)
    can_step_back = not math.isinf(back_s)
    horizon_s = max(pace_s, back_s) if can_step_back else pace_s
    routes = routes_for(horizon_s) if routes_for is not None else None
    seen_from = 0.0 if config.vehicles_yield else None
    soonest = SoonestWalk(0.0, dwa.max_speed_mps)

    def threat(line: np.ndarray, horizon_s: float, crosswalk_m: float):
        # the agent is at the line's start now and at its end at the horizon
        return vehicle_conflict(
            line, vehicles, horizon_s, config, routes, seen_from, crosswalk_m, 0.0, soonest
        )

    def threat_to(spot: np.ndarray):
        # the agent stands at the spot from now until it could have crossed
        return vehicle_conflict(spot, vehicles, pace_s, config, routes, seen_from, math.inf)

    first = threat(ahead_line, pace_s, stretch.crosswalk_m)
    if first is None:
        return None
    ahead_threat = threat(ahead_line, hurry_s, stretch.crosswalk_m)
    options = [(ahead_threat is not None, hurry_s, HURRY, ahead_threat or first)]
    if can_step_back:
        back_threat = threat(samples.between(back_to_s, agent_s_m)[::-1], back_s, math.inf)
        options.append((back_threat is not None, back_s, STEP_BACK, back_threat or first))
    threatened, clear_s, move, vehicle = min(options, key=lambda option: option[:2])
    if threatened and _hold_is_clear(samples, agent_s_m, agent_speed_mps, threat_to, config, dwa):
        return CrossingEscape(HOLD, vehicle.obstacle_id, math.inf)
    back_to = back_to_s if move == STEP_BACK else 0.0
    return CrossingEscape(move, vehicle.obstacle_id, clear_s, back_to)


def _hold_is_clear(samples, agent_s_m, speed_mps, threat_to, config, dwa) -> bool:
    """Whether stopping now, where braking ends, keeps the agent out of every vehicle's way
    while it could otherwise have crossed. Walking on into a car that cannot stop is worse
    than standing short of its path: town10hd reactive 66 at ``04c1889`` hurried towards
    the far lane's car (no kerb was near enough to step back to), the DWA braked at the
    last moment and stood 0.3 m from the car's side as it passed."""
    stop_s_m = agent_s_m + stopping_distance_m(speed_mps, dwa)
    spot = samples.between(agent_s_m, stop_s_m + config.sample_step_m)
    return threat_to(spot) is None
