"""The SUMO bridge against SUMO itself: placement, vehicles' reactions, reports, signals.

Runs on the shipped ``grid`` net (4x4 junctions 100 m apart at x, y in {0, 100, 200, 300};
each edge has a 2 m sidewalk lane ``_0`` and a 3.2 m road lane ``_1``; the northbound edge
``B0B1`` drives at x in [100, 103.2]; crossing ``:B1_c2`` spans y in [92.8, 96.8] south of
junction B1). The signal test builds a small grid with traffic lights with netgenerate.
"""

from __future__ import annotations

import gzip
import math
from pathlib import Path

import libsumo
import numpy as np
import pytest
import sumolib
from shapely.geometry import LineString, Point

from rcr_sumo.errors import ConfigError, SimulationError
from rcr_sumo.maps.semantic_map import SemanticMap
from rcr_sumo.sim.interface import Pose, World, unicycle_step
from rcr_sumo.sim.safety import check_safety
from rcr_sumo.sim.sumo_bridge import (
    HOME_EDGE_ID,
    KEEP_ROUTE_FREE_ANY_LANE,
    KEEP_ROUTE_FREE_HOME,
    KEEP_ROUTE_SNAP,
    StreetGeometry,
    SumoConfig,
    SumoWorld,
    _carries_motor_traffic,
    _StreetIndex,
    _VehicleTrails,
    home_net,
    sumo_angle_deg,
    vehicle_obstacle,
    yaw_from_sumo_angle,
)
from rcr_sumo.sim.traffic import TrafficConfig, TrafficFiles, random_traffic, user_traffic
from rcr_sumo.sim.worker import run_in_worker
from rcr_sumo.sumo_tools import run_program
from tests.conftest import NETS_DIR

pytestmark = pytest.mark.sumo

GRID_NET = NETS_DIR / "grid" / "grid.net.xml.gz"
DT_S = 0.1
WALK_SPEED_MPS = 1.2


def _blank_map() -> SemanticMap:
    # the bridge only hands its ground map to the agent's sensor; these tests never read it
    return SemanticMap(np.zeros((2, 2), np.uint8), 1.0, (0.0, 0.0))


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("sumo-cache")


@pytest.fixture(scope="module")
def grid_traffic(cache_dir) -> TrafficFiles:
    return random_traffic(GRID_NET, cache_dir, TrafficConfig(seed=3, period_s=1.0, end_s=400))


def _world(traffic, start, cache_dir, net=GRID_NET, **config) -> SumoWorld:
    return SumoWorld(net, traffic, _blank_map(), start, SumoConfig(**config), cache_dir=cache_dir)


def _commands_through(start: Pose, waypoints) -> list[tuple[float, float]]:
    """(speed, yaw rate) per step: turn on the spot towards each waypoint, then walk to it."""
    commands, pose = [], start
    for x, y in waypoints:
        heading = math.atan2(y - pose.y_m, x - pose.x_m)
        commands.append((0.0, math.remainder(heading - pose.yaw_rad, math.tau) / DT_S))
        pose = unicycle_step(pose, *commands[-1], DT_S)
        full, rest = divmod(math.hypot(x - pose.x_m, y - pose.y_m), WALK_SPEED_MPS * DT_S)
        commands += [(WALK_SPEED_MPS, 0.0)] * int(full) + [(rest / DT_S, 0.0)]
        for command in commands[-int(full) - 1 :]:
            pose = unicycle_step(pose, *command, DT_S)
    return commands


# grass -> sidewalk -> road A0A1/A1A0 -> sidewalk -> grass; along the crossing :A1_c2; up
# the middle of the road through junction A2 (road lanes, crossings, junction interior)
WALK_START = Pose(-20.0, 50.0, 0.0)
WALK_WAYPOINTS = [(20.0, 50.0), (20.0, 94.8), (-20.0, 94.8), (-20.0, 150.0), (1.6, 150.0),
                  (1.6, 250.0), (-20.0, 250.0)]


def test_world_protocol_and_conversions():
    assert isinstance(SumoWorld(GRID_NET, TrafficFiles(), _blank_map(), WALK_START), World)
    for yaw in (0.0, 0.5, math.pi / 2, -2.0, math.pi):
        back = yaw_from_sumo_angle(sumo_angle_deg(yaw))
        assert math.isclose(math.cos(back), math.cos(yaw), abs_tol=1e-12)
        assert math.isclose(math.sin(back), math.sin(yaw), abs_tol=1e-12)
    assert sumo_angle_deg(0.0) == 90.0  # east
    assert sumo_angle_deg(math.pi / 2) == 0.0  # north
    # a car heading east with its front bumper at (10, 0): its centre is half a length back
    car = vehicle_obstacle("c", (10.0, 0.0), 90.0, 5.0, 4.0, 1.8)
    assert (car.x_m, car.y_m) == pytest.approx((8.0, 0.0))
    assert (car.vx_mps, car.vy_mps, car.heading_rad) == pytest.approx((5.0, 0.0, 0.0))
    north = vehicle_obstacle("n", (0.0, 10.0), 0.0, 2.0, 5.0, 2.0)
    assert (north.x_m, north.y_m, north.vy_mps) == pytest.approx((0.0, 7.5, 2.0))
    with pytest.raises(ConfigError, match="step_length_s"):
        SumoConfig(step_length_s=0.0)
    with pytest.raises(ConfigError, match="pedestrian_model = 'nonsense': must be one of"):
        SumoConfig(pedestrian_model="nonsense")


