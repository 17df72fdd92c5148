"""The agent's person in SUMO: placed exactly, seen by the vehicles on its lane or crossing."""

from __future__ import annotations

import math

import pytest
import sumolib

from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.sumo.home_net import HOME_EDGE_ID
from rcr_sumo.sim.sumo.placement import (
    KEEP_ROUTE_FREE_ANY_LANE,
    KEEP_ROUTE_FREE_HOME,
    KEEP_ROUTE_SNAP,
)
from rcr_sumo.sim.sumo.streets import StreetGeometry
from rcr_sumo.sim.sumo.traffic import TrafficFiles
from tests.conftest import NETS_DIR
from tests.sim.sumo.helpers import (
    DT_S,
    GRID_NET,
    WALK_START,
    WALK_WAYPOINTS,
    commands_through,
    plain_net,
    sumo_world,
    watch_car,
    write_single_car,
)

pytestmark = pytest.mark.sumo


def test_placement_is_exact_on_grass_sidewalks_roads_and_crossings(grid_traffic, cache_dir):
    commands = commands_through(WALK_START, WALK_WAYPOINTS)
    lanes_on_road = set()
    with sumo_world(grid_traffic, WALK_START, cache_dir, seed=3, warmup_s=30.0) as world:
        worst_m = 0.0
        for speed, yaw_rate in commands:
            world.apply_command(speed, yaw_rate)
            world.step()
            x, y = world.sumo_agent_position()
            pose = world.agent_pose()
            worst_m = max(worst_m, math.hypot(x - pose.x_m, y - pose.y_m))
            lane = world.sumo_agent_lane()
            if not lane.startswith((HOME_EDGE_ID, ":")):
                lanes_on_road.add(lane)
        counts = dict(world.placement.keep_route_counts)
        end = world.agent_pose()
    assert len(commands) > 2500  # a long walk
    assert worst_m < 0.05, worst_m
    assert (end.x_m, end.y_m) == pytest.approx(WALK_WAYPOINTS[-1], abs=1e-6)
    # every placement mode was exercised, and SUMO had the person on the road lanes
    assert counts[KEEP_ROUTE_FREE_HOME] > 1000
    assert counts[KEEP_ROUTE_FREE_ANY_LANE] > 100
    assert counts[KEEP_ROUTE_SNAP] > 20
    assert {"A0A1_1", "A1A0_1", "A2A3_1"} <= lanes_on_road


def test_placement_is_exact_in_an_osm_town(cache_dir):
    # a straight 300 m line through downtown's centre: OSM lanes, junctions, crossings
    net = NETS_DIR / "downtown" / "downtown.net.xml.gz"
    (xmin, ymin), (xmax, ymax) = sumolib.net.readNet(str(net)).getBBoxXY()
    heading = math.radians(30.0)
    start = Pose((xmin + xmax) / 2 - 150 * math.cos(heading),
                 (ymin + ymax) / 2 - 150 * math.sin(heading), heading)
    with sumo_world(TrafficFiles(), start, cache_dir, net=net) as world:
        world.apply_command(3.0, 0.0)
        for _ in range(1000):
            world.step()
        assert world.placement.max_error_m < 0.05 and world.placement.misses == 0
        assert world.placement.keep_route_counts[KEEP_ROUTE_FREE_ANY_LANE] > 50


def test_a_car_stops_for_the_agent_on_a_crossing(cache_dir, tmp_path):
    traffic = write_single_car(tmp_path)
    min_speed, front_y, gap, lane = watch_car(traffic, Pose(101.6, 94.8, 0.0), cache_dir)
    assert lane == ":B1_c2_0"
    assert min_speed < 0.1 and front_y < 92.8  # waiting at the stop line
    assert gap > 0.5


@pytest.mark.parametrize("x_m", [101.6, 102.6])
def test_a_car_stops_for_the_agent_near_a_crossing_s_end(x_m, cache_dir, tmp_path):
    # :B1_c2 runs along x to about 103.7; at 102.6 the agent is 1.1 m from its end and still
    # in the car's lane. Moved there from the home route every step (as the bridge did within
    # 1.5 m of a crossing's ends), the person was invisible: the car drove through it.
    traffic = write_single_car(tmp_path)
    min_speed, front_y, gap, lane = watch_car(traffic, Pose(x_m, 94.8, 0.0), cache_dir)
    assert lane == ":B1_c2_0"
    assert min_speed < 0.1 and front_y < 92.8  # waiting at the stop line
    assert gap > 0.5


