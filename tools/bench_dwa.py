"""Benchmark: the DWA step on the calls of real episodes, against another checkout's DWA.

    python tools/bench_dwa.py --reference /path/to/other/checkout
                              [--scenario scenarios/downtown.toml] [--episode 1]
                              [--method reactive] [--duration 150] [--repeats 5]

Runs one episode (in this process, no log kept) and keeps every DWA call's inputs and
command. Then replays each call with this tree's ``dwa_control`` and with the reference
checkout's ``rcr_sumo/planning/dwa.py`` (loaded beside it, on this tree's other modules),
interleaved, each call ``--repeats`` times keeping its fastest (noise on a shared machine
only adds time). Prints p50 / p95 / mean per call for both, and how many of this tree's
commands differ from the reference's on the same inputs (0 for an exact speed-up; exit 1
if any).
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench_episode import with_time_limit  # noqa: E402

import rcr_sumo.navigation.local_control as local_control  # noqa: E402
from rcr_sumo.evaluation.episode import EpisodeRequest, run_episode  # noqa: E402
from rcr_sumo.planning.dwa import dwa_control  # noqa: E402


def record_calls(scenario: str, episode: int, method: str | None, duration_s: float) -> list:
    calls = []
    original = local_control.dwa_control

    def recording(state, path_xy, corridor, circles, config):
        command = original(state, path_xy, corridor, circles, config)
        calls.append((state, path_xy, corridor, list(circles), config))
        return command

    local_control.dwa_control = recording
    try:
        with tempfile.TemporaryDirectory() as tmp:
            limited = with_time_limit(scenario, duration_s, Path(tmp))
            run_episode(
                EpisodeRequest(limited, episode, tmp, method=method, record=False, picture=False)
            )
    finally:
        local_control.dwa_control = original
    return calls


def reference_dwa(checkout: Path):
    spec = importlib.util.spec_from_file_location(
        "reference_dwa", checkout / "rcr_sumo" / "planning" / "dwa.py"
    )
    module = importlib.util.module_from_spec(spec)
    sys.modules["reference_dwa"] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def fastest_s(repeats: int, function, *args):
    best, result = float("inf"), None
    for _ in range(repeats):
        start = time.perf_counter()
        result = function(*args)
        best = min(best, time.perf_counter() - start)
    return result, best


def same_command(a, b) -> bool:
    return (
        a.speed_mps == b.speed_mps
        and a.yaw_rate_radps == b.yaw_rate_radps
        and a.admissible_samples == b.admissible_samples
        and np.array_equal(a.trajectory_xy_m, b.trajectory_xy_m)
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", required=True, type=Path, help="another checkout")
    parser.add_argument("--scenario", default="scenarios/downtown.toml")
    parser.add_argument("--episode", type=int, default=1)
    parser.add_argument("--method", default=None)
    parser.add_argument("--duration", type=float, default=150.0)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    calls = record_calls(args.scenario, args.episode, args.method, args.duration)
    ref = reference_dwa(args.reference)
    this_s, reference_s, differing = [], [], 0
    for state, path_xy, corridor, circles, config in calls:
        command, seconds = fastest_s(
            args.repeats, dwa_control, state, path_xy, corridor, circles, config
        )
        ref_state = ref.RobotState(**vars(state))
        ref_circles = [ref.Circle(**vars(c)) for c in circles]
        ref_config = ref.DwaConfig(**vars(config))
        ref_command, ref_seconds = fastest_s(
            args.repeats, ref.dwa_control, ref_state, path_xy, corridor, ref_circles, ref_config
        )
        this_s.append(seconds)
        reference_s.append(ref_seconds)
        differing += not same_command(command, ref_command)
    print(
        f"{len(calls)} DWA calls of {args.scenario} episode {args.episode}, "
        f"{args.duration:g} s; fastest of {args.repeats} per call"
    )
    print("| DWA | p50 [ms] | p95 [ms] | mean [ms] |")
    print("|---|---:|---:|---:|")
    for name, times in ((f"reference {args.reference}", reference_s), ("this tree", this_s)):
        ms = np.asarray(times) * 1e3
        print(
            f"| {name} | {np.percentile(ms, 50):.3f} | {np.percentile(ms, 95):.3f} | "
            f"{ms.mean():.3f} |"
        )
    print(f"commands differing from the reference's: {differing}")
    return 1 if differing else 0


if __name__ == "__main__":
    raise SystemExit(main())
