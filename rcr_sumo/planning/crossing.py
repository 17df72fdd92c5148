"""The crossing guard: may the agent step onto the road or crosswalk ahead now?

The DWA dodges vehicles it sees within its horizon, which is not enough on a carriageway:
a car at 14 m/s covers the DWA's 2 s horizon from 28 m away, and a pedestrian light says
nothing to a cost function. So before each step the navigator asks this guard about the
stretch of road and crosswalk cells its path enters within ``lookahead_m``:

- red signal: wait at the kerb;
- green, but the vehicles it holds may go before the agent could be across (the green's
  rest plus its clearance, against the crossing time at ``walk_speed_mps`` plus
  ``signal_margin_s``): wait for the next green, and go at its start (within
  ``fresh_green_window_s``) even if that green too is short;
- a vehicle that can come within ``clearance_m`` of the agent's line across within the
  crossing time plus ``min_gap_s``: wait. A vehicle whose route the world tells
  (:mod:`rcr_sumo.planning.vehicle_prediction`) is predicted along it, at the fastest its
  speed, acceleration, top speed and red light allow; any other along a straight line at
  its velocity now.

Once on a road or crosswalk cell (or too close to its edge to stop before it) the agent
keeps going whatever the light does: stopping in the middle of a road is the worst choice
(the DWA still dodges). Waiting means stopping ``kerb_margin_m`` before the first cell.

Everything here is a pure function of the path, the labels the agent knows, the vehicles
and the light, so it is tested without a navigator.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from rcr_sumo.errors import require_non_negative, require_positive
from rcr_sumo.maps.semantic_map import Label
from rcr_sumo.planning.dwa import DwaConfig, closest_on_polyline, distance_to_polyline
from rcr_sumo.planning.vehicle_prediction import (
    can_stop_before,
    earliest_close_many_s,
    earliest_close_s,
    first_within,
    path_samples,
)
from rcr_sumo.sim.interface import MovingObstacle, PedestrianSignal, VehicleRoute

TRAFFIC_LABELS = (Label.ROAD, Label.CROSSWALK)


def _traffic_table() -> np.ndarray:
    # a lookup per label value: much cheaper than np.isin on every control step
    table = np.zeros(256, bool)
    table[list(TRAFFIC_LABELS)] = True
    table.setflags(write=False)
    return table


IS_TRAFFIC_LABEL = _traffic_table()

RED_SIGNAL = "red signal"
SIGNAL_ENDING = "signal about to change"
VEHICLE_APPROACHING = "vehicle approaching"

LabelLookup = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class CrossingConfig:
    """When the agent may enter a road or crosswalk; ``enabled=False`` turns the guard off."""

    enabled: bool = True  # false: the agent enters roads and crosswalks unguarded
    min_gap_s: float = 2.0  # vehicles must miss the crossing by this long beyond its end
    clearance_m: float = 1.0  # ...and stay this far from the agent's line across
    # the pace the crossing time is reckoned at: below the DWA's top speed, which turns
    # and dodges slow down
    walk_speed_mps: float = 1.0
    signal_margin_s: float = 2.0  # a green must last the crossing time plus this ...
    fresh_green_s: float = 2.0  # ... unless it began at most this long ago (plus the walk
    # from the hold point to the kerb, see fresh_green_window_s)
    lookahead_m: float = 8.0  # road/crosswalk cells this far along the path are decided on
    max_crossing_m: float = 40.0  # a stretch is followed this far (a walk along a road)
    # The waiting agent's centre stays this far before the stretch, out of the junction's
    # corner: SUMO lets a turning car's body sweep over the walking area there (seen on the
    # grid: a car's rear corner 0.5 m onto the sidewalk hit an agent waiting 0.5 m back).
    kerb_margin_m: float = 3.0
    # ... and this far from any road or crosswalk cell, if the path allows within
    # ``hold_search_m`` further back: a path running along the kerb would otherwise hold the
    # agent beside the crosswalk, where cars crossing it passed within a car's half width.
    kerb_clearance_m: float = 1.5
    hold_search_m: float = 6.0  # (see kerb_clearance_m)
    # An agent that had to stop closer than this to the stretch (it braked late: a vehicle
    # came into view as it stepped on) backs off to this distance before it waits. Right at
    # the edge the simulator may have it on the crossing or in the lane, and its vehicles
    # wait for the agent while the agent waits for them (grid: a car stopped inside the
    # junction for 110 s, tests/sim/sumo/test_crossing_checks.py). 0: it waits where it stops.
    back_off_m: float = 0.8
    # Any vehicle moving faster than this within this distance of the line and closing in on
    # it makes the agent wait, wherever it heads (it may turn into the crossing).
    moving_vehicle_mps: float = 0.5
    moving_vehicle_margin_m: float = 8.0  # (see moving_vehicle_mps)
    vehicle_range_m: float = 50.0  # vehicles this close are considered (<= SUMO's subscription)
    sample_step_m: float = 0.25  # the path is read at this spacing (half a 0.5 m cell)
    # a vehicle's route is its lanes' centre line: its body, cutting a turn or off centre in
    # its lane, comes this much closer to the line than the centre line says
    route_margin_m: float = 0.5
    # a vehicle's body this close to the agent's line is in its way (the agent's radius and
    # a little): a car waiting at its red stop line beside the crosswalk is not
    contact_margin_m: float = 0.5
    # ... and a car held at its red light until the agent is across, only this close (the
    # agent's radius): it will not move
    held_clearance_m: float = 0.3
    # The simulator's vehicles stop for the agent once they see it (SUMO's: on a crossing,
    # a person within their width; on a road lane, a person on a lane they are bound over):
    # a vehicle that could stop in comfort then, after this reaction and this far short of
    # it, is no conflict. False: every vehicle that can be there in time is one.
    vehicles_yield: bool = True
    yield_reaction_s: float = 0.5  # (see vehicles_yield)
    yield_margin_m: float = 2.0  # (see vehicles_yield)
    # On a road a vehicle sees the agent only once it stands in the vehicle's own lane:
    # this close to the lane's centre line (half SUMO's default 3.2 m lane; wider lanes
    # see it sooner, so this errs on the side of late).
    lane_half_width_m: float = 1.6
    prediction_step_s: float = 0.2  # vehicles are predicted at this spacing
    # On the crossing, keep watching: a vehicle that may reach the line ahead before the
    # agent is across (at the reckoned pace) makes it hurry on or step back, whichever
    # clears sooner (rcr_sumo.planning.crossing_watch); hurrying, the DWA weighs speed so.
    watch_on_crossing: bool = True
    # stepping back is an option only this soon after stepping on: further in (a walk along
    # a road), turning round in the lane is worse than going on
    max_step_back_m: float = 3.0
    hurry_weight_speed: float = 2.0  # the DWA's weight_speed while hurrying (see above)
    # A crossing that keeps the agent at its kerb this long (since it was last on a street;
    # reds only once a green passed unused there) is priced for the planner at the wait
    # so far, each second as this many metres more walk, and priced again each time as
    # long again (rcr_sumo.navigation.kerb_waits): another way competes. 0: never priced.
    reroute_after_s: float = 120.0
    waiting_price_m_per_s: float = 1.0  # (see reroute_after_s)
    priced_within_m: float = 15.0  # the street's regions this close to the line are priced

    @property
    def fresh_green_window_s(self) -> float:
        """How long a green counts as just begun: ``fresh_green_s`` to start, plus the walk
        from the hold point to the kerb (else the agent that set off would stop there)."""
        return self.fresh_green_s + self.kerb_margin_m / self.walk_speed_mps

    def __post_init__(self) -> None:
        require_positive(
            self,
            "clearance_m",
            "walk_speed_mps",
            "lookahead_m",
            "max_crossing_m",
            "vehicle_range_m",
            "sample_step_m",
            "prediction_step_s",
        )
        require_non_negative(
            self,
            "min_gap_s",
            "signal_margin_s",
            "fresh_green_s",
            "kerb_margin_m",
            "kerb_clearance_m",
            "hold_search_m",
            "back_off_m",
            "route_margin_m",
            "contact_margin_m",
            "held_clearance_m",
            "yield_reaction_s",
            "yield_margin_m",
            "lane_half_width_m",
            "moving_vehicle_mps",
            "moving_vehicle_margin_m",
            "hurry_weight_speed",
            "max_step_back_m",
            "reroute_after_s",
            "waiting_price_m_per_s",
            "priced_within_m",
        )


@dataclass(frozen=True)
class CrossingStretch:
    """The road/crosswalk cells the path runs through next, measured along the path.

    ``entry_m``/``exit_m``: path distance from the agent to the first traffic cell and to
    the first cell after the stretch; ``line_xy_m``: the path's points across it.
    """

    entry_m: float
    exit_m: float
    line_xy_m: np.ndarray
    on_crossing: bool  # the agent's centre is on a road or crosswalk cell now
    crosswalk: bool  # the stretch starts on a crosswalk (not plain road)
    # how far along the line its first crosswalk part runs (0 if it starts on road)
    crosswalk_m: float = 0.0

    @property
    def length_m(self) -> float:
        return self.exit_m - self.entry_m


@dataclass(frozen=True)
class CrossingDecision:
    wait: bool
    reason: str = ""  # RED_SIGNAL, SIGNAL_ENDING, VEHICLE_APPROACHING or ""
    stretch: CrossingStretch | None = None
    vehicle_id: str = ""  # the vehicle that made the agent wait


@dataclass(frozen=True)
class PathSamples:
    """A path read every ``step_m``: built once per path, so a control step only slices it.

    ``vertex_s_m``: arc length at each vertex; ``s_m``: arc length of each sample ``xy_m``.
    """

    path_xy_m: np.ndarray
    vertex_s_m: np.ndarray
    xy_m: np.ndarray
    s_m: np.ndarray

    @staticmethod
    def of(path_xy_m: np.ndarray, step_m: float) -> PathSamples:
        path = np.asarray(path_xy_m, float).reshape(-1, 2)
        if len(path) < 2:
            return PathSamples(path, np.zeros(len(path)), path, np.zeros(len(path)))
        vertex_s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
        s = np.append(np.arange(0.0, vertex_s[-1], step_m), vertex_s[-1])
        xy = np.stack([np.interp(s, vertex_s, path[:, 0]), np.interp(s, vertex_s, path[:, 1])], 1)
        return PathSamples(path, vertex_s, xy, s)

    def locate(self, xy_m) -> float:
        """Arc length of the path point closest to ``xy_m``."""
        if len(self.path_xy_m) < 2:
            return 0.0
        i, fraction = closest_on_polyline(self.path_xy_m, np.asarray(xy_m, float))
        return float(self.vertex_s_m[i] + fraction * (self.vertex_s_m[i + 1] - self.vertex_s_m[i]))

    def point_at(self, s_m: float) -> np.ndarray:
        path, s = self.path_xy_m, self.vertex_s_m
        return np.array([np.interp(s_m, s, path[:, 0]), np.interp(s_m, s, path[:, 1])])

    def between(self, from_s_m: float, to_s_m: float) -> np.ndarray:
        """The path from arc length ``from_s_m`` to ``to_s_m`` (its vertices in between)."""
        if len(self.path_xy_m) < 2 or to_s_m <= from_s_m:
            return self.point_at(from_s_m)[None] if len(self.path_xy_m) else self.path_xy_m
        inner = self.path_xy_m[(self.vertex_s_m > from_s_m) & (self.vertex_s_m < to_s_m)]
        return np.vstack([self.point_at(from_s_m)[None], inner, self.point_at(to_s_m)[None]])


def hold_distance_m(
    samples: PathSamples,
    agent_s_m: float,
    stretch: CrossingStretch,
    label_at: LabelLookup,
    config: CrossingConfig,
) -> float:
    """How far along the path from the agent it should stop to wait for ``stretch``.

    ``kerb_margin_m`` before the stretch, or further back (up to ``hold_search_m``) to the
    first path point with no road or crosswalk cell the agent knows within
    ``kerb_clearance_m``; never behind the agent (it does not walk back to wait).
    """
    latest_m = stretch.entry_m - config.kerb_margin_m
    if latest_m <= 0:
        return latest_m
    earliest_m = max(0.0, latest_m - config.hold_search_m)  # 0: where the agent stands
    s_ahead = np.append(np.arange(latest_m, earliest_m, -config.sample_step_m), earliest_m)
    points = np.stack([samples.point_at(agent_s_m + s) for s in s_ahead])
    angles = np.linspace(0.0, 2 * np.pi, 12, endpoint=False)
    ring = config.kerb_clearance_m * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    around = points[:, None, :] + ring[None, :, :]  # (candidates, 12, 2)
    labels = label_at(around[..., 0].ravel(), around[..., 1].ravel()).reshape(len(points), -1)
    clear = ~IS_TRAFFIC_LABEL[labels].any(axis=1)
    return float(s_ahead[int(np.argmax(clear))]) if clear.any() else latest_m


def find_stretch(
    samples: PathSamples,
    agent_s_m: float,
    agent_xy_m: tuple[float, float],
    label_at: LabelLookup,
    config: CrossingConfig,
) -> CrossingStretch | None:
    """The next road/crosswalk stretch on the path beyond arc length ``agent_s_m``, or None.

    ``label_at`` gives the labels the agent knows at points (arrays): read afresh each step,
    as the map grows.
    """
    s_all = samples.s_m
    i0 = int(np.searchsorted(s_all, agent_s_m))
    i1 = int(np.searchsorted(s_all, agent_s_m + config.lookahead_m + config.max_crossing_m))
    points, s = samples.xy_m[i0 : i1 + 1], s_all[i0 : i1 + 1] - agent_s_m
    # the agent's own cell is looked up with the path's, in one call
    labels = label_at(
        np.append(points[:, 0], agent_xy_m[0]), np.append(points[:, 1], agent_xy_m[1])
    )
    traffic = IS_TRAFFIC_LABEL[labels]
    on_crossing = bool(traffic[-1])
    labels, traffic = labels[:-1], traffic[:-1]
    if on_crossing:
        first = 0
    else:
        ahead = np.flatnonzero(traffic & (s <= config.lookahead_m))
        if not len(ahead):
            return None
        first = int(ahead[0])
    after = np.flatnonzero(~traffic[first:])
    last = first + int(after[0]) if len(after) else len(s) - 1
    entry_m = 0.0 if on_crossing else float(s[first])
    not_crosswalk = np.flatnonzero(labels[first : last + 1] != Label.CROSSWALK)
    crosswalk_end = first + int(not_crosswalk[0]) if len(not_crosswalk) else last
    return CrossingStretch(
        entry_m,
        float(s[last]),
        points[first : last + 1],
        on_crossing,
        bool(labels[first] == Label.CROSSWALK),
        float(s[crosswalk_end] - s[first]),
    )


def stopping_distance_m(speed_mps: float, dwa: DwaConfig) -> float:
    """How far the agent rolls braking from ``speed_mps`` along the DWA's brake profile
    (:func:`~rcr_sumo.planning.dwa.braking_profile`, summed in plain Python: it runs every
    control step and numpy's overhead would dominate)."""
    drop = dwa.max_accel_mps2 * dwa.dt_s
    steps = math.ceil(dwa.max_speed_mps / drop) + 1
    return sum(max(dwa.min_speed_mps, speed_mps - drop * k) for k in range(1, steps + 1)) * dwa.dt_s


def vehicle_conflict(
    line_xy_m: np.ndarray,
    vehicles: Sequence[MovingObstacle],
    horizon_s: float,
    config: CrossingConfig,
    routes: Mapping[str, VehicleRoute] | None = None,
    seen_from_m: float | None = None,
    crosswalk_m: float = math.inf,
    line_start_s: float | None = None,
) -> MovingObstacle | None:
    """A vehicle that can come within ``clearance_m`` of the line within ``horizon_s``, or
    None: along its route where ``routes`` has one, else along a straight line.

    ``line_start_s``: the agent walks the line from its start (at this time) to its end (at
    ``horizon_s``) at an even pace; a routed vehicle is then in its way only where it can
    reach a part of the line before the agent has passed that part (a car bound for the far
    lanes that gets there after the agent is through them is no conflict). None: the whole
    line must stay clear until ``horizon_s``.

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
            line_xy_m, vehicle, route, horizon_s, config, seen_from_m, crosswalk_m, line_start_s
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
) -> bool:
    """Whether a vehicle driving its route may be in the agent's way before it has crossed:
    its body is on the line now, or its front can come close to the line within the
    horizon (with ``line_start_s``: to a part of the line before the agent is past it),
    unless a red light holds it short of the line all that time or it would stop for the
    agent in comfort."""
    if not len(line_xy_m):
        return False
    s_m, points = path_samples(route, config.sample_step_m)
    distance_m = distance_to_polyline(points, line_xy_m) if len(s_m) else np.zeros(0)
    if route.stop_at_m is not None and route.red_for_s >= horizon_s:
        # held at its red light until the agent is across: only its body in the way counts
        if box_distance_m(vehicle, line_xy_m) < config.held_clearance_m:
            return True
        stops_close_m = first_within(s_m, distance_m, route.width_m / 2 + config.held_clearance_m)
        return stops_close_m is not None and stops_close_m <= route.stop_at_m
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
    line = np.asarray(line_xy_m, float).reshape(-1, 2)
    along_m = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(line, axis=0).T))])
    gap_m = np.hypot(
        near_points[:, None, 0] - line[None, :, 0], near_points[:, None, 1] - line[None, :, 1]
    )
    within = gap_m < reach_m
    if not within.any(axis=1).all():  # a sample near a segment between two line points
        within |= gap_m <= gap_m.min(axis=1, keepdims=True)
    farthest_m = np.where(within, along_m[None, :], -np.inf).max(axis=1)
    share = farthest_m / along_m[-1] if along_m[-1] > 0 else np.ones(len(farthest_m))
    agent_past_s = line_start_s + (horizon_s - line_start_s) * share
    return bool(np.all(earliest_close_many_s(route, near_s_m) > agent_past_s))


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


def committed(stretch: CrossingStretch, stopping_m: float) -> bool:
    """Whether the agent is on the stretch, or too close to stop before it."""
    return stretch.on_crossing or stretch.entry_m < stopping_m


def crossing_horizon_s(stretch: CrossingStretch, config: CrossingConfig) -> float:
    """How long the line must stay clear: the walk to the far side at the reckoned pace,
    plus ``min_gap_s``."""
    return stretch.exit_m / config.walk_speed_mps + config.min_gap_s


def decide_crossing(
    stretch: CrossingStretch | None,
    stopping_m: float,
    vehicles: Sequence[MovingObstacle],
    signal: PedestrianSignal | None,
    config: CrossingConfig,
    routes_for: Callable[[float], Mapping[str, VehicleRoute]] | None = None,
) -> CrossingDecision:
    """Go or wait before ``stretch`` (see the module docstring for the rules).

    ``stopping_m``: how far the agent needs to stop from its current speed; an agent that
    can no longer stop before the stretch is committed, like one already on it.
    ``routes_for(horizon_s)``: where the vehicles are going within the horizon (those without
    a route are predicted along a straight line); asked only when the light lets the agent go.
    """
    if not config.enabled or stretch is None:
        return CrossingDecision(False, stretch=stretch)
    if committed(stretch, stopping_m):
        return CrossingDecision(False, stretch=stretch)
    # From here to the far side at the reckoned pace (the approach is part of it: the light
    # and the traffic must allow the whole walk, not only the part on the road).
    crossing_s = stretch.exit_m / config.walk_speed_mps
    if signal is not None:
        if not signal.green:
            return CrossingDecision(True, RED_SIGNAL, stretch)
        # The walk should end before the vehicles this green holds may go: the green's rest
        # plus the clearance after it. Where even a whole green is too short for it (a
        # 10 s green before a 26 m walk through a junction), a green that has just begun
        # is the best chance there will be: requiring more, agents waited out whole
        # episodes at one kerb.
        to_switch = signal.seconds_to_switch
        too_short = to_switch is not None and (
            to_switch + signal.clearance_s < crossing_s + config.signal_margin_s
        )
        since = signal.seconds_since_switch
        fresh = since is not None and since <= config.fresh_green_window_s
        if too_short and not fresh:
            return CrossingDecision(True, SIGNAL_ENDING, stretch)
    horizon_s = crossing_horizon_s(stretch, config)
    routes = routes_for(horizon_s) if routes_for is not None and vehicles else None
    vehicle = vehicle_conflict(
        stretch.line_xy_m,
        vehicles,
        horizon_s,
        config,
        routes,
        stretch.entry_m if config.vehicles_yield else None,
        stretch.crosswalk_m,
        stretch.entry_m / config.walk_speed_mps + config.min_gap_s,
    )
    if vehicle is not None:
        return CrossingDecision(True, VEHICLE_APPROACHING, stretch, vehicle.obstacle_id)
    return CrossingDecision(False, stretch=stretch)

