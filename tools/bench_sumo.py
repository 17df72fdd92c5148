"""What the SUMO bridge costs: an episode with the agent next to the same traffic alone.

    python tools/bench_sumo.py                      # downtown, 300 s, period 1.0 s
    python tools/bench_sumo.py --net grid --duration 120 --period 2

Each run is a worker process (libsumo holds one simulation per process), alternating
"traffic alone" (libsumo stepping the same traffic on the same derived net, no agent) and
"bridge" (the agent walks a straight line through the town centre at 1.2 m/s, moved every
step; each step it also reads the vehicles within 50 m, the signal ahead and runs the
footprint safety check, as the navigator will). Wall times are of the stepping loops only;
start-up (libsumo.start, warm-up) is reported apart. Peak memory is the worker's ru_maxrss.
Not a test: numbers go to BENCHMARKS.md.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO_ROOT))

from rcr_sumo.maps.nets import resolve_net  # noqa: E402
from rcr_sumo.maps.semantic_map import SemanticMap  # noqa: E402
from rcr_sumo.sim.interface import Pose  # noqa: E402
from rcr_sumo.sim.sumo.traffic import TrafficConfig, random_traffic  # noqa: E402
from rcr_sumo.sim.worker import run_in_worker  # noqa: E402

WALK_SPEED_MPS = 1.2
WALK_HEADING_RAD = math.radians(30.0)
READ_RANGE_M = 50.0


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--net", default="downtown", help="a net name in nets/ or a folder")
    parser.add_argument("--duration", type=float, default=300.0, help="simulated seconds")
    parser.add_argument("--warmup", type=float, default=120.0, help="traffic before the agent")
    parser.add_argument("--period", type=float, default=1.0, help="randomTrips -p [s]")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--step", type=float, default=0.1, help="SUMO step length [s]")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--work-dir", type=Path, default=None, help="traffic and net cache")
    return parser.parse_args(argv)


def _blank_map() -> SemanticMap:
    import numpy as np

    return SemanticMap(np.zeros((2, 2), np.uint8), 1.0, (0.0, 0.0))


def walk_start(net_path: Path, duration_s: float) -> Pose:
    """Start so that the walk's middle is the net's centre."""
    import sumolib

    (xmin, ymin), (xmax, ymax) = sumolib.net.readNet(str(net_path)).getBBoxXY()
    half_m = WALK_SPEED_MPS * duration_s / 2
    cx, cy = (xmin + xmax) / 2, (ymin + ymax) / 2
    return Pose(cx - half_m * math.cos(WALK_HEADING_RAD), cy - half_m * math.sin(WALK_HEADING_RAD),
                WALK_HEADING_RAD)


def bridge_episode(net: str, routes: str, cache: str, seed: int, step_s: float,
                   warmup_s: float, duration_s: float, start: Pose) -> dict:
    """Worker: the agent walking among the traffic; loop wall time and what it saw."""
    from rcr_sumo.sim.safety import SafetyConfig, check_safety
    from rcr_sumo.sim.sumo.benchmark import TimedSumoWorld
    from rcr_sumo.sim.sumo.config import SumoConfig
    from rcr_sumo.sim.sumo.traffic import TrafficFiles

    config = SumoConfig(step_length_s=step_s, seed=seed, warmup_s=warmup_s)
    traffic = TrafficFiles(route_paths=(Path(routes),))
    safety = SafetyConfig(robot_radius_m=config.agent_radius_m)
    started = time.perf_counter()
    world = TimedSumoWorld(Path(net), traffic, _blank_map(), start, config, cache_dir=cache)
    seen, near_misses, collisions, counts, reads_s = 0, 0, 0, [], 0.0
    with world:
        start_s = time.perf_counter() - started
        steps = int(round(duration_s / step_s))
        world.apply_command(WALK_SPEED_MPS, 0.0)
        started, started_cpu = time.perf_counter(), time.process_time()
        for step in range(steps):
            world.step()
            read_from = time.perf_counter()
            vehicles = world.nearby_obstacles(READ_RANGE_M)
            world.pedestrian_signal_ahead()
            pose = world.agent_pose()
            report = check_safety(pose.x_m, pose.y_m, vehicles, safety)
            reads_s += time.perf_counter() - read_from
            seen += len(vehicles)
            near_misses += report.near_miss
            collisions += report.collision
            if step % 10 == 0:
                counts.append(world.vehicle_count())
        wall_s = time.perf_counter() - started
        cpu_s = time.process_time() - started_cpu
        modes = dict(world.placement.keep_route_counts)
        timings = dict(world.step_timings_s)
        worst_m = world.placement.max_error_m
    return {
        "wall_s": wall_s, "cpu_s": cpu_s, "start_s": start_s, "reads_s": reads_s, "steps": steps,
        "mean_near": seen / steps, "near_miss_steps": near_misses, "collision_steps": collisions,
        "mean_vehicles": statistics.fmean(counts), "max_vehicles": max(counts),
        "keep_route_counts": modes, "timings_s": timings, "max_placement_error_m": worst_m,
    }


def traffic_alone(net: str, routes: str, cache: str, seed: int, step_s: float,
                  warmup_s: float, duration_s: float) -> dict:
    """Worker: the same traffic stepped by SUMO with no agent."""
    from rcr_sumo.sim.sumo.benchmark import run_traffic_only
    from rcr_sumo.sim.sumo.config import SumoConfig
    from rcr_sumo.sim.sumo.traffic import TrafficFiles

    config = SumoConfig(step_length_s=step_s, seed=seed, warmup_s=warmup_s)
    run = run_traffic_only(Path(net), TrafficFiles(route_paths=(Path(routes),)), duration_s,
                           config, cache_dir=cache)
    return {"wall_s": run.wall_s, "cpu_s": run.cpu_s, "start_s": run.start_s, "steps": run.steps,
            "mean_vehicles": run.mean_vehicles, "max_vehicles": run.max_vehicles}


def main(argv=None) -> int:
    args = parse_args(argv)
    files = resolve_net(args.net, REPO_ROOT / "nets")
    work = args.work_dir or Path(tempfile.mkdtemp(prefix="bench-sumo-"))
    end_s = args.warmup + args.duration + 60.0
    generated = time.perf_counter()
    traffic = random_traffic(files.net_path, work, TrafficConfig(seed=args.seed,
                             period_s=args.period, end_s=end_s))
    traffic_s = time.perf_counter() - generated
    routes = str(traffic.route_paths[0])
    start = walk_start(files.net_path, args.duration)
    common = (str(files.net_path), routes, str(work), args.seed, args.step, args.warmup,
              args.duration)
    alone, bridge = [], []
    for _ in range(args.repeats):
        for target, extra, sink in ((traffic_alone, (), alone), (bridge_episode, (start,), bridge)):
            result = run_in_worker(target, *common, *extra, timeout_s=3600)
            if not result.ok:
                print(f"{target.__name__} failed: {result.failure}", file=sys.stderr)
                return 1
            sink.append({**result.value, "peak_rss_mib": result.peak_rss_mib})
    _report(args, files.name, traffic_s, alone, bridge)
    return 0


def _report(args, net_name: str, traffic_s: float, alone: list[dict], bridge: list[dict]) -> None:
    alone_best = min(alone, key=lambda r: r["wall_s"])
    best = min(bridge, key=lambda r: r["wall_s"])
    alone_cpu = min(r["cpu_s"] for r in alone)
    bridge_cpu = min(r["cpu_s"] for r in bridge)
    steps = best["steps"]
    print(f"## SUMO bridge ({net_name}, {args.duration:g} s simulated, step {args.step:g} s)\n")
    print(f"Command: `python tools/bench_sumo.py --net {args.net} --duration {args.duration:g} "
          f"--warmup {args.warmup:g} --period {args.period:g} --seed {args.seed} "
          f"--repeats {args.repeats}`  ")
    print(f"Machine: {platform.machine()}, {platform.python_implementation()} "
          f"{platform.python_version()}, {platform.system()}, {os.cpu_count()} cores; best of "
          f"{args.repeats} (alternating runs, each in its own worker process).\n")
    print("| run | loop wall [s] | loop CPU [s] | steps/s | start-up [s] | vehicles mean / max "
          "| peak RSS [MiB] |")
    print("|---|---|---|---|---|---|---|")
    rows = (("traffic alone (libsumo, no agent)", alone, alone_best),
            ("bridge: agent moved + read every step", bridge, best))
    for name, runs, fastest in rows:
        print(f"| {name} | {fastest['wall_s']:.2f} | {min(r['cpu_s'] for r in runs):.2f} "
              f"| {fastest['steps'] / fastest['wall_s']:.0f} | {fastest['start_s']:.2f} "
              f"| {fastest['mean_vehicles']:.0f} / {fastest['max_vehicles']} "
              f"| {max(r['peak_rss_mib'] for r in runs):.0f} |")
    print()
    print(f"- ratio bridge / traffic alone: wall **{best['wall_s'] / alone_best['wall_s']:.2f}**,"
          f" CPU **{bridge_cpu / alone_cpu:.2f}**; the bridge's share "
          f"{(best['wall_s'] - alone_best['wall_s']) / steps * 1e3:.3f} ms per step (wall), of "
          f"which reading vehicles + signal ahead + safety check "
          f"{best['reads_s'] / steps * 1e3:.3f} ms")
    per_step = {k: f"{v / steps * 1e3:.3f}" for k, v in best["timings_s"].items()}
    print(f"- bridge step split, ms per step: SUMO simulationStep {per_step['sumo_step']} "
          f"(traffic alone: {alone_best['wall_s'] / steps * 1e3:.3f}), placing the person "
          f"(mode + moveToXY) {per_step['place']}, integration + placement check "
          f"{per_step['other']}")
    alone_all = ", ".join(f"{r['wall_s']:.2f}" for r in alone)
    bridge_all = ", ".join(f"{r['wall_s']:.2f}" for r in bridge)
    print(f"- all runs, loop wall [s]: alone {alone_all}; bridge {bridge_all}")
    print(f"- traffic: randomTrips -p {args.period:g} --seed {args.seed} --validate, "
          f"{traffic_s:.1f} s to generate; the agent saw {best['mean_near']:.1f} vehicles "
          f"within {READ_RANGE_M:g} m per step on average; steps by keepRoute "
          f"{best['keep_route_counts']}; largest placement error "
          f"{best['max_placement_error_m'] * 100:.2f} cm; steps with a near miss "
          f"{best['near_miss_steps']}, with a collision {best['collision_steps']}")


if __name__ == "__main__":
    sys.exit(main())
