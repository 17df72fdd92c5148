"""Where each vehicle goes: the lanes ahead of it through the junctions, and the red light
(its own, or its leader's) that holds it. The geometry is :mod:`.vehicle_paths`."""

from __future__ import annotations

from collections.abc import Sequence

from rcr_sumo.sim.interface import VehicleRoute
from rcr_sumo.sim.sumo.simulation import SUMO_ERRORS
from rcr_sumo.sim.sumo.traffic_lights import TrafficLights
from rcr_sumo.sim.sumo.vehicle_paths import cut_from, join_shapes

# A queue held by a red light is followed this far and this many vehicles back.
QUEUE_LOOKAHEAD_M = 60.0
QUEUE_DEPTH = 8
# vType jmStoplineGap's default: a vehicle at a red light stops this far before its stop line
STOPLINE_GAP_M = 1.0
# A vehicle braking for its red at its own deceleration needs no more room than it has; one
# that would need more than this beyond it (it has not braked) may run the light.
RED_RUNNING_SLACK_M = 1.0

Holds = dict[str, tuple[float | None, float]]  # vehicle -> (stop at [m], for [s])


class VehicleRoutes:
    """Vehicles' routes ahead from SUMO; lane shapes and junction chains read once each."""

    def __init__(self, lights: TrafficLights):
        self._lights = lights
        self._api = lights.api
        self._lanes: dict[str, tuple[tuple, float]] = {}  # lane -> (shape, speed limit)
        self._successor: dict[str, str] = {}  # internal lane -> the lane it leads into

    def routes(self, vehicle_ids: Sequence[str], horizon_s: float) -> dict[str, VehicleRoute]:
        """Where each vehicle goes within ``horizon_s``: its front bumper's path along the
        lanes its route takes (SUMO's best lanes, through each junction's internal lanes),
        its top speed there, its acceleration, and its red light ahead. A vehicle SUMO
        cannot tell about (gone, or off any lane) has none."""
        routes, holds = {}, {}
        for vid in vehicle_ids:
            try:
                routes[vid] = self._route(vid, horizon_s, holds)
            except (*SUMO_ERRORS, LookupError):
                continue
        return routes

    def _route(self, vid: str, horizon_s: float, holds: Holds) -> VehicleRoute:
        vehicle = self._api.vehicle
        lane = vehicle.getLaneID(vid)
        if not lane:
            raise LookupError(vid)
        lanes = [lane, *self.lanes_ahead(vid, lane)]
        speed_mps = vehicle.getSpeed(vid)
        limit_mps = max(self._lane(name)[1] for name in lanes) * vehicle.getSpeedFactor(vid)
        top_mps = max(speed_mps, min(limit_mps, vehicle.getMaxSpeed(vid)))
        here = cut_from(self._lane(lane)[0], vehicle.getLanePosition(vid))
        shapes = [here, *(self._lane(name)[0] for name in lanes[1:])]
        stop_at_m, red_s = self._held_by_red(vid, holds)
        return VehicleRoute(
            vid, join_shapes(shapes, top_mps * horizon_s), speed_mps, top_mps,
            vehicle.getAccel(vid), vehicle.getLength(vid), vehicle.getWidth(vid),
            vehicle.getDecel(vid), stop_at_m, red_s, vehicle.getAcceleration(vid),
        )

    def lanes_ahead(self, vid: str, lane: str) -> list[str]:
        """The lanes after ``lane`` on the vehicle's way: the rest of the junction it is in,
        then for each link ahead its internal lanes and the lane it leads into."""
        lanes = self._through_junction(lane) if lane.startswith(":") else []
        for link in self._api.vehicle.getNextLinks(vid):
            into, via = link[0], link[4]  # (lane, priority, open, foe, via, state, ...)
            if into in lanes:
                continue
            lanes += [via, *self._through_junction(via)] if via else []
            if not lanes or lanes[-1] != into:
                lanes.append(into)
        return [name for name in lanes if name]

    def _through_junction(self, internal_lane: str) -> list[str]:
        """The lanes an internal lane leads into up to and including the first normal lane
        (a junction may chain internal lanes)."""
        chain, lane = [], internal_lane
        while lane.startswith(":") and len(chain) < 8:
            if lane not in self._successor:
                links = self._api.lane.getLinks(lane)
                self._successor[lane] = links[0][0] if links else ""
            lane = self._successor[lane]
            if not lane:
                break
            chain.append(lane)
        return chain

    def _lane(self, lane: str) -> tuple[tuple, float]:
        """(shape, speed limit) of a lane, read once."""
        if lane not in self._lanes:
            self._lanes[lane] = (
                tuple(self._api.lane.getShape(lane)), self._api.lane.getMaxSpeed(lane)
            )
        return self._lanes[lane]

    def _held_by_red(self, vid: str, known: Holds, depth: int = 0) -> tuple[float | None, float]:
        """(how far its front can go, for how long) of a vehicle held by a red light: its own
        (:meth:`_red_light_ahead`), or its leader's: a car queued behind one waiting at red
        gets no further than its leader can until that light changes. (None, 0) if none."""
        if vid in known:
            return known[vid]
        stop_at_m, red_s = self._red_light_ahead(vid)
        vehicle = self._api.vehicle
        leader = vehicle.getLeader(vid, QUEUE_LOOKAHEAD_M) if depth < QUEUE_DEPTH else None
        if leader and leader[0]:
            leader_stop_m, leader_red_s = self._held_by_red(leader[0], known, depth + 1)
            queued_m = None if leader_stop_m is None else max(0.0, leader[1]) + leader_stop_m
            if queued_m is not None and (stop_at_m is None or queued_m < stop_at_m):
                stop_at_m, red_s = queued_m, leader_red_s
        known[vid] = (stop_at_m, red_s)
        return stop_at_m, red_s

    def _red_light_ahead(self, vid: str) -> tuple[float | None, float]:
        """(how far its front can go, seconds the light stays red) of the vehicle's next
        light if that shows it red now and it can still stop there at its deceleration, else
        (None, 0). SUMO stops a vehicle ``STOPLINE_GAP_M`` short of the stop line."""
        upcoming = self._api.vehicle.getNextTLS(vid)
        if not upcoming:
            return None, 0.0
        tls_id, link_index, distance_m, state = upcoming[0]
        if state not in "ru":
            return None, 0.0
        stop_at_m = max(0.0, float(distance_m) - STOPLINE_GAP_M)
        vehicle = self._api.vehicle
        speed_mps, decel_mps2 = vehicle.getSpeed(vid), vehicle.getDecel(vid)
        braking_m = speed_mps**2 / (2 * decel_mps2) if decel_mps2 > 0 else float("inf")
        if braking_m > stop_at_m + RED_RUNNING_SLACK_M:
            # too fast to stop there in comfort: it did not brake for the red (a late
            # yellow's dilemma, or a driver running the light), so it is not held by it
            return None, 0.0
        red_s = self._lights.phase_now(tls_id).red_for_s(link_index)
        return stop_at_m, red_s
