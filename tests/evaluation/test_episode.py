"""Whole episodes in SUMO traffic on the grid town: goals, relaxation, safety, crashes."""

from __future__ import annotations

import os
import signal
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from rcr_sumo.analysis.load import load_logs
from rcr_sumo.evaluation.episode import (
    EpisodeRequest,
    planned_log_path,
    run_episode,
    run_episode_isolated,
)
from rcr_sumo.recording.reader import read_episode_log
from rcr_sumo.recording.records import Outcome
from tests.conftest import NETS_DIR

pytestmark = [pytest.mark.sumo, pytest.mark.slow]

SCENARIO = """
[scenario]
name = "{name}"
net = "{net}"
seed = {seed}
time_limit_s = {limit}
output = "out"

[traffic]
kind = "random"
period_s = 4.0
end_s = 600

[agent]
{agent}

[sensor]
range_m = 40
"""


def _scenario(tmp_path, name, agent, seed=1, limit=200, task=None):
    path = tmp_path / f"{name}.toml"
    text = SCENARIO.format(name=name, net=NETS_DIR / "grid", seed=seed, limit=limit, agent=agent)
    path.write_text(text if task is None else f'{text}\n[task]\nformula = "{task}"\n')
    return str(path)


SAME_SIDE = "start_xy_m = [20.0, 95.8]\ngoal_xy_m = [80.0, 95.8]"  # along one sidewalk
ACROSS = "start_xy_m = [40.0, 95.8]\ngoal_xy_m = [125.0, 104.2]"  # across a street


def test_a_goal_on_the_same_sidewalk_is_reached_without_touching_the_road(tmp_path):
    outcome = run_episode(EpisodeRequest(_scenario(tmp_path, "same", SAME_SIDE), picture=False))
    assert outcome.success, outcome.reason
    assert outcome.distance_m["road"] == 0.0
    assert outcome.distance_m["crosswalk"] == 0.0
    assert outcome.relaxations == 0
    assert outcome.collisions == 0


def test_a_goal_across_the_street_is_reached_by_relaxing_crosswalks(tmp_path):
    outcome = run_episode(EpisodeRequest(_scenario(tmp_path, "across", ACROSS, limit=300)))
    assert outcome.success, outcome.reason
    assert outcome.relaxations >= 1
    assert all(region.startswith("crosswalk_") for region in outcome.relaxed_regions)
    assert outcome.distance_m["road"] == 0.0
    assert outcome.distance_m["crosswalk"] > 5.0
    assert outcome.collisions == 0
    log = read_episode_log(outcome.log_path)
    assert log.complete
    assert [r["chosen_region"] for r in log.relaxations] == list(outcome.relaxed_regions)
    assert len(log.steps) == outcome.steps
    # it held at the kerb for the light or a car, and only ever before the kerb
    held = [step for step in log.steps if step["waiting"]]
    assert held and {step["label"] for step in held} == {"sidewalk"}
    assert outcome.picture_path and os.path.getsize(outcome.picture_path) > 10_000


def test_violations_are_the_metres_on_the_classes_the_task_forbids(tmp_path):
    # A task that forbids only grass: the agent may cross the street anywhere, and no metre
    # on the road or a crosswalk is a violation.
    path = _scenario(tmp_path, "grassless", ACROSS, limit=300, task="F goal & G !grass")
    outcome = run_episode(EpisodeRequest(path, picture=False))
    assert outcome.outcome is Outcome.GOAL_REACHED and outcome.success, outcome.reason
    assert outcome.constrained_classes == ("grass",)
    assert outcome.distance_m["road"] + outcome.distance_m["crosswalk"] > 5.0
    assert outcome.violation_m == outcome.distance_m["grass"]
    log = read_episode_log(outcome.log_path)
    assert log.result["outcome"] == "goal reached"
    assert log.result["constrained_classes"] == ["grass"]
    row = load_logs(outcome.log_path).episodes.iloc[0]
    assert row["outcome"] == "goal reached" and row["violation_m"] == outcome.violation_m


def test_same_scenario_and_seed_give_the_same_trajectory(tmp_path):
    path = _scenario(tmp_path, "again", ACROSS, limit=40)
    runs = [
        run_episode_isolated(
            EpisodeRequest(path, output_dir=str(tmp_path / f"r{i}"), picture=False)
        )
        for i in range(2)
    ]
    steps = [read_episode_log(run.log_path).steps for run in runs]
    xy = [np.array([[s["x_m"], s["y_m"]] for s in run]) for run in steps]
    assert len(xy[0]) == len(xy[1]) > 100
    assert np.array_equal(xy[0], xy[1])


