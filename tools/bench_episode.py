"""Benchmark: a whole episode (navigator + SUMO + logging) against SUMO alone, same run.

    python tools/bench_episode.py [--scenario scenarios/downtown.toml] [--duration 300]
                                  [--episodes 0 1 2] [--repeats 1]

Each run is a worker process of its own (peak memory is the worker's). The episode runs
until the goal or ``--duration`` simulated seconds; SUMO alone then steps the same traffic
for the same simulated time. The ratio of the stepping loops' wall (and CPU) times is the
agent's overhead: planning, sensing, the DWA, moving the person, reading vehicles, the
safety check and the MCAP log.

``--floor`` also replays each episode's recorded commands with no navigator (same
trajectory, same traffic): SUMO, moving the person, the safety check and the log only. Its
ratio to SUMO alone is what any planner starts from; the episode's minus the floor's is
sensing, planning and control.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from rcr_sumo.analysis.load import load_logs
from rcr_sumo.evaluation.episode import EpisodeRequest, prepare_traffic, run_episode
from rcr_sumo.scenario import load_scenario
from rcr_sumo.sim.sumo_bridge import SumoConfig, run_traffic_only
from rcr_sumo.sim.worker import run_in_worker


def episode_run(scenario_path: str, episode: int, output_dir: str):
    return run_episode(EpisodeRequest(scenario_path, episode, output_dir, picture=False))


def replay_run(scenario_path: str, episode: int, output_dir: str, commands):
    request = EpisodeRequest(
        scenario_path, episode, output_dir, picture=False, replay_commands=tuple(commands)
    )
    return run_episode(request)


def recorded_commands(log_path: str) -> list[tuple[float, float]]:
    steps = load_logs([log_path]).steps.sort_values("step")
    return list(zip(steps["v_mps"].astype(float), steps["omega_radps"].astype(float), strict=True))


def traffic_only(scenario_path: str, output_dir: str, duration_s: float):
    scenario = load_scenario(scenario_path)
    traffic = prepare_traffic(scenario, Path(output_dir))
    config = SumoConfig(step_length_s=scenario.step_length_s, seed=scenario.seed)
    return run_traffic_only(
        scenario.net.net_path, traffic, duration_s, config, cache_dir=Path(output_dir) / "sumo"
    )


def with_time_limit(scenario_path: str, duration_s: float, folder: Path) -> str:
    text = Path(scenario_path).read_text()
    scenario = load_scenario(scenario_path)
    lines = [line for line in text.splitlines() if not line.startswith("time_limit_s")]
    out = folder / Path(scenario_path).name
    body = "\n".join(lines).replace("[scenario]", f"[scenario]\ntime_limit_s = {duration_s:g}", 1)
    body = body.replace(f'net = "{_net_line(text)}"', f'net = "{scenario.net.folder.resolve()}"')
    out.write_text(body)
    return str(out)


def _net_line(text: str) -> str:
    for line in text.splitlines():
        if line.startswith("net = "):
            return line.split('"')[1]
    return ""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="scenarios/downtown.toml")
    parser.add_argument("--duration", type=float, default=300.0)
    parser.add_argument("--episodes", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument(
        "--floor", action="store_true", help="also replay the commands with no navigator"
    )
    args = parser.parse_args()
    floor_head = " floor loop wall [s] | floor ratio wall |" if args.floor else ""
    print(
        "| episode | outcome | simulated [s] | steps | episode loop wall [s] | SUMO alone wall [s] "
        f"| ratio wall | ratio CPU | ms/step agent | peak RSS [MiB] |{floor_head}"
    )
    print("|---|---|---|---|---|---|---|---|---|---|" + ("---|---|" if args.floor else ""))
    with tempfile.TemporaryDirectory() as tmp:
        scenario_path = with_time_limit(args.scenario, args.duration, Path(tmp))
        for episode in args.episodes:
            out = str(Path(tmp) / f"e{episode}")
            ran = run_in_worker(episode_run, scenario_path, episode, out)
            if not ran.ok:
                print(f"| {episode} | worker failed: {ran.failure} | | | | | | | | |")
                continue
            outcome = ran.value
            alone = run_in_worker(traffic_only, scenario_path, out, outcome.time_s).value
            steps = max(outcome.steps, 1)
            agent_ms = (outcome.loop_wall_s - alone.wall_s) / steps * 1000
            floor = ""
            if args.floor:
                floor = " " + _floor_cells(scenario_path, episode, outcome, alone, Path(tmp))
            print(
                f"| {episode} | {outcome.reason} | {outcome.time_s:.1f} | {outcome.steps} "
                f"| {outcome.loop_wall_s:.2f} | {alone.wall_s:.2f} "
                f"| {outcome.loop_wall_s / alone.wall_s:.2f} "
                f"| {outcome.loop_cpu_s / alone.cpu_s:.2f} | {agent_ms:.2f} "
                f"| {ran.peak_rss_mib:.0f} |{floor}"
            )


def _floor_cells(scenario_path: str, episode: int, outcome, alone, tmp: Path) -> str:
    """The replay's loop wall and its ratio to SUMO alone, as two table cells."""
    folder = tmp / f"floor{episode}"
    folder.mkdir()
    # the replay runs exactly as long as the episode did (its goal is not checked)
    replay_scenario = with_time_limit(scenario_path, outcome.time_s, folder)
    commands = recorded_commands(outcome.log_path)
    ran = run_in_worker(replay_run, replay_scenario, episode, str(folder / "out"), commands)
    if not ran.ok:
        return f"replay failed: {ran.failure} | |"
    replay = ran.value
    return f"{replay.loop_wall_s:.2f} | {replay.loop_wall_s / alone.wall_s:.2f} |"


if __name__ == "__main__":
    main()
