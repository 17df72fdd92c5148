"""The vehicles around the agent: SUMO's context subscription on its person, read once a step.

SUMO measures a context subscription's range to a vehicle's front bumper, the bridge to its
centre: the subscription reaches :data:`SUBSCRIPTION_MARGIN_M` further, and the world cuts
the result to the range asked for (:func:`rcr_sumo.sim.sumo.footprints.within`).
"""

from __future__ import annotations

import math

from traci import constants

from rcr_sumo.sim.interface import MovingObstacle
from rcr_sumo.sim.sumo.footprints import VehicleTrails, vehicle_obstacle
from rcr_sumo.sim.sumo.simulation import Simulation

# half the longest vehicle SUMO defines by default, a 16.5 m trailer, plus slack
SUBSCRIPTION_MARGIN_M = 10.0

_VEHICLE_VARIABLES = (
    constants.VAR_POSITION,
    constants.VAR_ANGLE,
    constants.VAR_SPEED,
    constants.VAR_LENGTH,
    constants.VAR_WIDTH,
)


class Vehicles:
    """The vehicles SUMO reports near the agent's person, as footprints (see footprints.py)."""

    def __init__(self, simulation: Simulation):
        self._simulation = simulation
        self.api = simulation.api
        self._person_id = ""
        self._trails = VehicleTrails()
        self._around: list[MovingObstacle] = []  # as of _around_at_s
        self._around_at_s = math.nan

    def subscribe(self, person_id: str, range_m: float) -> None:
        """Have SUMO gather the vehicles within ``range_m`` of the person's centre."""
        self._person_id = person_id
        self.api.person.subscribeContext(
            person_id,
            constants.CMD_GET_VEHICLE_VARIABLE,
            range_m + SUBSCRIPTION_MARGIN_M,
            list(_VEHICLE_VARIABLES),
        )

    def around(self) -> list[MovingObstacle]:
        """The subscribed vehicles now, by id; each one's rear on its trail."""
        # The navigator, the safety check and the recorder each ask every step: convert
        # SUMO's subscription results once per SUMO step.
        now_s = self._simulation.sumo_time_s
        if self._around_at_s != now_s:
            results = self.api.person.getContextSubscriptionResults(self._person_id)
            position, angle, speed, length, width = _VEHICLE_VARIABLES
            trails = self._trails
            trails.update(
                {vid: v[position] for vid, v in results.items()},
                {vid: v[length] for vid, v in results.items()},
                {vid: v[angle] for vid, v in results.items()},
            )
            self._around = [
                vehicle_obstacle(
                    vid, v[position], v[angle], v[speed], v[length], v[width],
                    trails.rear(vid, v[position], v[length]),
                )
                for vid, v in sorted(results.items())
            ]
            self._around_at_s = now_s
        return self._around

    def forget(self, vehicle_ids: set[str]) -> None:
        """Leave out of this step's vehicles those just taken out of SUMO (the departure
        hold): the subscription's results still list them until the next step."""
        if vehicle_ids:
            self.around()
            self._around = [v for v in self._around if v.obstacle_id not in vehicle_ids]

    def every(self) -> list[MovingObstacle]:
        """Every vehicle in the simulation, read one by one (slow: for checks only).

        Those near the agent get their rear from the trail kept for them (as in
        :meth:`around`); the others lie along SUMO's angle.
        """
        self.around()  # brings the trails up to this step
        vehicle = self.api.vehicle
        obstacles = []
        for vid in vehicle.getIDList():
            front, length_m = vehicle.getPosition(vid), vehicle.getLength(vid)
            obstacles.append(
                vehicle_obstacle(
                    vid, front, vehicle.getAngle(vid), vehicle.getSpeed(vid), length_m,
                    vehicle.getWidth(vid), self._trails.rear(vid, front, length_m),
                )
            )
        return obstacles

    def count(self) -> int:
        return self.api.vehicle.getIDCount()

    def lane_of(self, vehicle_id: str) -> str:
        return self.api.vehicle.getLaneID(vehicle_id)
