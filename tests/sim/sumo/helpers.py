"""What the SUMO bridge's tests share: the grid net, a world on it, scripted walks, one car."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from rcr_sumo.maps.semantic_map import SemanticMap
from rcr_sumo.sim.interface import Pose, unicycle_step
from rcr_sumo.sim.safety import check_safety
from rcr_sumo.sim.sumo.config import SumoConfig
from rcr_sumo.sim.sumo.traffic import TrafficFiles
from rcr_sumo.sim.sumo.world import SumoWorld
from rcr_sumo.sumo_tools import run_program
from tests.conftest import NETS_DIR

GRID_NET = NETS_DIR / "grid" / "grid.net.xml.gz"


DT_S = 0.1


WALK_SPEED_MPS = 1.2


def blank_map() -> SemanticMap:
    # the bridge only hands its ground map to the agent's sensor; these tests never read it
    return SemanticMap(np.zeros((2, 2), np.uint8), 1.0, (0.0, 0.0))


def sumo_world(traffic, start, cache_dir, net=GRID_NET, **config) -> SumoWorld:
    return SumoWorld(net, traffic, blank_map(), start, SumoConfig(**config), cache_dir=cache_dir)


def commands_through(start: Pose, waypoints) -> list[tuple[float, float]]:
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


def plain_net(folder: Path, nodes: str, edges: str, connections: str = "") -> Path:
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


def write_single_car(folder: Path) -> TrafficFiles:
    routes = folder / "one-car.rou.xml"
    routes.write_text(
        '<routes>\n  <vType id="car" vClass="passenger"/>\n'
        '  <route id="north" edges="B0B1 B1B2"/>\n'
        '  <vehicle id="car0" type="car" route="north" depart="1" departSpeed="max"/>\n'
        "</routes>\n"
    )
    return TrafficFiles(route_paths=(routes,))


def watch_car(traffic, agent: Pose, cache_dir, steps: int = 450, **config):
    """(min speed, max front y, min clearance, SUMO's lane of the agent) of car0 while the
    agent stands at ``agent``; ``config``: SumoConfig fields."""
    min_speed, max_front_y, min_gap = math.inf, -math.inf, math.inf
    with sumo_world(traffic, agent, cache_dir, **config) as world:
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