def test_a_turning_cars_rear_follows_its_path_not_its_angle():
    # the front came north up x = 0, then turned east on a tight curve (radius 2 m) to
    # (2, 2): SUMO's angle is east, but the car's rear is still on the northbound part
    trails = _VehicleTrails(spacing_m=0.1)
    path = [(0.0, y) for y in np.arange(-6.0, 0.0, 0.1)]
    path += [(2 - 2 * math.cos(a), 2 * math.sin(a)) for a in np.linspace(0, math.pi / 2, 30)]
    for front in path:
        trails.update({"car": front}, {"car": 4.0})
    front = path[-1]
    rear = trails.rear("car", front, 4.0)
    # 4 m back along the trail: the quarter circle is pi m long, the rest on x = 0
    assert rear == pytest.approx((0.0, -(4.0 - math.pi)), abs=0.05)
    car = vehicle_obstacle("car", front, 90.0, 3.0, 4.0, 1.8, rear)
    assert (car.x_m, car.y_m) == pytest.approx(((front[0] + rear[0]) / 2, (front[1] + rear[1]) / 2))
    assert car.heading_rad == pytest.approx(math.atan2(front[1] - rear[1], front[0] - rear[0]))
    assert (car.vx_mps, car.vy_mps) == pytest.approx((3.0, 0.0))  # moving the way it faces
    # along SUMO's angle the rear would swing out to (-2, 2), over the kerb west of x = 0
    swung = vehicle_obstacle("car", front, 90.0, 3.0, 4.0, 1.8)
    assert swung.x_m == pytest.approx(0.0) and car.x_m > 0.9
    # a trail shorter than the car: no rear (the box lies along SUMO's angle); forgotten
    # once the vehicle leaves the subscription
    assert trails.rear("car", front, 40.0) is None
    trails.update({}, {})
    assert trails.rear("car", front, 4.0) is None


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


def _plain_net(folder: Path, nodes: str, edges: str, connections: str = "") -> Path:
    """A net netconvert builds from plain XML (``<node>``, ``<edge>``, ``<connection>``
    elements), with walking areas and no U-turns."""
    args = ["netconvert", "--no-turnarounds", "--walkingareas"]
    for option, tag, body in (("-n", "nodes", nodes), ("-e", "edges", edges),
                              ("-x", "connections", connections)):
        if body:
            path = folder / f"plain.{tag}.xml"
            path.write_text(f"<{tag}>{body}</{tag}>")
            args += [option, path]
    net = folder / "plain.net.xml"
    run_program([*args, "-o", net], what="building a test net")
    return net


@pytest.fixture(scope="module")
def merge_net(tmp_path_factory) -> Path:
    """200 m of road with two car lanes (e1_1, e1_2) beside a sidewalk, then one car lane:
    a car on e1_2 must change into e1_1 before the end. Built with a connection file, so
    netconvert's header comment names one ("<connection-files value=...>")."""
    sidewalk = '<lane index="0" allow="pedestrian" width="2"/>'
    car = '<lane index="{}" allow="passenger"/>'
    return _plain_net(
        tmp_path_factory.mktemp("merge-net"),
        '<node id="n0" x="0" y="0"/><node id="n1" x="200" y="0"/><node id="n2" x="300" y="0"/>',
        f'<edge id="e1" from="n0" to="n1" numLanes="3" speed="13.9">{sidewalk}'
        f"{car.format(1)}{car.format(2)}</edge>"
        f'<edge id="e2" from="n1" to="n2" numLanes="2" speed="13.9">{sidewalk}{car.format(1)}'
        "</edge>",
        '<connection from="e1" to="e2" fromLane="0" toLane="0"/>'
        '<connection from="e1" to="e2" fromLane="1" toLane="1"/>',
    )


def test_a_net_built_with_a_connection_file_gets_its_home_edge(merge_net, cache_dir):
    # the home edge's junctions once went into netconvert's header comment, before its
    # "<connection-files" line: SUMO then refused the net ("Unknown from-node")
    assert "<connection-files" in merge_net.read_text()
    derived = sumolib.net.readNet(str(home_net(merge_net, cache_dir).path))
    home = derived.getEdge(HOME_EDGE_ID)
    assert home.getFromNode().getID() == f"{HOME_EDGE_ID}_a"
    assert home.getToNode().getID() == f"{HOME_EDGE_ID}_b"


