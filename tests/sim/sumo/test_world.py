"""SumoWorld as a whole: a World, a user's sumocfg, determinism, one simulation per process."""

from __future__ import annotations

from pathlib import Path

import pytest

from rcr_sumo.errors import SimulationError
from rcr_sumo.sim.interface import Pose, World, unicycle_step
from rcr_sumo.sim.sumo.traffic import TrafficFiles, user_traffic
from rcr_sumo.sim.sumo.world import SumoWorld
from rcr_sumo.sim.worker import run_in_worker
from tests.sim.sumo.helpers import (
    DT_S,
    GRID_NET,
    WALK_START,
    WALK_WAYPOINTS,
    blank_map,
    commands_through,
    sumo_world,
    write_single_car,
)

pytestmark = pytest.mark.sumo


def test_a_sumo_world_is_a_world():
    assert isinstance(SumoWorld(GRID_NET, TrafficFiles(), blank_map(), WALK_START), World)


def test_pose_integration_matches_the_kinematic_world():
    from rcr_sumo.sim.kinematic import KinematicConfig, KinematicWorld

    start = Pose(1.0, 2.0, 0.3)
    kinematic = KinematicWorld(blank_map(), start, config=KinematicConfig(dt_s=DT_S))
    pose = start
    for speed, yaw_rate in [(1.0, 0.5), (0.0, -3.0), (1.4, 0.0), (0.7, 2.0)] * 10:
        kinematic.apply_command(speed, yaw_rate)
        kinematic.step()
        pose = unicycle_step(pose, speed, yaw_rate, DT_S)
        assert pose == kinematic.agent_pose()


def test_a_users_sumocfg_runs_on_the_derived_net(cache_dir, tmp_path):
    one_car = write_single_car(tmp_path).route_paths[0]
    config = tmp_path / "mine.sumocfg"
    config.write_text(
        "<configuration>\n  <input>\n"
        f'    <net-file value="{GRID_NET}"/>\n    <route-files value="{one_car.name}"/>\n'
        "  </input>\n</configuration>\n"
    )
    with sumo_world(user_traffic(config), Pose(101.6, 50.0, 0.0), cache_dir) as world:
        for _ in range(100):
            world.step()
        assert [o.obstacle_id for o in world.all_vehicles()] == ["car0"]
        assert world.sumo_agent_lane() == "B0B1_1"  # the home edge exists: derived net


def run_scripted_episode(net: str, routes: str, cache_dir: str, seed: int, steps: int):
    """A scripted walk among traffic; every step's pose and nearby vehicles (worker target)."""
    traffic = TrafficFiles(route_paths=(Path(routes),))
    commands = commands_through(WALK_START, WALK_WAYPOINTS)[:steps]
    trace = []
    config = {"seed": seed, "warmup_s": 60.0}
    with sumo_world(traffic, WALK_START, cache_dir, net=Path(net), **config) as world:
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
    with sumo_world(TrafficFiles(), WALK_START, cache_dir) as world:
        with pytest.raises(SimulationError, match="already open"):
            sumo_world(TrafficFiles(), WALK_START, cache_dir).start()
        world.step()  # the first is unharmed
    with sumo_world(TrafficFiles(), WALK_START, cache_dir) as again:  # after close: fine
        again.step()
        assert again.time_s == pytest.approx(DT_S)
    with pytest.raises(SimulationError, match="not started"):
        again.step()
