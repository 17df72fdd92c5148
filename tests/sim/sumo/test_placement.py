"""Which keepRoute mode a move takes and when the person's route goes home first (no SUMO).

Grid's northbound edge ``B0B1`` drives at x in [100, 103.2] (sidewalk east of it); its
crossing ``:B1_c2`` spans y in [92.8, 96.8] south of junction B1.
"""

from __future__ import annotations

import pytest

from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.sumo.placement import (
    KEEP_ROUTE_FREE_ANY_LANE,
    KEEP_ROUTE_FREE_HOME,
    KEEP_ROUTE_SNAP,
    keep_route_for,
    must_return_home,
)
from rcr_sumo.sim.sumo.street_index import StreetIndex
from rcr_sumo.sim.sumo.streets import StreetGeometry
from tests.sim.sumo.helpers import GRID_NET

ROAD, CROSSING, HOME = KEEP_ROUTE_FREE_ANY_LANE, KEEP_ROUTE_SNAP, KEEP_ROUTE_FREE_HOME


def _unasked() -> str:
    raise AssertionError("where SUMO has the person did not matter here")


@pytest.fixture(scope="module")
def grid_index() -> StreetIndex:
    return StreetIndex(StreetGeometry.from_net(GRID_NET))


@pytest.mark.parametrize("x_m, y_m, mode", [
    (101.6, 94.8, CROSSING),  # on the crossing
    (101.6, 50.0, ROAD),  # in the road lane
    (101.6, 100.0, ROAD),  # inside the junction: its internal lanes are roads
    (104.2, 50.0, HOME),  # on the sidewalk
    (120.0, 50.0, HOME),  # on the grass between the streets
])
def test_the_mode_follows_where_the_agent_is(grid_index, x_m, y_m, mode):
    assert keep_route_for(grid_index, Pose(x_m, y_m, 0.0)) == mode


def test_from_the_home_route_no_move_needs_it_again():
    for mode in (HOME, ROAD, CROSSING):
        assert not must_return_home(HOME, mode, "B0B1_1", _unasked)


def test_a_change_of_mode_away_from_a_road_or_crossing_goes_home_first():
    # 6 <-> 0 directly segfaulted libsumo on downtown
    assert must_return_home(ROAD, CROSSING, ":B1_c2_0", _unasked)
    assert must_return_home(CROSSING, ROAD, "B0B1_1", _unasked)
    assert must_return_home(ROAD, HOME, "", _unasked)


def test_along_one_road_edge_the_route_stays_and_onto_the_next_it_goes_home():
    assert not must_return_home(ROAD, ROAD, "B0B1_1", lambda: "B0B1")
    assert must_return_home(ROAD, ROAD, "B1B2_1", lambda: "B0B1")
    # a junction's internal lane and the road beyond it are two edges
    assert must_return_home(ROAD, ROAD, "B1B2_1", lambda: ":B1_5")


def test_sumo_s_own_walking_area_routes_are_dropped():
    for mode, lane in ((ROAD, "B0B1_1"), (CROSSING, ":B1_c2_0")):
        assert must_return_home(mode, mode, lane, lambda: ":B1_w0")
    # on a crossing the person keeps its route (reset there, vehicles drove through it);
    # mapped onto a crossing by a road move, it does not
    assert not must_return_home(CROSSING, CROSSING, ":B1_c2_0", lambda: ":B1_c2")
    assert must_return_home(ROAD, ROAD, ":B1_c2_0", lambda: ":B1_c2")
