"""The departure hold: SUMO inserts no vehicle onto the agent (sim/sumo/departure_hold.py)."""

from __future__ import annotations

import math

import pytest

from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.sumo.traffic import TrafficFiles
from tests.sim.sumo.helpers import DT_S, commands_through, sumo_world

pytestmark = [pytest.mark.sumo, pytest.mark.slow]

# Down the middle of the road lane B0B1_1 (x = 101.6) towards its start at y = 7.2, on over
# the junction B0 and east onto the sidewalk; a car waits to depart at the lane's start
# from 2 s on. While the agent is on the lane, SUMO's own insertion check holds the car
# back; once the agent is past the lane's start (SUMO has it on B0's internal lane), SUMO
# inserted the car with its rear on the lane's first centimetre, over the agent.
START = Pose(101.6, 16.0, -math.pi / 2)
WAYPOINTS = [(101.6, 5.6), (106.5, 5.6)]


def _one_car_at_the_lane_start(folder):
    routes = folder / "behind.rou.xml"
    routes.write_text(
        '<routes><vType id="car" vClass="passenger"/><route id="north" edges="B0B1 B1B2"/>'
        '<vehicle id="car0" type="car" route="north" depart="2"/></routes>'
    )
    return TrafficFiles(route_paths=(routes,))


def _walk(traffic, cache_dir, **config):
    """(collided, agent's time on the sidewalk, car0's first time in SUMO, its top speed,
    departures held) for the walk, then 20 s of waiting."""
    commands = commands_through(START, WAYPOINTS) + [(0.0, 0.0)] * int(20.0 / DT_S)
    collided, off_road_s, seen_s, top_speed = False, None, None, 0.0
    with sumo_world(traffic, START, cache_dir, **config) as world:
        for speed, yaw_rate in commands:
            world.apply_command(speed, yaw_rate)
            world.step()
            collided |= world.safety_report().collision
            if off_road_s is None and world.agent_pose().x_m > 104.0:
                off_road_s = world.time_s
            car = [v for v in world.nearby_obstacles(60.0) if v.obstacle_id == "car0"]
            if car:
                seen_s = world.time_s if seen_s is None else seen_s
                top_speed = max(top_speed, car[0].speed_mps)
        held = world.departures.count
    return collided, off_road_s, seen_s, top_speed, held


def test_a_car_is_not_inserted_onto_the_agent_just_off_its_lane(cache_dir, tmp_path):
    traffic = _one_car_at_the_lane_start(tmp_path)
    collided, _off_road_s, _seen_s, _speed, held = _walk(traffic, cache_dir, departure_hold_m=0)
    assert collided and held == 0  # without the hold, SUMO put the car over the agent
    collided, off_road_s, seen_s, top_speed, held = _walk(traffic, cache_dir)
    assert not collided and held >= 1
    # it departed once the agent had left its spot, and drove off
    assert off_road_s is not None and seen_s is not None and seen_s < off_road_s + 2.0
    assert top_speed > 5.0
