"""SUMO's vehicle classes (``vClass``) as rcr-sumo sorts them: which lanes are roads.

A lane's permissions are a set of these class names (sumolib's ``lane.getPermissions()``;
SUMO's list: ``src/utils/common/SUMOVehicleClass.h``). Two questions are asked of them,
and they need different sets:

- the map (the rasteriser, the street grid): may a vehicle that a pedestrian must keep
  clear of drive here? Then the lane is road, also where pedestrians may walk on it too
  (shared space). Every motor vehicle counts, the special ones included (a footpath open
  to ambulances and the police), and every train: :data:`ROAD_VEHICLE_CLASSES`.
- the SUMO bridge: is this a lane of everyday motor traffic, on which SUMO puts the person
  (keepRoute 6) so that its vehicles see it? Only :data:`MOTOR_TRAFFIC_CLASSES`: SUMO
  stopped with "could not find sidewalk on edge" where the person was put on a bicycle
  path (village), and a bicycle path that also lets emergency vehicles through is still
  no lane SUMO's traffic drives on.

Bicycles, wheelchairs and scooters (pedestrians' neighbours), ships, aircraft, drones, the
abstract ``ignoring`` and the ``custom`` classes are neither.
"""

from __future__ import annotations

# Everyday motor traffic: what a road lane is built for.
MOTOR_TRAFFIC_CLASSES = frozenset(
    {
        "passenger",
        "hov",
        "taxi",
        "bus",
        "coach",
        "delivery",
        "truck",
        "trailer",
        "motorcycle",
        "moped",
        "evehicle",
    }
)
# Access classes: they only let special vehicles use a lane that may be closed to the rest.
SPECIAL_ACCESS_CLASSES = frozenset({"private", "emergency", "authority", "army", "vip"})
RAIL_CLASSES = frozenset({"tram", "rail_urban", "rail", "rail_electric", "rail_fast"})
# Any vehicle a pedestrian must keep clear of: a lane allowing one is road on the map.
ROAD_VEHICLE_CLASSES = MOTOR_TRAFFIC_CLASSES | SPECIAL_ACCESS_CLASSES | RAIL_CLASSES
