"""The navigator on the grid net in SUMO with one scripted vehicle: what the crossing checks
of issue 15 (tests/sim/sumo/test_crossing_checks.py) look at, step by step."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from rcr_sumo.maps.rasterise import rasterise_net
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.navigator import NavigationStatus, Navigator, NavigatorConfig
from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.perception import SensorConfig
from rcr_sumo.sim.sumo.config import SumoConfig
from rcr_sumo.sim.sumo.traffic import TrafficFiles
from rcr_sumo.sim.sumo.world import SumoWorld
from tests.conftest import shipped_net_files
from tests.sim.sumo.helpers import GRID_NET

CROSSWALKS_ALLOWED = "F goal & G(!road & !grass)"
STREET = (Label.ROAD, Label.CROSSWALK)
CONFIG = NavigatorConfig(sensor=SensorConfig(full=True))


def grid_ground() -> SemanticMap:
    return rasterise_net(shipped_net_files("grid"), resolution_m=0.5)


def one_vehicle(
    folder: Path, edges: str, depart_s: float, speed: str = "0", red_running_s: float = 0.0
) -> TrafficFiles:
    """A route file with one passenger car, ``car0``, along ``edges``; it drives on through a
    light that turned red less than ``red_running_s`` ago (SUMO's jmDriveAfterRedTime)."""
    routes = folder / "one-vehicle.rou.xml"
    red = f' jmDriveAfterRedTime="{red_running_s:g}"' if red_running_s > 0 else ""
    routes.write_text(
        f'<routes><vType id="car" vClass="passenger"{red}/>'
        f'<route id="r" edges="{edges}"/>'
        f'<vehicle id="car0" type="car" route="r" depart="{depart_s:g}" departSpeed="{speed}"/>'
        "</routes>"
    )
    return TrafficFiles(route_paths=(routes,))


@dataclass
class Run:
    """One episode: per step the agent's time, pose and ground, its wait, and car0."""

    status: NavigationStatus = NavigationStatus.RUNNING
    times_s: list[float] = field(default_factory=list)
    poses: list[Pose] = field(default_factory=list)
    labels: list[Label] = field(default_factory=list)
    waiting: list[str] = field(default_factory=list)
    car: list[tuple[float, float, float] | None] = field(default_factory=list)  # x, y, speed
    collided: bool = False
    min_gap_m: float = math.inf

    def entries(self) -> list[int]:
        """Steps at which the agent stepped from off the street onto it."""
        on = [label in STREET for label in self.labels]
        return [i for i in range(1, len(on)) if on[i] and not on[i - 1]]

    def car_speeds(self, first: int = 0, last: int | None = None) -> list[float]:
        return [c[2] for c in self.car[first:last] if c is not None]


def navigate(
    ground: SemanticMap, traffic: TrafficFiles, start: Pose, goal, cache_dir,
    max_s: float = 120.0, sumo: SumoConfig = SumoConfig(), config: NavigatorConfig = CONFIG,  # noqa: B008
    world_type: type[SumoWorld] = SumoWorld,
) -> Run:
    run = Run()
    with world_type(GRID_NET, traffic, ground, start, sumo, cache_dir=cache_dir) as world:
        navigator = Navigator(world, CROSSWALKS_ALLOWED, goal, config)
        for _ in range(int(max_s / sumo.step_length_s)):
            report = navigator.step()
            pose = world.agent_pose()
            run.times_s.append(report.time_s)
            run.poses.append(pose)
            run.labels.append(ground.label_at(pose.x_m, pose.y_m))
            run.waiting.append(report.waiting)
            cars = [v for v in world.nearby_obstacles(60.0) if v.obstacle_id == "car0"]
            run.car.append((cars[0].x_m, cars[0].y_m, cars[0].speed_mps) if cars else None)
            safety = world.safety_report()
            run.collided |= safety.collision
            run.min_gap_m = min(run.min_gap_m, safety.min_clearance_m)
            if report.status is not NavigationStatus.RUNNING:
                run.status = report.status
                break
    return run


class NoRoutesWorld(SumoWorld):
    """SUMO that tells no routes: the guard predicts its vehicles along straight lines."""

    vehicle_routes = None