def _merging_car_beside_the_agent(merge_net, cache_dir, tmp_path, hold_m: float):
    """(min clearance, the lanes car0 used while its rear was less than 2 m past the agent)
    with the agent standing in e1_1 at x = 185 m and car0 starting in e1_2 at x = 150 m."""
    routes = tmp_path / "merge.rou.xml"
    routes.write_text(
        '<routes><vType id="car" vClass="passenger"/><route id="r" edges="e1 e2"/>'
        '<vehicle id="car0" type="car" route="r" depart="1" departLane="2" departPos="150" '
        'departSpeed="max"/></routes>'
    )
    agent = Pose(185.0, -4.8, 0.0)  # the middle of e1_1
    clearance_m, lanes_beside = math.inf, set()
    config = SumoConfig(lane_change_hold_m=hold_m)
    traffic = TrafficFiles(route_paths=(routes,))
    with SumoWorld(merge_net, traffic, _blank_map(), agent, config, cache_dir=cache_dir) as world:
        for _ in range(150):
            world.apply_command(0.0, 0.0)
            world.step()
            assert world.sumo_agent_lane() == "e1_1"
            clearance_m = min(clearance_m, world.safety_report().min_clearance_m)
            for vehicle_id in libsumo.vehicle.getIDList():
                lane = libsumo.vehicle.getLaneID(vehicle_id)
                # e1 runs along x from 0: a lane position is an x
                rear_x_m = libsumo.vehicle.getLanePosition(vehicle_id) - libsumo.vehicle.getLength(
                    vehicle_id
                )
                if lane.startswith("e1_") and rear_x_m < agent.x_m + 2.0:
                    lanes_beside.add(lane)
        assert libsumo.vehicle.getIDCount() == 0  # the car went on to e2 and out
    return clearance_m, lanes_beside


def test_a_car_in_the_next_lane_does_not_change_into_the_agent(merge_net, cache_dir, tmp_path):
    # SUMO's lane changing ignores persons (village, full episode 2: a car changed into the
    # agent's lane 4.6 m behind it at 17 m/s); held in its lane until it has passed, the car
    # merges in front of the agent instead of into it
    clearance_m, lanes_beside = _merging_car_beside_the_agent(merge_net, cache_dir, tmp_path, 50)
    assert lanes_beside == {"e1_2"} and clearance_m > 1.0
    # and without the hold, SUMO changes lanes with the car's rear beside the agent
    _clearance_m, lanes_beside = _merging_car_beside_the_agent(merge_net, cache_dir, tmp_path, 0)
    assert "e1_1" in lanes_beside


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


def test_placement_is_exact_on_grass_sidewalks_roads_and_crossings(grid_traffic, cache_dir):
    commands = _commands_through(WALK_START, WALK_WAYPOINTS)
    lanes_on_road = set()
    with _world(grid_traffic, WALK_START, cache_dir, seed=3, warmup_s=30.0) as world:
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
        counts = dict(world.keep_route_counts)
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
    with _world(TrafficFiles(), start, cache_dir, net=net) as world:
        world.apply_command(3.0, 0.0)
        for _ in range(1000):
            world.step()
        assert world.max_placement_error_m < 0.05 and world.placement_misses == 0
        assert world.keep_route_counts[KEEP_ROUTE_FREE_ANY_LANE] > 50


def test_pose_integration_matches_the_kinematic_world():
    from rcr_sumo.sim.kinematic import KinematicConfig, KinematicWorld

    start = Pose(1.0, 2.0, 0.3)
    kinematic = KinematicWorld(_blank_map(), start, config=KinematicConfig(dt_s=DT_S))
    pose = start
    for speed, yaw_rate in [(1.0, 0.5), (0.0, -3.0), (1.4, 0.0), (0.7, 2.0)] * 10:
        kinematic.apply_command(speed, yaw_rate)
        kinematic.step()
        pose = unicycle_step(pose, speed, yaw_rate, DT_S)
        assert pose == kinematic.agent_pose()


def _write_single_car(folder: Path) -> TrafficFiles:
    routes = folder / "one-car.rou.xml"
    routes.write_text(
        '<routes>\n  <vType id="car" vClass="passenger"/>\n'
        '  <route id="north" edges="B0B1 B1B2"/>\n'
        '  <vehicle id="car0" type="car" route="north" depart="1" departSpeed="max"/>\n'
        "</routes>\n"
    )
    return TrafficFiles(route_paths=(routes,))


