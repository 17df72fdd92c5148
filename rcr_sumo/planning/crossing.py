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
from rcr_sumo.planning.dwa import DwaConfig
from rcr_sumo.planning.path_samples import PathSamples
from rcr_sumo.planning.vehicle_conflicts import SoonestWalk, vehicle_conflict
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
    # A vehicle whose body is past every part of the agent's line it comes near, min_gap_s
    # before the agent could be at the first of them (walking at its top speed), is no
    # conflict, if it gets past braking this much harder than it is braking now. Without
    # this, every car that could slow down and be at the line when the agent is counts,
    # however fast it is passing now (turning cars at 7-14 m/s past town10hd's :719_c2).
    # SUMO's dawdling (sigma 0.5 of 2.6 m/s2) slows a car for a step, not for seconds:
    # 0.5 m/s2 kept up over a pass of a few seconds is more than it does. A car braking
    # for the agent, a turn or a queue shows it in its acceleration now. False: no vehicle
    # is excused so.
    passing_excused: bool = True
    passing_decel_mps2: float = 0.5  # (see passing_excused)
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
            "passing_decel_mps2",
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
    top_speed_mps: float | None = None,
) -> CrossingDecision:
    """Go or wait before ``stretch`` (see the module docstring for the rules).

    ``stopping_m``: how far the agent needs to stop from its current speed; an agent that
    can no longer stop before the stretch is committed, like one already on it.
    ``routes_for(horizon_s)``: where the vehicles are going within the horizon (those without
    a route are predicted along a straight line); asked only when the light lets the agent go.
    ``top_speed_mps``: the agent's top speed (the soonest it can be on the line); None: no
    vehicle is excused for passing first.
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
        None if top_speed_mps is None else SoonestWalk(stretch.entry_m, top_speed_mps),
    )
    if vehicle is not None:
        return CrossingDecision(True, VEHICLE_APPROACHING, stretch, vehicle.obstacle_id)
    return CrossingDecision(False, stretch=stretch)

