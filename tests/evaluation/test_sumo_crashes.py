"""Pose traces that once segfaulted libsumo, replayed through the bridge without a planner.

Each trace is the agent's pose at every step of a shipped scenario's episode (recorded up to
the step where libsumo crashed, with the bridge of that time). The bridge must now place the
person along the whole trace, among the same traffic, without SUMO dying: each replay runs
in a worker process, so a segfault fails the test instead of killing the test run.
"""

from __future__ import annotations

import gzip
import json
import math
from pathlib import Path

import pytest

from rcr_sumo.evaluation.episode import prepare_traffic
from rcr_sumo.maps.rasterise import cached_semantic_map
from rcr_sumo.scenario import load_scenario
from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.sumo.config import SumoConfig
from rcr_sumo.sim.sumo.world import SumoWorld
from rcr_sumo.sim.worker import run_in_worker

pytestmark = pytest.mark.sumo

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(__file__).resolve().parents[1] / "sim" / "data"


class _Replay(SumoWorld):
    """A SumoWorld whose next pose comes from a list, not from integrating a command."""

    def __init__(self, poses, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._trace = iter(poses)

    def _commanded_pose(self, dt_s: float) -> Pose:
        return next(self._trace)


def replay(scenario_file: str, poses_file: str, out_dir: str) -> dict:
    scenario = load_scenario(scenario_file)
    with gzip.open(poses_file, "rt") as stream:
        poses = [Pose(*p) for p in json.load(stream)]
    semantic = cached_semantic_map(scenario.net, scenario.resolution_m)
    traffic = prepare_traffic(scenario, Path(out_dir))
    config = SumoConfig(
        step_length_s=scenario.step_length_s,
        seed=scenario.seed,
        agent_radius_m=scenario.navigator.dwa.robot_radius_m,
    )
    # the first pose is where the agent was added; each step then takes the next one
    world = _Replay(
        poses[1:], scenario.net.net_path, traffic, semantic, poses[0], config,
        cache_dir=Path(out_dir) / "sumo",
    )
    with world:
        collision_steps = 0
        for _ in range(len(poses) - 1):
            world.step()
            collision_steps += world.safety_report().collision
        return {
            "steps": len(poses) - 1,
            "modes": dict(world.placement.keep_route_counts),
            "max_placement_error_m": world.placement.max_error_m,
            "collision_steps": collision_steps,
        }


@pytest.mark.slow
@pytest.mark.parametrize(
    "scenario, trace, modes",
    [
        # keepRoute 0 off a crossing onto the walking area its own route ended on
        ("downtown-jammed", "downtown-full-1-poses.json.gz", {0, 3, 6}),
        # keepRoute 6 mapped a road point onto a walking area and sat there 67 steps
        ("town10hd", "town10hd-random-8-poses.json.gz", {0, 3, 6}),
        # keepRoute 6 mapped a road point beside a crossing onto the crossing; the next
        # keepRoute 6 move crashed
        ("downtown-jammed", "downtown-random-22-poses.json.gz", {0, 3, 6}),
        # keepRoute 0 along a crossing against its lane's direction, 1.5 m in from its end,
        # from the (walking area, walking area) route SUMO made for the move before: SUMO
        # mapped the point onto the walking area (the crossing's lane is now named); it
        # also crosses a junction's interior, a road lane since the internal lanes are roads
        ("downtown-jammed", "downtown-reactive-37-poses.json.gz", {0, 3, 6}),
        # keepRoute 6 on a road put the person on the bicycle path beside it: SUMO stopped,
        # "could not find sidewalk on edge" (the road lane under the agent is now named)
        ("downtown-jammed", "downtown-full-71-poses.json.gz", {0, 3, 6}),
    ],
)
def test_a_trace_that_crashed_libsumo_now_replays_to_its_end(scenario, trace, modes, tmp_path):
    result = run_in_worker(
        replay, str(ROOT / "scenarios" / f"{scenario}.toml"), str(DATA / trace), str(tmp_path),
        timeout_s=300,
    )
    assert result.ok, result.failure
    assert result.value["steps"] > 1700
    assert set(result.value["modes"]) == modes  # crossing, elsewhere (and road) all used
    assert math.isfinite(result.value["max_placement_error_m"])


@pytest.mark.slow
def test_a_car_brakes_for_the_agent_that_walked_out_of_a_junction_into_its_lane(tmp_path):
    # Downtown full episode 3 (at 918b113): the agent walked 94#1 -> junction 90 -> 94#2 down
    # the middle of the lane, and car 51, coming the same way 19 m behind at 12 m/s, drove
    # into it at 66.6 s without braking: SUMO had the person on 94#2_1 with the route it had
    # extended through the junction. Put on 94#2_1 from the home route, the car stops.
    result = run_in_worker(
        replay, str(ROOT / "scenarios" / "downtown-jammed.toml"),
        str(DATA / "downtown-full-3-poses.json.gz"), str(tmp_path), timeout_s=300,
    )
    assert result.ok, result.failure
    assert result.value["steps"] == 666
    assert result.value["collision_steps"] == 0

