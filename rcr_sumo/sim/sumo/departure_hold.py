"""The departure hold: a vehicle SUMO inserts onto or right beside the agent is taken out
again and put back once its departure spot is clear.

SUMO's insertion (``MSLane::isInsertionSuccess`` -> ``checkForPedestrians``) looks only at
the persons SUMO has on the insertion lane itself, from the new vehicle's back forward. A
person whose disc reaches over the vehicle's box from another lane is not seen: on the grid
an agent that walked down a road lane and just stepped off its start onto the junction (SUMO
then has it on an internal lane) had a car inserted over it, rear on the lane's first
centimetre (``tests/sim/sumo/test_departures.py``). Standing on the insertion lane itself,
the agent holds SUMO's insertion back by SUMO's own check.

Insertion happens inside SUMO's step, after the vehicles have moved, so nothing in SUMO has
reacted to a vehicle inserted in that step yet: removing it right after the step is a
departure that did not happen. The vehicle keeps its id, type, route, lane, position and
speed, and goes back into SUMO's insertion queue (``vehicle.add`` with ``depart="now"``)
as soon as the agent's disc is ``clearance_m`` clear of the box it had; SUMO's own checks
then apply again, and so does this one.
"""

from __future__ import annotations

from dataclasses import dataclass

from rcr_sumo.sim.interface import MovingObstacle, Pose
from rcr_sumo.sim.safety import clearances_m
from rcr_sumo.sim.sumo.simulation import SUMO_ERRORS
from rcr_sumo.sim.sumo.vehicles import Vehicles


@dataclass(frozen=True)
class HeldDeparture:
    """What a held vehicle needs to depart again, and the box it had when SUMO put it in."""

    vehicle_id: str
    type_id: str
    edges: tuple[str, ...]
    lane_index: int
    lane_position_m: float
    speed_mps: float
    speed_factor: float
    box: MovingObstacle


class DepartureHold:
    """Holds back the vehicles SUMO inserts within ``clearance_m`` of the agent's disc
    (radius ``agent_radius_m``) until the agent is that far from the spot; 0: no hold."""

    def __init__(self, clearance_m: float, agent_radius_m: float, vehicles: Vehicles):
        self._clearance_m = clearance_m
        self._agent_radius_m = agent_radius_m
        self._vehicles = vehicles
        self._api = vehicles.api
        self.held: dict[str, HeldDeparture] = {}
        self.count = 0  # departures held back so far
        self._routes_added = 0

    def release(self, pose: Pose) -> None:
        """Before SUMO's step: queue again the held vehicles whose spot the agent has left."""
        for vehicle_id in sorted(self.held):
            departure = self.held[vehicle_id]
            if self._clearance_to(pose, departure.box) > self._clearance_m:
                del self.held[vehicle_id]
                self._depart_again(departure)

    def check_departed(self, pose: Pose) -> None:
        """After SUMO's step: take out the vehicles it has just inserted too close to the
        agent at ``pose``."""
        if self._clearance_m <= 0:
            return
        departed = set(self._api.simulation.getDepartedIDList())
        if not departed:
            return
        too_close = [
            vehicle
            for vehicle in self._vehicles.around()
            if vehicle.obstacle_id in departed
            and self._clearance_to(pose, vehicle) <= self._clearance_m
        ]
        for vehicle in too_close:
            self._hold(vehicle)
        self._vehicles.forget({vehicle.obstacle_id for vehicle in too_close})

    def _clearance_to(self, pose: Pose, box: MovingObstacle) -> float:
        """Gap [m] between the agent's disc and ``box``."""
        return float(clearances_m(pose.x_m, pose.y_m, self._agent_radius_m, [box])[0])

    def _hold(self, vehicle: MovingObstacle) -> None:
        api, vehicle_id = self._api.vehicle, vehicle.obstacle_id
        self.held[vehicle_id] = HeldDeparture(
            vehicle_id,
            api.getTypeID(vehicle_id),
            tuple(api.getRoute(vehicle_id)),
            api.getLaneIndex(vehicle_id),
            api.getLanePosition(vehicle_id),
            api.getSpeed(vehicle_id),
            api.getSpeedFactor(vehicle_id),
            vehicle,
        )
        api.remove(vehicle_id)
        self.count += 1

    def _depart_again(self, departure: HeldDeparture) -> None:
        # its own route may have gone with it (an embedded route belongs to its vehicle)
        route_id = f"rcr_held_route_{self._routes_added}"
        self._routes_added += 1
        self._api.route.add(route_id, list(departure.edges))
        try:
            self._api.vehicle.add(
                departure.vehicle_id,
                route_id,
                typeID=departure.type_id,
                depart="now",
                departLane=str(departure.lane_index),
                departPos=f"{departure.lane_position_m:.2f}",
                departSpeed=f"{departure.speed_mps:.2f}",
            )
            self._api.vehicle.setSpeedFactor(departure.vehicle_id, departure.speed_factor)
        except SUMO_ERRORS:
            pass  # SUMO refused it back (its route closed meanwhile?): it does not depart
