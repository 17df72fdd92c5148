"""The lane-change hold: vehicles beside and behind the agent on its road keep their lanes.

SUMO's lane changing does not look at persons (eclipse-sumo/sumo#3242, #7026): on village
(full, episode 2) a car overtook in the next lane and changed back into the agent's lane
4.6 m behind it at 17 m/s. A driver who sees a person in the lane does not do that.
"""

from __future__ import annotations

from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.sumo.footprints import ahead_of_rear_m, within
from rcr_sumo.sim.sumo.simulation import SUMO_ERRORS
from rcr_sumo.sim.sumo.streets import edge_of_lane
from rcr_sumo.sim.sumo.vehicles import Vehicles

# SUMO's laneChangeMode with every reason to change lanes switched off
NO_LANE_CHANGES = 0
# a held vehicle has passed the agent once its rear is this far beyond the agent's disc
# (SUMO changes lanes in one step: the whole body moves over at once)
PASSED_AGENT_M = 2.0


class LaneChangeHold:
    """While the agent is on a road lane, the vehicles on the other lanes of its edge within
    ``range_m`` that have not yet passed it change no lanes (SUMO's laneChangeMode 0); each
    gets its own mode back once it has passed, is out of range, or the agent has left the
    road. ``range_m`` 0: no hold."""

    def __init__(self, range_m: float, agent_radius_m: float, vehicles: Vehicles):
        self._range_m = range_m
        self._agent_radius_m = agent_radius_m
        self._vehicles = vehicles
        self._api = vehicles.api
        self._held_modes: dict[str, int] = {}  # vehicle -> its own mode

    def update(self, pose: Pose, road_lane: str) -> None:
        """Hold and release for the agent at ``pose`` on ``road_lane`` ("": off the roads)."""
        held = self._held_modes
        on_road = bool(road_lane) and self._range_m > 0
        hold = self._vehicles_to_hold(pose, road_lane) if on_road else set()
        for vehicle_id in sorted(set(held) - hold):
            mode = held.pop(vehicle_id)
            try:
                self._api.vehicle.setLaneChangeMode(vehicle_id, mode)
            except SUMO_ERRORS:
                pass  # it has left the simulation
        for vehicle_id in sorted(hold - set(held)):
            held[vehicle_id] = self._api.vehicle.getLaneChangeMode(vehicle_id)
            self._api.vehicle.setLaneChangeMode(vehicle_id, NO_LANE_CHANGES)

    def _vehicles_to_hold(self, pose: Pose, road_lane: str) -> set[str]:
        """The vehicles on the other lanes of the agent's edge, in range, not yet past it."""
        edge = edge_of_lane(road_lane)
        passed_m = -(self._agent_radius_m + PASSED_AGENT_M)
        hold = set()
        for vehicle in within(self._vehicles.around(), pose, self._range_m):
            lane = self._vehicles.lane_of(vehicle.obstacle_id)
            if lane == road_lane or edge_of_lane(lane) != edge:
                continue
            if ahead_of_rear_m(vehicle, pose) > passed_m:
                hold.add(vehicle.obstacle_id)
        return hold