def test_a_car_stops_for_the_agent_on_its_lane(cache_dir, tmp_path):
    traffic = write_single_car(tmp_path)
    min_speed, front_y, gap, lane = watch_car(traffic, Pose(101.6, 50.0, 0.0), cache_dir)
    assert lane == "B0B1_1"
    assert min_speed < 0.1 and front_y < 50.0 - 0.3
    assert gap > 0.5


def test_a_car_stops_for_the_agent_near_its_lane_s_edge(cache_dir, tmp_path):
    # 1.2 m off the lane's centre the agent's disc (0.3 m) touches a car's side (0.9 m):
    # SUMO, which passes a person whose width does not overlap the car's, sees it only with
    # the lateral margin (village full episodes 18 and 19 were such hits)
    traffic = write_single_car(tmp_path)
    agent = Pose(101.6 + 1.2, 50.0, 0.0)
    min_speed, front_y, gap, lane = watch_car(traffic, agent, cache_dir)
    assert lane == "B0B1_1" and min_speed < 0.1 and front_y < 50.0 - 0.3 and gap > 0.5
    _speed, front_y, gap, _lane = watch_car(traffic, agent, cache_dir, agent_lateral_margin_m=0)
    assert front_y > 100.0 and gap < 0.05  # drove on, brushing the agent's disc


def test_a_car_stops_for_the_agent_inside_a_junction(cache_dir, tmp_path):
    # the junction's interior is the car's internal lane: left off the roads, the person was
    # kept on its home route there and cars drove through it (town10hd: half the collisions)
    traffic = write_single_car(tmp_path)
    min_speed, front_y, gap, lane = watch_car(traffic, Pose(101.6, 100.0, 0.0), cache_dir)
    # one of B1's internal lanes of motor traffic (not its crossing or a walking area)
    assert lane.startswith(":B1_") and lane in StreetGeometry.from_net(GRID_NET).road_lane_ids
    assert min_speed < 0.1 and front_y < 100.0 - 0.3
    assert gap > 0.5


def _one_car_past(
    cache_dir, tmp_path, net, edges, lane_index, agent, steps=300, watch_from_s=5.0, depart_s=1
):
    """(min speed from ``watch_from_s`` on, min clearance, the agent's SUMO lane) of one car
    driving ``edges`` from lane ``lane_index`` while the agent stands at ``agent``."""
    routes = tmp_path / "one.rou.xml"
    routes.write_text(
        f'<routes><vType id="car" vClass="passenger"/><route id="r" edges="{edges}"/>'
        f'<vehicle id="car0" type="car" route="r" depart="{depart_s}" departLane="{lane_index}" '
        'departSpeed="max"/></routes>'
    )
    min_speed, min_gap = math.inf, math.inf
    with sumo_world(TrafficFiles(route_paths=(routes,)), agent, cache_dir, net=net) as world:
        for _ in range(steps):
            world.apply_command(0.0, 0.0)
            world.step()
            cars = world.nearby_obstacles(60.0)
            if cars and world.time_s > watch_from_s:
                min_speed = min(min_speed, cars[0].speed_mps)
            min_gap = min(min_gap, world.safety_report().min_clearance_m)
        lane = world.sumo_agent_lane()
    return min_speed, min_gap, lane


def test_a_car_stops_for_the_agent_on_a_living_street(cache_dir, tmp_path):
    # a lane cars and pedestrians share (OSM's living streets, village's 232830824): the
    # map calls it road, and left off the bridge's roads the person was kept on its home
    # route there; cars drove into it at walking pace (village reactive 42, 66, 90)
    net = plain_net(
        tmp_path,
        '<node id="n0" x="0" y="0"/><node id="n1" x="120" y="0"/>',
        '<edge id="living" from="n0" to="n1" numLanes="1" speed="2.78" width="3.2" '
        'allow="pedestrian passenger"/>',
    )
    (x0, y_m), _ = sumolib.net.readNet(str(net)).getLane("living_0").getShape()[:2]
    agent = Pose(x0 + 40.0, y_m, 0.0)
    # 40 s: the car needs 15 s to get there
    min_speed, min_gap, lane = _one_car_past(
        cache_dir, tmp_path, net, "living", 0, agent, steps=400, watch_from_s=20.0, depart_s=0
    )
    assert min_speed < 0.1 and min_gap > 0.5, (min_speed, min_gap)  # waiting behind it
    assert lane == "living_0"


