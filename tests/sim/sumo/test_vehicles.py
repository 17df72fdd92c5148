"""Vehicles from SUMO: those near the agent, where they are going, and the lane-change hold."""

from __future__ import annotations

import math

import libsumo
import numpy as np
import pytest
from shapely.geometry import LineString, Point

from rcr_sumo.errors import SimulationError
from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.sumo.config import SumoConfig
from rcr_sumo.sim.sumo.traffic import TrafficFiles
from rcr_sumo.sim.sumo.world import SumoWorld
from tests.sim.sumo.helpers import (
    WALK_START,
    WALK_WAYPOINTS,
    blank_map,
    commands_through,
    sumo_world,
)

pytestmark = pytest.mark.sumo


def test_nearby_vehicles_are_libsumos_vehicles_within_range(grid_traffic, cache_dir):
    near_m = 40.0
    commands = commands_through(WALK_START, WALK_WAYPOINTS)[:1500]
    compared = 0
    with sumo_world(grid_traffic, WALK_START, cache_dir, seed=3, warmup_s=60.0) as world:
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
    traffic = TrafficFiles(route_paths=(routes,))
    with sumo_world(traffic, Pose(104.2, 20.0, 0.0), cache_dir) as world:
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
    with sumo_world(traffic, Pose(300.0, -50.0, 0.0), cache_dir, net=signal_net) as world:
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
    with SumoWorld(merge_net, traffic, blank_map(), agent, config, cache_dir=cache_dir) as world:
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
