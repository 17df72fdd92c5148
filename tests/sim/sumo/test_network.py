"""The net SUMO runs on (the home edge added) and the street geometry read from it."""

from __future__ import annotations

import gzip

import pytest
import sumolib
from shapely.geometry import LineString

from rcr_sumo.sim.sumo.home_net import HOME_EDGE_ID, home_net
from rcr_sumo.sim.sumo.street_index import StreetIndex
from rcr_sumo.sim.sumo.streets import StreetGeometry, carries_motor_traffic
from tests.conftest import NETS_DIR
from tests.sim.sumo.helpers import GRID_NET, plain_net


def test_home_net_changes_nothing_but_the_home_edge(cache_dir):
    derived = home_net(GRID_NET, cache_dir)
    assert home_net(GRID_NET, cache_dir).path == derived.path  # cached
    source = sumolib.net.readNet(str(GRID_NET), withInternal=True)
    copy = sumolib.net.readNet(str(derived.path), withInternal=True)
    for edge in source.getEdges(withInternal=True):
        for lane in edge.getLanes():
            twin = copy.getLane(lane.getID())
            assert twin.getShape() == lane.getShape() and twin.getWidth() == lane.getWidth()
    home = copy.getEdge(HOME_EDGE_ID)
    (xmin, ymin), _ = source.getBBoxXY()
    assert home.getLanes()[0].getPermissions() == {"pedestrian"}
    assert max(x for x, _ in home.getShape()) < xmin - 500 and home.getShape()[0][1] < ymin - 500
    # and the text outside the inserted lines is the source's, byte for byte
    source_lines = gzip.open(GRID_NET, "rt").read().splitlines()
    derived_lines = gzip.open(derived.path, "rt").read().splitlines()
    assert [line for line in derived_lines if HOME_EDGE_ID not in line and line.strip()
            and line.strip() != "</edge>"] == [
        line for line in source_lines if line.strip() and line.strip() != "</edge>"]


@pytest.mark.sumo  # netconvert
def test_a_net_built_with_a_connection_file_gets_its_home_edge(merge_net, cache_dir):
    # the home edge's junctions once went into netconvert's header comment, before its
    # "<connection-files" line: SUMO then refused the net ("Unknown from-node")
    assert "<connection-files" in merge_net.read_text()
    derived = sumolib.net.readNet(str(home_net(merge_net, cache_dir).path))
    home = derived.getEdge(HOME_EDGE_ID)
    assert home.getFromNode().getID() == f"{HOME_EDGE_ID}_a"
    assert home.getToNode().getID() == f"{HOME_EDGE_ID}_b"


def test_street_geometry_cache_round_trips(tmp_path):
    fresh = StreetGeometry.from_net(GRID_NET)
    StreetGeometry.cached(GRID_NET, tmp_path)  # builds the cache file
    cached = StreetGeometry.cached(GRID_NET, tmp_path)  # reads it
    assert cached.crossing_ids == fresh.crossing_ids and len(fresh.crossing_ids) == 44
    for mine, theirs in ((cached.road_polygons, fresh.road_polygons),
                         (cached.crossing_polygons, fresh.crossing_polygons)):
        assert len(mine) == len(theirs) and all(
            a.equals_exact(b, 0.0) for a, b in zip(mine, theirs, strict=True))
    # grid: 48 edges, one road lane each, and the junctions' internal road lanes (every
    # edge has a sidewalk: all of them); sidewalks and walking areas are not roads
    normal = [lane for lane in fresh.road_lane_ids if not lane.startswith(":")]
    assert len(normal) == 48 and all(lane.endswith("_1") for lane in normal)
    internal = set(fresh.road_lane_ids) - set(normal)
    net = sumolib.net.readNet(str(GRID_NET), withInternal=True)
    assert internal == {
        lane.getID()
        for edge in net.getEdges(withInternal=True)
        if edge.getFunction() == "internal"
        for lane in edge.getLanes()
        if "passenger" in lane.getPermissions()
    }
    assert len(internal) == 240 and not internal & set(fresh.crossing_lane_ids)