def _watch_car(traffic, agent: Pose, cache_dir, steps: int = 450, **config):
    """(min speed, max front y, min clearance, SUMO's lane of the agent) of car0 while the
    agent stands at ``agent``; ``config``: SumoConfig fields."""
    min_speed, max_front_y, min_gap = math.inf, -math.inf, math.inf
    with _world(traffic, agent, cache_dir, **config) as world:
        for _ in range(steps):
            world.apply_command(0.0, 0.0)
            world.step()
            cars = [o for o in world.nearby_obstacles(60.0) if o.obstacle_id == "car0"]
            if cars:
                car = cars[0]
                if world.time_s > 12.0:  # it has had time to reach the agent
                    min_speed = min(min_speed, car.speed_mps)
                max_front_y = max(max_front_y, car.y_m + car.length_m / 2)
                gap = check_safety(agent.x_m, agent.y_m, cars).min_clearance_m
                assert world.safety_report().min_clearance_m <= gap  # all vehicles, not one
                min_gap = min(min_gap, gap)
        lane = world.sumo_agent_lane()
    return min_speed, max_front_y, min_gap, lane


def test_a_car_stops_for_the_agent_on_a_crossing(cache_dir, tmp_path):
    traffic = _write_single_car(tmp_path)
    min_speed, front_y, gap, lane = _watch_car(traffic, Pose(101.6, 94.8, 0.0), cache_dir)
    assert lane == ":B1_c2_0"
    assert min_speed < 0.1 and front_y < 92.8  # waiting at the stop line
    assert gap > 0.5


def test_a_car_stops_for_the_agent_on_its_lane(cache_dir, tmp_path):
    traffic = _write_single_car(tmp_path)
    min_speed, front_y, gap, lane = _watch_car(traffic, Pose(101.6, 50.0, 0.0), cache_dir)
    assert lane == "B0B1_1"
    assert min_speed < 0.1 and front_y < 50.0 - 0.3
    assert gap > 0.5


def test_a_car_stops_for_the_agent_near_its_lane_s_edge(cache_dir, tmp_path):
    # 1.2 m off the lane's centre the agent's disc (0.3 m) touches a car's side (0.9 m):
    # SUMO, which passes a person whose width does not overlap the car's, sees it only with
    # the lateral margin (village full episodes 18 and 19 were such hits)
    traffic = _write_single_car(tmp_path)
    agent = Pose(101.6 + 1.2, 50.0, 0.0)
    min_speed, front_y, gap, lane = _watch_car(traffic, agent, cache_dir)
    assert lane == "B0B1_1" and min_speed < 0.1 and front_y < 50.0 - 0.3 and gap > 0.5
    _speed, front_y, gap, _lane = _watch_car(traffic, agent, cache_dir, agent_lateral_margin_m=0)
    assert front_y > 100.0 and gap < 0.05  # drove on, brushing the agent's disc


def test_a_car_ignores_the_agent_on_the_sidewalk(cache_dir, tmp_path):
    traffic = _write_single_car(tmp_path)
    min_speed, front_y, _gap, lane = _watch_car(traffic, Pose(104.2, 50.0, 0.0), cache_dir)
    assert lane.startswith(HOME_EDGE_ID)
    assert front_y > 100.0  # drove on past the junction


def test_stepping_in_front_of_a_car_is_reported_as_a_collision(cache_dir, tmp_path):
    # SUMO brakes no harder than its model allows, and its own person collisions are
    # unreliable: the bridge's footprint check must see the hit
    traffic = _write_single_car(tmp_path)
    reports = []
    with _world(traffic, Pose(104.2, 50.0, math.pi), cache_dir) as world:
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


def test_a_users_sumocfg_runs_on_the_derived_net(cache_dir, tmp_path):
    one_car = _write_single_car(tmp_path).route_paths[0]
    config = tmp_path / "mine.sumocfg"
    config.write_text(
        "<configuration>\n  <input>\n"
        f'    <net-file value="{GRID_NET}"/>\n    <route-files value="{one_car.name}"/>\n'
        "  </input>\n</configuration>\n"
    )
    with _world(user_traffic(config), Pose(101.6, 50.0, 0.0), cache_dir) as world:
        for _ in range(100):
            world.step()
        assert [o.obstacle_id for o in world.all_vehicles()] == ["car0"]
        assert world.sumo_agent_lane() == "B0B1_1"  # the home edge exists: derived net


