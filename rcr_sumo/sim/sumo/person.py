"""The agent as SUMO's person: added on the home edge, moved onto lanes and crossings.

How the person is moved (measured with SUMO 1.28, see ../shared/notes/sumo.md and
tests/sim/sumo/test_person.py):

- the person lives on a lone pedestrian "home" edge far away from the town, added to a
  derived copy of the net (:func:`rcr_sumo.sim.sumo.home_net.home_net`); its route is that
  edge and a very long waiting stage, so it never arrives anywhere and never vanishes;
- each step ``person.moveToXY`` places it with ``keepRoute``
  (:func:`rcr_sumo.sim.sumo.placement.keep_route_for`)
  - 6 (free, mapped onto any lane) while the agent stands on a road lane: vehicles in that
    lane see it and stop;
  - 0 (mapped onto a pedestrian lane: the crossing's, named in the call) while it stands on
    a crossing: the person is then on the crossing lane itself and vehicles stop at the stop
    line; keepRoute 6 would map it onto a vehicle's internal lane up to 0.5 m away;
  - 3 (free, keep the home route) elsewhere: exact anywhere, seen by no vehicle. That
    includes a junction's interior off its crossings: keepRoute 6 there maps the person onto
    curved internal lanes up to 0.5 m away, so vehicles inside a junction do not see it;
- after leaving a road or crossing, its route is reset to the home edge, otherwise
  keepRoute 3 snaps it up to 2.8 m towards the ends of the road edge it was mapped onto;
  on a crossing it is reset before every move (see
  :func:`rcr_sumo.sim.sumo.placement.must_return_home` for the segfaults this avoids).

SUMO then has the person where the bridge put it: 0 cm over long walks on grid and
downtown, at most 11 cm (one step of 90 000, at a bend of a road lane's polyline, keepRoute
6) in random walks on the four shipped nets; :class:`PlacementRecord` keeps count.
keepRoute 2 and 6 segfaulted on nets with walking areas in the notes' runs (none of those
random walks crashed); a segfault kills the process, so episodes run in worker processes
(:mod:`rcr_sumo.sim.worker`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from rcr_sumo.errors import SimulationError
from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.sumo.config import SumoConfig
from rcr_sumo.sim.sumo.footprints import has_passed, sumo_angle_deg, within
from rcr_sumo.sim.sumo.home_net import HOME_EDGE_ID, HOME_EDGE_LENGTH_M
from rcr_sumo.sim.sumo.placement import (
    KEEP_ROUTE_FREE_ANY_LANE,
    KEEP_ROUTE_FREE_HOME,
    KEEP_ROUTE_SNAP,
    keep_route_for,
    must_return_home,
)
from rcr_sumo.sim.sumo.simulation import SUMO_ERRORS
from rcr_sumo.sim.sumo.street_index import StreetIndex
from rcr_sumo.sim.sumo.vehicle_routes import VehicleRoutes
from rcr_sumo.sim.sumo.vehicles import Vehicles

AGENT_PERSON_ID = "rcr_agent"
AGENT_TYPE_ID = "rcr_agent_type"
WAITING_S = 1.0e7  # the home stage's wait: longer than any episode
# A vehicle this close to the agent that will drive over a road lane under it picks the lane
# SUMO puts the person on (AgentPerson._threatened_lane), looking this many lanes ahead.
LANE_THREAT_RANGE_M = 30.0
LANES_AHEAD = 4


@dataclass
class PlacementRecord:
    """How well SUMO has kept the person where it was put, so far."""

    max_error_m: float = 0.0  # the largest distance of SUMO's person from the agent
    misses: int = 0  # steps where that distance was over SumoConfig.placement_tolerance_m
    keep_route_counts: dict[int, int] = field(default_factory=dict)  # moves by keepRoute mode


class AgentPerson:
    """The agent's person in SUMO, and how well SUMO keeps it where it is put."""

    def __init__(self, config: SumoConfig, vehicles: Vehicles, routes: VehicleRoutes):
        self._config = config
        self._vehicles = vehicles
        self._api = vehicles.api
        self._routes = routes
        self._index: StreetIndex | None = None
        self._keep_route = KEEP_ROUTE_FREE_HOME
        self.road_lane = ""  # the road lane the last move named ("" off the roads)
        self.record = PlacementRecord()

    def add(self, home_edge_id: str, index: StreetIndex) -> None:
        """The person on the home edge, waiting there for good; it departs in SUMO's next
        step, and only then may it be moved."""
        self._index = index
        types = self._api.vehicletype
        types.copy("DEFAULT_PEDTYPE", AGENT_TYPE_ID)
        diameter_m = 2 * self._config.agent_radius_m
        types.setLength(AGENT_TYPE_ID, diameter_m)
        # A car passes a person whose width does not overlap its own, to the centimetre: on
        # village (full, episodes 18 and 19) cars drove into an agent standing 1.1 m off its
        # lane's centre, the disc 0.1 m into the car's path. A driver keeps a margin.
        margin_m = self._config.agent_lateral_margin_m
        types.setWidth(AGENT_TYPE_ID, diameter_m + 2 * margin_m)
        types.setMinGap(AGENT_TYPE_ID, 0.0)
        self._api.person.add(AGENT_PERSON_ID, home_edge_id, 0.0, typeID=AGENT_TYPE_ID)
        self._api.person.appendWaitingStage(AGENT_PERSON_ID, WAITING_S)

    def place(self, pose: Pose, agent: Pose) -> None:
        """Move the person to ``pose`` (the agent is at ``agent`` until this step ends)."""
        assert self._index is not None
        keep_route = keep_route_for(self._index, pose)
        try:
            lane = self._lane_hint(pose, agent, keep_route)
            if must_return_home(self._keep_route, keep_route, lane, self._road_id):
                self._return_home()
            self._api.person.moveToXY(
                AGENT_PERSON_ID, lane, pose.x_m, pose.y_m, sumo_angle_deg(pose.yaw_rad),
                keep_route,
            )
        except SUMO_ERRORS as error:
            raise SimulationError(
                f"SUMO could not place the agent at ({pose.x_m:.2f}, {pose.y_m:.2f}) with "
                f"keepRoute {keep_route}: {error}"
            ) from error
        self._keep_route = keep_route
        self.road_lane = lane if keep_route == KEEP_ROUTE_FREE_ANY_LANE else ""
        counts = self.record.keep_route_counts
        counts[keep_route] = counts.get(keep_route, 0) + 1

    def check_placement(self, pose: Pose) -> None:
        """Count how far SUMO has the person from ``pose`` after the step."""
        try:
            x, y = self._api.person.getPosition(AGENT_PERSON_ID)
        except SUMO_ERRORS as error:
            raise SimulationError(f"the agent vanished from SUMO: {error}") from error
        error_m = math.hypot(x - pose.x_m, y - pose.y_m)
        record = self.record
        record.max_error_m = max(record.max_error_m, error_m)
        if error_m > self._config.placement_tolerance_m:
            record.misses += 1

    def position(self) -> tuple[float, float]:
        x, y = self._api.person.getPosition(AGENT_PERSON_ID)
        return float(x), float(y)

    def lane(self) -> str:
        return self._api.person.getLaneID(AGENT_PERSON_ID)

    def _road_id(self) -> str:
        return self._api.person.getRoadID(AGENT_PERSON_ID)

    def _lane_hint(self, pose: Pose, agent: Pose, keep_route: int) -> str:
        """The lane for SUMO to put the person on ("": SUMO chooses): the crossing's for a
        keepRoute 0 move onto it, the road lane under the person for keepRoute 6.

        Unnamed, SUMO maps a point by distance and by the person's heading against each
        lane's; a named lane gets a bonus and wins wherever the point is on it. Both known
        crashes of that choice are gone: walking a crossing against its lane's direction,
        the walking area at its end won up to about 2 m in, with a route (walking area,
        walking area) of SUMO's making, and libsumo segfaulted in the next step (downtown
        reactive episode 37); and keepRoute 6 on a road put the person on a bicycle path
        beside it, and SUMO stopped: "could not find sidewalk on edge" (downtown full
        episode 71). On a crossing the person now stays on it, where vehicles yield to it.
        """
        index = self._index
        if keep_route == KEEP_ROUTE_FREE_ANY_LANE:
            return self._threatened_lane(pose, agent, index.road_lanes_at(pose.x_m, pose.y_m))
        if keep_route != KEEP_ROUTE_SNAP:
            return ""
        crossing = index.crossing_at(pose.x_m, pose.y_m)
        return "" if crossing is None else index.geometry.crossing_lane_ids[crossing]

    def _threatened_lane(self, pose: Pose, agent: Pose, lanes: list[str]) -> str:
        """Of the road lanes under the agent ("" for none), the one the nearest vehicle coming
        at it will drive on: SUMO puts a person on one lane, and only vehicles whose way
        runs over that lane see it. In a junction the internal lanes overlap; on the deepest
        one, a car on another that had stopped for the agent drove on into it once the
        agent's point moved to a third (downtown episode 1, known map). Without a vehicle
        coming, the lane the agent is deepest inside."""
        if len(lanes) <= 1:
            return lanes[0] if lanes else ""
        candidates, best, best_m = set(lanes), lanes[0], math.inf
        for vehicle in within(self._vehicles.around(), agent, LANE_THREAT_RANGE_M):
            distance_m = math.hypot(vehicle.x_m - pose.x_m, vehicle.y_m - pose.y_m)
            if distance_m >= best_m or has_passed(vehicle, pose):
                continue
            try:
                lane = self._vehicles.lane_of(vehicle.obstacle_id)
                ahead = [lane, *self._routes.lanes_ahead(vehicle.obstacle_id, lane)[:LANES_AHEAD]]
            except SUMO_ERRORS:
                continue
            hit = next((name for name in ahead if name in candidates), None)
            if hit is not None:
                best, best_m = hit, distance_m
        return best

    def _return_home(self) -> None:
        """Make the home edge the route again (keepRoute 0/6 replaced it by a town lane)."""
        person = self._api.person
        person.appendWalkingStage(AGENT_PERSON_ID, [HOME_EDGE_ID], HOME_EDGE_LENGTH_M / 2)
        person.appendWaitingStage(AGENT_PERSON_ID, WAITING_S)
        person.removeStage(AGENT_PERSON_ID, 0)
