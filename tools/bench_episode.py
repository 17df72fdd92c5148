"""Benchmark: a whole episode (navigator + SUMO + logging) against SUMO alone, same run.

    python tools/bench_episode.py [--scenario scenarios/downtown.toml ...] [--duration 300]
                                  [--episodes 0 1 2] [--repeats 1]
                                  [--floor] [--floor-busy-ms MS]

Each run is a worker process of its own (peak memory is the worker's). Several
``--scenario`` files are measured one after the other in one run, a row per episode each
(a big town against downtown, issue 21). The episode runs
until the goal or ``--duration`` simulated seconds; SUMO alone then steps the same traffic
for the same simulated time. The ratio of the stepping loops' wall (and CPU) times is the
agent's overhead: planning, sensing, the DWA, moving the person, reading vehicles, the
safety check and the MCAP log. ``--repeats N`` runs every measurement N times, interleaved,
and keeps the fastest of each (noise on a shared machine only adds time).

``--floor`` also replays each episode's recorded commands with no navigator (same
trajectory, same traffic): SUMO, moving the person, the safety check and the log only. Its
ratio to SUMO alone is what any planner starts from; the episode's minus the floor's is
sensing, planning and control.

``--floor-busy-ms MS`` replays once more, spinning MS ms of plain Python (no large arrays)
between the steps, as a planner's time would be spent but without its work: how much
dearer SUMO's own step gets when the core does something else between steps. The
"SUMO step" columns are the part of each loop spent inside SUMO's simulation step.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from rcr_sumo.analysis.load import load_logs
from rcr_sumo.caches import cache_root
from rcr_sumo.evaluation import episode as episode_module
from rcr_sumo.evaluation.episode import EpisodeRequest, prepare_traffic, run_episode
from rcr_sumo.scenario import load_scenario
from rcr_sumo.sim.sumo.benchmark import run_traffic_only
from rcr_sumo.sim.sumo.config import SumoConfig
from rcr_sumo.sim.worker import run_in_worker


def episode_run(scenario_path: str, episode: int, output_dir: str):
    return run_episode(EpisodeRequest(scenario_path, episode, output_dir, picture=False))


def replay_run(scenario_path: str, episode: int, output_dir: str, commands):
    request = EpisodeRequest(
        scenario_path, episode, output_dir, picture=False, replay_commands=tuple(commands)
    )
    return run_episode(request)


def busy_replay_run(scenario_path: str, episode: int, output_dir: str, commands, busy_ms: float):
    """The replay with ``busy_ms`` of a busy-waiting Python loop before each step.

    Runs in a worker process of its own, so replacing the replay's step here touches no
    other run.
    """
    replay_step = episode_module.CommandReplay.step

    def busy_then_step(replay):
        until = time.perf_counter() + busy_ms / 1000
        while time.perf_counter() < until:
            pass
        return replay_step(replay)

    episode_module.CommandReplay.step = busy_then_step
    return replay_run(scenario_path, episode, output_dir, commands)


def recorded_commands(log_path: str) -> list[tuple[float, float]]:
    steps = load_logs([log_path]).steps.sort_values("step")
    return list(zip(steps["v_mps"].astype(float), steps["omega_radps"].astype(float), strict=True))


def traffic_only(scenario_path: str, duration_s: float):
    scenario = load_scenario(scenario_path)
    traffic = prepare_traffic(scenario, cache_root())  # the episodes' traffic and net
    config = SumoConfig(step_length_s=scenario.step_length_s, seed=scenario.seed)
    return run_traffic_only(scenario.net.net_path, traffic, duration_s, config)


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
    parser.add_argument("--scenario", nargs="+", default=["scenarios/downtown.toml"])
    parser.add_argument("--duration", type=float, default=300.0)
    parser.add_argument("--episodes", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument(
        "--repeats", type=int, default=1, help="run every measurement this often, keep the fastest"
    )
    parser.add_argument(
        "--floor", action="store_true", help="also replay the commands with no navigator"
    )
    parser.add_argument(
        "--floor-busy-ms",
        type=float,
        default=None,
        help="also replay with this many ms of busy Python between the steps (implies --floor)",
    )
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error("--repeats must be at least 1")
    head = [
        "scenario",
        "episode",
        "outcome",
        "simulated [s]",
        "steps",
        "episode loop wall [s]",
        "SUMO step in episode [s]",
        "SUMO alone wall [s]",
        "ratio wall",
        "ratio CPU",
        "ms/step agent",
        "ms/step episode",
        "peak RSS [MiB]",
    ]
    if args.floor or args.floor_busy_ms is not None:
        head += ["floor loop wall [s]", "SUMO step in floor [s]", "floor ratio wall"]
    if args.floor_busy_ms is not None:
        head += [f"busy {args.floor_busy_ms:g} ms floor: loop wall [s]", "SUMO step in it [s]"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    with tempfile.TemporaryDirectory() as tmp:
        for number, scenario in enumerate(args.scenario):
            folder = Path(tmp) / f"s{number}"
            folder.mkdir()
            scenario_path = with_time_limit(scenario, args.duration, folder)
            name = load_scenario(scenario_path).name
            for episode in args.episodes:
                cells = _episode_cells(args, scenario_path, episode, folder / f"e{episode}")
                print("| " + " | ".join([name, *cells]) + " |", flush=True)


def _episode_cells(args, scenario_path: str, episode: int, folder: Path) -> list[str]:
    """One table row: each measurement repeated, interleaved, the fastest run of each kept.

    Noise on a shared machine only ever adds time, so the fastest of a few runs is the
    closest to the code's own cost.
    """
    floor = args.floor or args.floor_busy_ms is not None
    episodes, alones, plains, busies = [], [], [], []
    replay_inputs = None
    for repeat in range(args.repeats):
        out = folder / f"run{repeat}"
        ran = run_in_worker(episode_run, scenario_path, episode, str(out))
        if not ran.ok:
            return [str(episode), f"worker failed: {ran.failure}"]
        episodes.append(ran)
        outcome = ran.value
        alones.append(run_in_worker(traffic_only, scenario_path, outcome.time_s).value)
        if not floor:
            continue
        if replay_inputs is None:
            replay_inputs = _replay_inputs(scenario_path, outcome, folder)
        replay_scenario, commands = replay_inputs
        ran = run_in_worker(replay_run, replay_scenario, episode, str(out / "plain"), commands)
        plains.append(ran.value if ran.ok else None)
        if args.floor_busy_ms is not None:
            ran = run_in_worker(
                busy_replay_run,
                replay_scenario,
                episode,
                str(out / "busy"),
                commands,
                args.floor_busy_ms,
            )
            busies.append(ran.value if ran.ok else None)
    outcome = min((ran.value for ran in episodes), key=lambda o: o.loop_wall_s)
    alone = min(alones, key=lambda a: a.wall_s)
    steps = max(outcome.steps, 1)
    agent_ms = (outcome.loop_wall_s - alone.wall_s) / steps * 1000
    cells = [
        str(episode),
        outcome.reason,
        f"{outcome.time_s:.1f}",
        str(outcome.steps),
        f"{outcome.loop_wall_s:.2f}",
        f"{outcome.sumo_step_wall_s:.2f}",
        f"{alone.wall_s:.2f}",
        f"{outcome.loop_wall_s / alone.wall_s:.2f}",
        f"{min(r.value.loop_cpu_s for r in episodes) / min(a.cpu_s for a in alones):.2f}",
        f"{agent_ms:.2f}",
        f"{outcome.loop_wall_s / steps * 1000:.2f}",
        f"{max(ran.peak_rss_mib for ran in episodes):.0f}",
    ]
    if floor:
        plain = _fastest(plains)
        cells += _replay_cells(plain)
        cells.append(f"{plain.loop_wall_s / alone.wall_s:.2f}" if plain else "")
    if args.floor_busy_ms is not None:
        cells += _replay_cells(_fastest(busies))
    return cells


def _replay_inputs(scenario_path: str, outcome, folder: Path) -> tuple[str, list]:
    """A scenario ending when the episode ended (the replay's goal is not checked), and the
    episode's recorded commands."""
    folder.mkdir(parents=True, exist_ok=True)
    replay_scenario = with_time_limit(scenario_path, outcome.time_s, folder)
    return replay_scenario, recorded_commands(outcome.log_path)


def _fastest(replays: list):
    """The fastest replay, None if any failed (a failed replay is no floor)."""
    if not replays or any(replay is None for replay in replays):
        return None
    return min(replays, key=lambda replay: replay.loop_wall_s)


def _replay_cells(replay) -> list[str]:
    if replay is None:
        return ["replay failed", ""]
    return [f"{replay.loop_wall_s:.2f}", f"{replay.sumo_step_wall_s:.2f}"]


if __name__ == "__main__":
    main()
