"""Benchmark: a whole episode (navigator + SUMO + logging) against SUMO alone, same run.

    python tools/bench_episode.py [--scenario scenarios/downtown.toml] [--duration 300]
                                  [--episodes 0 1 2] [--repeats 1]

Each run is a worker process of its own (peak memory is the worker's). The episode runs
until the goal or ``--duration`` simulated seconds; SUMO alone then steps the same traffic
for the same simulated time. The ratio of the stepping loops' wall (and CPU) times is the
agent's overhead: planning, sensing, the DWA, moving the person, reading vehicles, the
safety check and the MCAP log.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from rcr_sumo.evaluation.episode import EpisodeRequest, prepare_traffic, run_episode
from rcr_sumo.scenario import load_scenario
from rcr_sumo.sim.sumo_bridge import SumoConfig, run_traffic_only
from rcr_sumo.sim.worker import run_in_worker


def episode_run(scenario_path: str, episode: int, output_dir: str):
    return run_episode(EpisodeRequest(scenario_path, episode, output_dir, picture=False))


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
    args = parser.parse_args()
    print(
        "| episode | outcome | simulated [s] | steps | episode loop wall [s] | SUMO alone wall [s] "
        "| ratio wall | ratio CPU | ms/step agent | peak RSS [MiB] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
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
            print(
                f"| {episode} | {outcome.reason} | {outcome.time_s:.1f} | {outcome.steps} "
                f"| {outcome.loop_wall_s:.2f} | {alone.wall_s:.2f} "
                f"| {outcome.loop_wall_s / alone.wall_s:.2f} "
                f"| {outcome.loop_cpu_s / alone.cpu_s:.2f} | {agent_ms:.2f} "
                f"| {ran.peak_rss_mib:.0f} |"
            )


if __name__ == "__main__":
    main()