def test_a_car_ignores_the_agent_on_the_sidewalk(cache_dir, tmp_path):
    traffic = write_single_car(tmp_path)
    min_speed, front_y, _gap, lane = watch_car(traffic, Pose(104.2, 50.0, 0.0), cache_dir)
    assert lane.startswith(HOME_EDGE_ID)
    assert front_y > 100.0  # drove on past the junction


def test_stepping_in_front_of_a_car_is_reported_as_a_collision(cache_dir, tmp_path):
    # SUMO brakes no harder than its model allows, and its own person collisions are
    # unreliable: the bridge's footprint check must see the hit
    traffic = write_single_car(tmp_path)
    reports = []
    with sumo_world(traffic, Pose(104.2, 50.0, math.pi), cache_dir) as world:
        for _ in range(300):
            cars = world.nearby_obstacles(60.0)
            front_y = max((c.y_m + c.length_m / 2 for c in cars), default=-math.inf)
            if world.agent_pose().x_m > 103.0 and 50.0 - 6.0 < front_y < 50.0:
                world.apply_command(2.6 / DT_S, 0.0)  # one step onto the middle of its lane
            else:
                world.apply_command(0.0, 0.0)
            world.step()
            reports.append(world.safety_report(near_miss_margin_m=1.0))
        assert world.agent_pose().x_m == pytest.approx(101.6)
    assert any(r.collision for r in reports)
    assert any(r.near_miss for r in reports)


TOWN10HD_NET = NETS_DIR / "town10hd" / "town10hd.net.xml.gz"


def test_a_car_stops_for_the_agent_on_a_crossing_where_pedestrians_have_no_priority(
    cache_dir, tmp_path
):
    # town10hd's :895_c2 over road -14: its walking areas lead onto it with state "m"
    # (pedestrians yield); SUMO's car still stops for a person standing in its path there
    # (the crossing guard's hold relies on it: rcr_sumo/planning/crossing_watch.py)
    net = sumolib.net.readNet(str(TOWN10HD_NET), withInternal=True)
    into = [c for c in net.getEdge(":895_w0").getOutgoing() if c.getID() == ":895_c2"]
    assert into and net.getEdge(":895_w0").getConnections(into[0])[0].getState() == "m"
    min_speed, gap, lane = _one_car_past(
        cache_dir, tmp_path, TOWN10HD_NET, "-13 -14", 4, Pose(64.2, 82.3, 0.0)
    )
    assert lane == ":895_c2_0"
    assert min_speed < 0.1 and gap > 2.0, (min_speed, gap)


def test_a_car_one_lane_over_drives_on_past_the_agent(cache_dir, tmp_path):
    # a two-lane road; the agent stands in lane 1, 0.4 m from lane 0's edge, and the car in
    # lane 0 passes it without slowing (SUMO's vehicles see a person on their own lanes
    # only: the guard's lane_half_width_m); the same car in lane 1 stops for it
    net = plain_net(
        tmp_path,
        '<node id="n0" x="0" y="0"/><node id="n1" x="300" y="0"/>',
        '<edge id="road" from="n0" to="n1" numLanes="2" speed="13.89" width="3.2"/>',
    )
    lanes = sumolib.net.readNet(str(net)).getEdge("road").getLanes()
    lane0_y, lane1_y = lanes[0].getShape()[0][1], lanes[1].getShape()[0][1]
    edge_y = (lane0_y + lane1_y) / 2
    agent = Pose(150.0, edge_y + math.copysign(0.4, lane1_y - lane0_y), 0.0)
    passing, gap, lane = _one_car_past(cache_dir, tmp_path, net, "road", 0, agent)
    assert lane == "road_1"
    assert passing > 12.0 and gap > 0.3, (passing, gap)
    stopping, gap, _ = _one_car_past(cache_dir, tmp_path, net, "road", 1, agent)
    assert stopping < 0.1 and gap > 0.5, (stopping, gap)