def test_nearby_vehicles_are_libsumos_vehicles_within_range(grid_traffic, cache_dir):
    near_m = 40.0
    commands = _commands_through(WALK_START, WALK_WAYPOINTS)[:1500]
    compared = 0
    with _world(grid_traffic, WALK_START, cache_dir, seed=3, warmup_s=60.0) as world:
        for step, (speed, yaw_rate) in enumerate(commands):
            world.apply_command(speed, yaw_rate)
            world.step()
            if step % 25:
                continue
            pose = world.agent_pose()
            # also at the subscription's own range: vehicles are in by centre, not bumper
            for range_m in (near_m, world.config.subscription_range_m):
                near = {o.obstacle_id: o for o in world.nearby_obstacles(range_m)}
                every = [o for o in world.all_vehicles()
                         if math.hypot(o.x_m - pose.x_m, o.y_m - pose.y_m) <= range_m]
                assert set(near) == {o.obstacle_id for o in every}
                for vehicle in every:
                    seen = near[vehicle.obstacle_id]
                    assert (seen.x_m, seen.y_m, seen.vx_mps, seen.vy_mps) == pytest.approx(
                        (vehicle.x_m, vehicle.y_m, vehicle.vx_mps, vehicle.vy_mps), abs=1e-9)
                    assert (seen.length_m, seen.width_m) == (vehicle.length_m, vehicle.width_m)
                compared += len(every)
        with pytest.raises(SimulationError):
            world.nearby_obstacles(1000.0)  # beyond the subscription
    assert compared > 20


# --- pedestrian signals --------------------------------------------------------------------