def test_an_internal_lane_into_a_road_without_sidewalk_is_no_road():
    # SUMO stopped ("could not find sidewalk on edge '60'", downtown full episode 13) when
    # the person was put on an internal lane leading into edge 60, which has no lane for
    # pedestrians; the straight lane beside it leads to one that has
    geometry = StreetGeometry.from_net(NETS_DIR / "downtown" / "downtown.net.xml.gz")
    assert ":9876_1_0" not in geometry.road_lane_ids
    assert ":9876_3_0" in geometry.road_lane_ids


def test_only_lanes_with_motor_traffic_are_roads_the_agent_is_put_on():
    assert carries_motor_traffic({"passenger", "bus", "bicycle"})
    assert carries_motor_traffic({"bus"})  # a bus lane
    assert not carries_motor_traffic({"bicycle"})  # a cycle path (SUMO: "no sidewalk")
    assert not carries_motor_traffic({"bicycle", "emergency"})
    # a living street (cars and pedestrians share its lane): cars drive on it, so they must
    # see the agent there (test_person.py::test_a_car_stops_for_the_agent_on_a_living_street)
    assert carries_motor_traffic({"pedestrian", "passenger"})
    assert not carries_motor_traffic({"pedestrian", "bicycle"})  # a shared footway
    assert not carries_motor_traffic({"tram"})


def test_the_village_cycle_path_is_no_road(cache_dir):
    # the lane SUMO refused to put the person on (FatalTraCIError, village episode 2, full)
    net_path = NETS_DIR / "village" / "village.net.xml.gz"
    net = sumolib.net.readNet(str(net_path))
    (lane,) = net.getEdge("642885653#0").getLanes()
    assert lane.getPermissions() == {"bicycle"}
    x_m, y_m = LineString(lane.getShape()).interpolate(0.5, normalized=True).coords[0]
    index = StreetIndex(StreetGeometry.from_net(net_path))
    assert not index.on_road(x_m, y_m)


@pytest.mark.sumo  # netconvert
def test_an_edge_named_like_a_lane_does_not_hide_a_junction_s_road(tmp_path):
    # The walk through a junction's lanes once kept lane ids (walking back) and edge ids
    # (walking on) in one set: edge "a_1" after lane "a_1" of edge "a" was skipped, and the
    # left turn between two streets with sidewalks was no road.
    lanes = '<lane index="0" allow="pedestrian" width="2"/><lane index="1" allow="passenger"/>'
    net_path = plain_net(
        tmp_path,
        '<node id="n0" x="0" y="0"/><node id="n1" x="50" y="0"/><node id="n2" x="50" y="50"/>',
        f'<edge id="a" from="n0" to="n1" numLanes="2">{lanes}</edge>'
        f'<edge id="a_1" from="n1" to="n2" numLanes="2">{lanes}</edge>',
    )
    net = sumolib.net.readNet(str(net_path), withInternal=True)
    (turn,) = net.getEdge(":n1_0").getLanes()
    assert [lane.getID() for lane in turn.getIncoming()] == ["a_1"]  # a lane named as an edge
    assert turn.getID() in StreetGeometry.from_net(net_path).road_lane_ids


def test_a_junction_lane_whose_polygon_falls_apart_is_still_found():
    # two of village's internal lanes fold back on themselves, and their flat-capped buffers
    # are MultiPolygons: the full method's pair 4 crashed asking which road lane held the
    # agent there ("'MultiPolygon' object has no attribute 'exterior'")
    geometry = StreetGeometry.from_net(NETS_DIR / "village" / "village.net.xml.gz")
    index = StreetIndex(geometry)
    lane = geometry.road_lane_ids.index(":606018725_0_0")
    parts = geometry.road_polygons[lane].geoms
    assert len(parts) == 3
    for part in parts:
        x_m, y_m = part.representative_point().coords[0]
        assert ":606018725_0_0" in index.road_lanes_at(x_m, y_m)
