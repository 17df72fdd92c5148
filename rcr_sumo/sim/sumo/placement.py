"""How the agent's person is put where the agent is: the choices ``person.moveToXY`` gets.

No libsumo here: :mod:`rcr_sumo.sim.sumo.person` asks SUMO and moves the person; this
module decides, from where the agent is and where SUMO has the person, which keepRoute
mode a move takes and when the person's route must be the home edge again first.
"""

from __future__ import annotations

import re
from collections.abc import Callable

from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.sumo.street_index import StreetIndex
from rcr_sumo.sim.sumo.streets import edge_of_lane

# person.moveToXY keepRoute codes (bit 0 keep route, bit 1 leave the lanes, bit 2 any lane)
KEEP_ROUTE_SNAP = 0
KEEP_ROUTE_FREE_HOME = 3
KEEP_ROUTE_FREE_ANY_LANE = 6

_WALKING_AREA_SUFFIX = re.compile(r"_w\d+$")  # SUMO's walking area edge ids: ":J_w0"
_CROSSING_SUFFIX = re.compile(r"_c\d+$")  # and its crossings': ":J_c0"


def keep_route_for(index: StreetIndex, pose: Pose) -> int:
    """keepRoute 0 on a crossing, 6 on a road lane, 3 anywhere else."""
    if index.crossing_at(pose.x_m, pose.y_m) is not None:
        return KEEP_ROUTE_SNAP
    if index.on_road(pose.x_m, pose.y_m):
        return KEEP_ROUTE_FREE_ANY_LANE
    return KEEP_ROUTE_FREE_HOME


def must_return_home(previous: int, keep_route: int, lane: str, road_id: Callable[[], str]) -> bool:
    """Whether the person's route must be the home edge again before a ``keep_route`` move
    onto ``lane`` after a ``previous`` one; ``road_id``: the edge SUMO has the person on
    (asked only when it matters).

    From the home route: any change of mode away from keepRoute 6 or 0, every move while
    SUMO has the person on a walking area (or, under keepRoute 6, on a crossing), and a
    keepRoute 6 move onto another road edge than SUMO's (from the old edge's route, cars on
    the new road did not brake for it). Without, libsumo segfaulted in its next step on
    downtown: switching 6 <-> 0 directly (a walk along a crosswalk into the road, as full
    relaxation does), and a keepRoute 0 move from the route the previous one made (walking
    area, crossing, walking area) as the person stepped off the crossing onto the walking
    area. Not on a crossing: from a fresh home route every step, vehicles drove through a
    person standing on it (in its middle, and within 1.5 m of its ends, where every move was
    from home until the crossing's lane was named in each move: downtown full episode 1 on
    the known map, a car following the agent onto the crosswalk).
    """
    if previous == KEEP_ROUTE_FREE_HOME:
        return False
    if keep_route != previous:
        return True
    road = road_id()
    return on_pedestrian_junction_edge(road, keep_route) or changes_road_edge(
        keep_route, lane, road
    )


def on_pedestrian_junction_edge(road_id: str, keep_route: int) -> bool:
    """Whether SUMO has the person on a walking area (``:<junction>_w<n>``), or on a
    crossing (``:<junction>_c<n>``) while it is free to take any lane (keepRoute 6).

    keepRoute 6 can map a point of a road lane that overlaps a junction's corner onto
    the walking area there, with a route (road, crossing) of its own making; on
    town10hd the person sat there 67 steps, then libsumo segfaulted. It can also map a
    road point beside a crossing onto the crossing, with a route (walking area, walking
    area) of its own: on downtown, the next keepRoute 6 move segfaulted. From the home
    route each time, neither did. (keepRoute 0 on a crossing keeps its route: reset
    there every step, vehicles drove through a person standing on it.)
    """
    if not road_id.startswith(":"):
        return False
    if _WALKING_AREA_SUFFIX.search(road_id) is not None:
        return True
    return keep_route == KEEP_ROUTE_FREE_ANY_LANE and (
        _CROSSING_SUFFIX.search(road_id) is not None
    )


def changes_road_edge(keep_route: int, lane: str, road_id: str) -> bool:
    """Whether a keepRoute 6 move goes onto another edge than the one SUMO has the person
    on (a junction's internal lane and the road beyond it are two).

    Walked on from a junction's internal lane with the route SUMO had extended, the
    person was on the next road lane for SUMO, but the cars on that lane drove into it
    without braking (downtown full episode 3: from 19 m behind, at 12 m/s). From the
    home route, they stop behind it.
    """
    return keep_route == KEEP_ROUTE_FREE_ANY_LANE and edge_of_lane(lane) != road_id