@pytest.fixture(scope="module")
def signal_net(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("tls-net")
    net = folder / "tls.net.xml.gz"
    run_program(
        ["netgenerate", "--grid", "--grid.number", "3", "--grid.length", "100", "-L", "1",
         "--sidewalks.guess", "--crossings.guess", "--walkingareas", "--tls.guess",
         "--tls.guess.threshold", "0", "--seed", "1", "-o", net],
        what="building a grid with traffic lights",
    )
    return net


def _static_signal(net_path: Path):
    """crossing id -> function(time_s) -> (state char, when its colour last changed, when it
    next changes, when a vehicle link red at that change gets green) [s], from the net's
    programs."""
    net = sumolib.net.readNet(
        str(net_path), withInternal=True, withPedestrianConnections=True, withPrograms=True
    )
    expected = {}
    for tls in net.getTrafficLights():
        program = next(iter(tls.getPrograms().values()))
        phases = [(float(p.duration), p.state) for p in program.getPhases()]
        walkers = {
            index for _in, out_lane, index in tls.getConnections()
            if out_lane.getEdge().getFunction() == "crossing"
        }
        for _in_lane, out_lane, index in tls.getConnections():
            if out_lane.getEdge().getFunction() == "crossing":
                expected[out_lane.getEdge().getID()] = (phases, index, walkers)

    def at(crossing_id: str, time_s: float):
        phases, index, walkers = expected[crossing_id]
        cycle = sum(d for d, _ in phases)
        # the phases of four cycles from one before time_s, as (start, end, green?, states)
        first = time_s - time_s % cycle - cycle
        spans, start = [], first
        for _ in range(4):
            for duration, state in phases:
                spans.append((start, start + duration, state[index] in "Gg", state))
                start += duration
        now = next(i for i, (a, b, _, _) in enumerate(spans) if a <= time_s < b)
        green = spans[now][2]
        begin, end = now, now
        while spans[begin - 1][2] == green:
            begin -= 1
        while spans[end + 1][2] == green:
            end += 1
        held = [i for i, c in enumerate(spans[end][3]) if c in "rs" and i not in walkers]
        released = next(a for a, _, _, states in spans[end + 1 :]
                        if any(states[i] in "Gg" for i in held))
        return ("G" if green else "r"), spans[begin][0], spans[end][1], released

    return expected, at


def test_pedestrian_signal_matches_the_traffic_light_program(signal_net, cache_dir):
    expected, at = _static_signal(signal_net)
    checked = {"green": 0, "red": 0}
    with _world(TrafficFiles(), Pose(-20.0, -20.0, 0.0), cache_dir, net=signal_net) as world:
        assert set(world.signalled_crossings()) == set(expected)
        for _ in range(1200):
            world.apply_command(0.0, 0.0)
            world.step()
            now_s = world.sumo_time_s
            for crossing_id in expected:
                # a light due to switch at t still shows its old state after the step to t
                # (it reports 0 s to the switch); the new one shows from the next step
                # the light's colour, not the program's phase, is what changes
                char, since_s, switch_s, released_s = at(crossing_id, now_s - 1e-6)
                signal = world.pedestrian_signal(crossing_id)
                assert signal.state == ("green" if char in "Gg" else "red"), (crossing_id, now_s)
                assert signal.seconds_to_switch == pytest.approx(switch_s - now_s, abs=1e-6)
                assert signal.seconds_since_switch == pytest.approx(now_s - since_s, abs=1e-6)
                if signal.green:  # crossing traffic is held a while after the green ends
                    assert signal.clearance_s == pytest.approx(released_s - switch_s, abs=1e-6)
                    assert signal.clearance_s > 0
                checked[signal.state] += 1
        assert world.pedestrian_signal(":no_such_c0") is None
    assert checked["green"] > 100 and checked["red"] > 100


def test_signal_ahead_is_the_crossing_the_agent_walks_into(signal_net, cache_dir):
    # walk north on the east sidewalk of the road into junction B1 at (100, 100): the
    # crossing south of it is under the agent's feet first, then stays until it is left
    net = sumolib.net.readNet(str(signal_net), withInternal=True)
    crossing = next(e for e in net.getEdges(withInternal=True) if e.getFunction() == "crossing"
                    and {c.getID() for c in e.getCrossingEdges()} == {"B1B0", "B0B1"})
    (cx0, cy), (cx1, _) = crossing.getLanes()[0].getShape()
    start = Pose(max(cx0, cx1) - 1.5, cy - 10.0, math.pi / 2)
    seen = []
    with _world(TrafficFiles(), start, cache_dir, net=signal_net, signal_lookahead_m=5.0) as world:
        assert world.pedestrian_signal_ahead() is None  # 10 m away, looking 5 m ahead
        world.apply_command(1.0, 0.0)
        for _ in range(100):
            world.step()
            signal = world.pedestrian_signal_ahead()
            seen.append(None if signal is None else (signal.crossing_id, signal.distance_m))
            if signal is not None:
                state = world.pedestrian_signal(signal.crossing_id)
                assert signal.green == state.green
                assert (signal.state, signal.seconds_to_switch) == (
                    state.state, state.seconds_to_switch)
    ids = {s[0] for s in seen if s is not None}
    assert ids == {crossing.getID()}
    distances = [s[1] for s in seen if s is not None]
    assert distances[0] == pytest.approx(5.0, abs=0.15)
    assert distances == sorted(distances, reverse=True) and distances[-1] == 0.0


@pytest.mark.slow
def test_the_navigator_crosses_a_signalled_crossing_on_green_only(signal_net, cache_dir):
    # north on the west sidewalk of the road B0-B1, over the crossing south of junction B1
    # (x 96.8 -> 103.2 at y 94.8) to the east sidewalk; the agent sets off at the end of a
    # red phase and among random traffic, so it waits for the light and for vehicles
    from rcr_sumo.maps.nets import resolve_net
    from rcr_sumo.maps.rasterise import rasterise_net
    from rcr_sumo.maps.semantic_map import Label
    from rcr_sumo.navigator import NavigationStatus, Navigator, NavigatorConfig
    from rcr_sumo.sim.perception import SensorConfig

    ground = rasterise_net(resolve_net(signal_net), resolution_m=0.5)
    traffic = random_traffic(signal_net, cache_dir, TrafficConfig(seed=3, end_s=400))
    crossing_id = ":B1_c2"
    start, goal = Pose(95.75, 82.75, math.pi / 2), (104.25, 82.75)
    assert ground.label_at(start.x_m, start.y_m) == ground.label_at(*goal) == Label.SIDEWALK
    config = NavigatorConfig(sensor=SensorConfig(range_m=20.0))
    entries, waits, on_crossing = [], set(), []
    sumo = SumoConfig(warmup_s=40.0)
    with SumoWorld(signal_net, traffic, ground, start, sumo, cache_dir=cache_dir) as world:
        signal = world.pedestrian_signal_at(100.0, 94.8)
        assert signal.crossing_id == crossing_id
        assert signal.green == world.pedestrian_signal(crossing_id).green
        assert world.pedestrian_signal_at(90.0, 80.0) is None  # no crossing there
        navigator = Navigator(world, "F goal & G(!road & !grass)", goal, config)
        was_on = False
        for _ in range(900):
            report = navigator.step()
            waits.add(report.waiting)
            pose = world.agent_pose()
            on = ground.label_at(pose.x_m, pose.y_m) == Label.CROSSWALK
            if on:
                on_crossing.append(world.crossing_ahead())
                if not was_on:
                    entries.append(world.pedestrian_signal(crossing_id).state)
            was_on = on
            assert not world.safety_report().collision
            if report.status is not NavigationStatus.RUNNING:
                break
    assert report.status is NavigationStatus.REACHED, report.reason
    assert "red signal" in waits
    assert entries == ["green"]
    assert {c[0] for c in on_crossing if c is not None} == {crossing_id}


# --- determinism and the one-simulation guard ------------------------------------------------


def run_scripted_episode(net: str, routes: str, cache_dir: str, seed: int, steps: int):
    """A scripted walk among traffic; every step's pose and nearby vehicles (worker target)."""
    traffic = TrafficFiles(route_paths=(Path(routes),))
    commands = _commands_through(WALK_START, WALK_WAYPOINTS)[:steps]
    trace = []
    with _world(traffic, WALK_START, cache_dir, net=Path(net), seed=seed, warmup_s=60.0) as world:
        for speed, yaw_rate in commands:
            world.apply_command(speed, yaw_rate)
            world.step()
            pose = world.agent_pose()
            vehicles = tuple((o.obstacle_id, o.x_m, o.y_m, o.speed_mps)
                             for o in world.nearby_obstacles(50.0))
            trace.append((world.time_s, pose.x_m, pose.y_m, pose.yaw_rad, vehicles))
    return trace


@pytest.mark.slow
def test_same_seed_gives_the_same_run_step_for_step(grid_traffic, cache_dir):
    args = (str(GRID_NET), str(grid_traffic.route_paths[0]), str(cache_dir), 7, 800)
    first = run_in_worker(run_scripted_episode, *args, timeout_s=120)
    second = run_in_worker(run_scripted_episode, *args, timeout_s=120)
    assert first.ok and second.ok, (first.failure, second.failure)
    assert len(first.value) == 800
    assert sum(len(step[-1]) for step in first.value) > 100  # there was traffic to compare
    assert first.value == second.value


def test_a_second_simulation_in_the_same_process_is_refused(cache_dir):
    with _world(TrafficFiles(), WALK_START, cache_dir) as world:
        with pytest.raises(SimulationError, match="already open"):
            _world(TrafficFiles(), WALK_START, cache_dir).start()
        world.step()  # the first is unharmed
    with _world(TrafficFiles(), WALK_START, cache_dir) as again:  # after close: fine
        again.step()
        assert again.time_s == pytest.approx(DT_S)
    with pytest.raises(SimulationError, match="not started"):
        again.step()


def test_only_lanes_with_motor_traffic_are_roads_the_agent_is_put_on():
    assert _carries_motor_traffic({"passenger", "bus", "bicycle"})
    assert _carries_motor_traffic({"bus"})  # a bus lane
    assert not _carries_motor_traffic({"bicycle"})  # a cycle path (SUMO: "no sidewalk")
    assert not _carries_motor_traffic({"bicycle", "emergency"})
    assert not _carries_motor_traffic({"pedestrian", "passenger"})  # a shared space
    assert not _carries_motor_traffic({"tram"})


@pytest.mark.sumo
def test_the_village_cycle_path_is_no_road(cache_dir):
    # the lane SUMO refused to put the person on (FatalTraCIError, village episode 2, full)
    net_path = NETS_DIR / "village" / "village.net.xml.gz"
    net = sumolib.net.readNet(str(net_path))
    (lane,) = net.getEdge("642885653#0").getLanes()
    assert lane.getPermissions() == {"bicycle"}
    x_m, y_m = LineString(lane.getShape()).interpolate(0.5, normalized=True).coords[0]
    index = _StreetIndex(StreetGeometry.from_net(net_path))
    assert not index.on_road(x_m, y_m)


def test_an_edge_named_like_a_lane_does_not_hide_a_junction_s_road(tmp_path):
    # The walk through a junction's lanes once kept lane ids (walking back) and edge ids
    # (walking on) in one set: edge "a_1" after lane "a_1" of edge "a" was skipped, and the
    # left turn between two streets with sidewalks was no road.
    lanes = '<lane index="0" allow="pedestrian" width="2"/><lane index="1" allow="passenger"/>'
    net_path = _plain_net(
        tmp_path,
        '<node id="n0" x="0" y="0"/><node id="n1" x="50" y="0"/><node id="n2" x="50" y="50"/>',
        f'<edge id="a" from="n0" to="n1" numLanes="2">{lanes}</edge>'
        f'<edge id="a_1" from="n1" to="n2" numLanes="2">{lanes}</edge>',
    )
    net = sumolib.net.readNet(str(net_path), withInternal=True)
    (turn,) = net.getEdge(":n1_0").getLanes()
    assert [lane.getID() for lane in turn.getIncoming()] == ["a_1"]  # a lane named as an edge
    assert turn.getID() in StreetGeometry.from_net(net_path).road_lane_ids


def test_a_car_stops_for_the_agent_inside_a_junction(cache_dir, tmp_path):
    # the junction's interior is the car's internal lane: left off the roads, the person was
    # kept on its home route there and cars drove through it (town10hd: half the collisions)
    traffic = _write_single_car(tmp_path)
    min_speed, front_y, gap, lane = _watch_car(traffic, Pose(101.6, 100.0, 0.0), cache_dir)
    # one of B1's internal lanes of motor traffic (not its crossing or a walking area)
    assert lane.startswith(":B1_") and lane in StreetGeometry.from_net(GRID_NET).road_lane_ids
    assert min_speed < 0.1 and front_y < 100.0 - 0.3
    assert gap > 0.5


def test_vehicle_routes_follow_the_lanes_a_car_takes_through_the_junction(cache_dir, tmp_path):
    # car0 drives north on B0B1 (x in [100, 103.2]) and turns right into B1C1 (y in
    # [96.8, 100]): its route passes the junction's inside, where a heading-only guess misses
    routes = tmp_path / "turn.rou.xml"
    routes.write_text(
        '<routes>\n  <vType id="car" vClass="passenger"/>\n'
        '  <route id="right" edges="B0B1 B1C1"/>\n'
        '  <vehicle id="car0" type="car" route="right" depart="1" departSpeed="max"/>\n'
        "</routes>\n"
    )
    with _world(TrafficFiles(route_paths=(routes,)), Pose(104.2, 20.0, 0.0), cache_dir) as world:
        for _ in range(40):
            world.apply_command(0.0, 0.0)
            world.step()
        front = libsumo.vehicle.getPosition("car0")
        route = world.vehicle_routes(["car0", "no-such-car"], 8.0)
        assert set(route) == {"car0"}
        route = route["car0"]
        assert libsumo.vehicle.getLaneID("car0") == "B0B1_1"
        assert np.allclose(route.path_xy_m[0], front, atol=1e-6)
        assert route.speed_mps == pytest.approx(libsumo.vehicle.getSpeed("car0"))
        assert route.max_accel_mps2 == libsumo.vehicle.getAccel("car0")
        assert route.max_speed_mps >= route.speed_mps
        path = LineString(route.path_xy_m)
        assert path.length >= min(route.max_speed_mps * 8.0, 90.0)
        # into the junction northwards, out of it eastwards on B1C1's road lane
        assert path.distance(Point(101.6, 90.0)) < 0.1
        assert path.distance(Point(150.0, 98.4)) < 0.1
        assert path.distance(Point(101.6, 110.0)) > 5.0  # not straight on
        for _ in range(60):  # on the junction's internal lane the rest of the turn remains
            world.apply_command(0.0, 0.0)
            world.step()
            if libsumo.vehicle.getLaneID("car0").startswith(":"):
                inside = LineString(world.vehicle_routes(["car0"], 8.0)["car0"].path_xy_m)
                assert inside.distance(Point(150.0, 98.4)) < 0.1
                break
        else:
            raise AssertionError("car0 never drove through the junction")


def test_a_queue_at_a_red_light_is_held_with_its_head(signal_net, cache_dir, tmp_path):
    # three cars north on A0A1 towards the light at A1, which turns red at about 42 s: once
    # the first waits at red, the ones behind it get no further than it can until it changes
    routes = tmp_path / "queue.rou.xml"
    cars = "".join(
        f'  <vehicle id="car{i}" type="car" route="north" depart="{40 + i * 2}" '
        'departSpeed="max"/>\n'
        for i in range(3)
    )
    routes.write_text(
        '<routes>\n  <vType id="car" vClass="passenger"/>\n'
        f'  <route id="north" edges="A0A1 A1A2"/>\n{cars}</routes>\n'
    )
    traffic = TrafficFiles(route_paths=(routes,))
    with _world(traffic, Pose(300.0, -50.0, 0.0), cache_dir, net=signal_net) as world:
        held = None
        for _ in range(1500):
            world.apply_command(0.0, 0.0)
            world.step()
            ids = libsumo.vehicle.getIDList()
            if len(ids) == 3 and all(libsumo.vehicle.getSpeed(v) < 0.01 for v in ids):
                upcoming = libsumo.vehicle.getNextTLS("car0")
                if upcoming and upcoming[0][3] == "r":
                    held = world.vehicle_routes(["car0", "car1", "car2"], 10.0)
                    break
        assert held is not None, "the three cars never queued at a red light"
        _tls, _link, to_stop_line_m, _state = libsumo.vehicle.getNextTLS("car0")[0]
        assert held["car0"].stop_at_m == pytest.approx(max(0.0, to_stop_line_m - 1.0))
        assert held["car0"].red_for_s > 0
        for follower, leader in (("car1", "car0"), ("car2", "car1")):
            _leader_id, gap_m = libsumo.vehicle.getLeader(follower, 60.0)
            assert held[follower].stop_at_m == pytest.approx(
                max(0.0, gap_m) + held[leader].stop_at_m
            )
            assert held[follower].red_for_s == held["car0"].red_for_s


@pytest.mark.parametrize("x_m", [101.6, 102.6])
def test_a_car_stops_for_the_agent_near_a_crossing_s_end(x_m, cache_dir, tmp_path):
    # :B1_c2 runs along x to about 103.7; at 102.6 the agent is 1.1 m from its end and still
    # in the car's lane. Moved there from the home route every step (as the bridge did within
    # 1.5 m of a crossing's ends), the person was invisible: the car drove through it.
    traffic = _write_single_car(tmp_path)
    min_speed, front_y, gap, lane = _watch_car(traffic, Pose(x_m, 94.8, 0.0), cache_dir)
    assert lane == ":B1_c2_0"
    assert min_speed < 0.1 and front_y < 92.8  # waiting at the stop line
    assert gap > 0.5