def test_replaying_the_recorded_commands_gives_the_same_walk_and_the_same_traffic(tmp_path):
    # the benchmark's floor (tools/bench_episode.py --floor) is this replay: it must be the
    # episode's own motion, with the vehicles reacting to the agent as they did
    path = _scenario(tmp_path, "replay", ACROSS, limit=60)
    episode = run_episode(EpisodeRequest(path, output_dir=str(tmp_path / "e"), picture=False))
    steps = read_episode_log(episode.log_path).steps
    commands = tuple((s["v_mps"], s["omega_radps"]) for s in steps)
    assert any(v > 0.5 for v, _ in commands)
    replay = run_episode(
        EpisodeRequest(
            path, output_dir=str(tmp_path / "r"), picture=False, replay_commands=commands
        )
    )
    again = read_episode_log(replay.log_path).steps
    assert len(again) == len(steps) == episode.steps
    for field in ("x_m", "y_m", "yaw_rad", "nearest_vehicle_m"):
        assert [s[field] for s in again] == [s[field] for s in steps], field
    assert replay.relaxations == 0 and replay.path_length_m == episode.path_length_m
    # the benchmark splits each loop's wall into SUMO's own step and the rest
    for run in (episode, replay):
        assert 0 < run.sumo_step_wall_s < run.loop_wall_s


def _is_episode_worker(pid: str, parent_pid: int) -> bool:
    """A spawned multiprocessing child of ours (not its resource tracker)."""
    try:
        with open(f"/proc/{pid}/stat") as stat:
            fields = stat.read().rsplit(")", 1)[1].split()
        with open(f"/proc/{pid}/cmdline", "rb") as cmdline:
            command = cmdline.read()
    except OSError:
        return False
    return int(fields[1]) == parent_pid and b"spawn_main" in command


def _kill_the_worker_soon(parent_pid: int, partial_log) -> None:
    """Kill the episode's worker process a second after its log was started."""
    deadline = time.time() + 120
    while time.time() < deadline:
        for entry in os.listdir("/proc"):
            if entry.isdigit() and _is_episode_worker(entry, parent_pid):
                while not partial_log.is_file() and time.time() < deadline:
                    time.sleep(0.05)
                time.sleep(1.0)  # let it get into the episode
                os.kill(int(entry), signal.SIGKILL)
                return
        time.sleep(0.05)


def test_a_killed_worker_is_a_failed_episode_and_the_next_one_runs(tmp_path):
    request = EpisodeRequest(_scenario(tmp_path, "killed", ACROSS), picture=False)
    log_path = planned_log_path(request)
    partial = log_path.with_name(log_path.name + ".partial")
    killer = threading.Thread(
        target=_kill_the_worker_soon, args=(os.getpid(), partial), daemon=True
    )
    killer.start()
    failed = run_episode_isolated(request)
    killer.join()
    assert not failed.success and failed.crashed
    assert "SIGKILL" in failed.reason or "killed" in failed.reason
    # The reason is on disk beside the cut-off log, where the analysis finds it.
    assert partial.is_file() and not log_path.exists()
    problems = load_logs(log_path.parent).problems
    assert any("incomplete log: crashed: killed by SIGKILL" in line for line in problems), problems
    following = run_episode_isolated(
        EpisodeRequest(_scenario(tmp_path, "next", SAME_SIDE), picture=False)
    )
    assert following.success, following.reason


SAMPLED = """[agent.sample]
seed = {seed}
min_distance_m = 40
max_distance_m = 120"""


def test_no_collisions_over_twenty_seeded_episodes(tmp_path):
    paths = [
        _scenario(tmp_path, f"seeded{seed}", SAMPLED.format(seed=seed), seed=seed, limit=150)
        for seed in range(20)
    ]
    # In workers, as in a batch: a SUMO crash must not take the test run with it. Two at a
    # time (the machine's two cores): this test was a quarter of the suite's time.
    requests = [EpisodeRequest(path, record=False, picture=False) for path in paths]
    with ThreadPoolExecutor(max_workers=2) as pool:
        outcomes = list(pool.map(run_episode_isolated, requests))
    assert sum(o.collisions for o in outcomes) == 0, [o.reason for o in outcomes if o.collisions]
    # Most arrive; the rest run out of time waiting at crossings (see BENCHMARKS.md).
    assert sum(o.success for o in outcomes) >= 12, [o.reason for o in outcomes]
