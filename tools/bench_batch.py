"""Benchmark batches: episodes per minute with 1 and N workers, log size, analysis time.

    python tools/bench_batch.py --episodes 8 --workers 1 2 --analysis-logs 400

(a) The same ``--episodes`` episodes (method ``--method``, episode numbers 0..N-1) of a
grid scenario with sampled endpoints run once per ``--workers`` value, each episode in its
own process (``run_local``, as ``rcr-sumo eval``). One warm-up episode first builds the
traffic and SUMO caches, so no run pays for them; the logs are deleted between runs.
(b) The log size per simulated minute, from the logs of those real episodes.
(c) The analysis (``rcr-sumo analyze``: load + Table 1, then with CSVs and plots) of
``--analysis-logs`` synthetic 60 s logs from tools/bench_recording.py (writing hundreds of
real ones would take an hour here).
"""

from __future__ import annotations

import argparse
import io
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tools"))

from bench_recording import write_episode  # noqa: E402

from rcr_sumo.commands.analyze import analyze  # noqa: E402
from rcr_sumo.evaluation.batch import batch_jobs, run_local  # noqa: E402
from rcr_sumo.recording.reader import read_episode_log  # noqa: E402
from rcr_sumo.scenario import load_scenario  # noqa: E402

SCENARIO = """
[scenario]
name = "bench-grid"
net = "{net}"
seed = 1
time_limit_s = {limit}
output = "out"

[traffic]
kind = "random"
period_s = 2.0
end_s = 900

[agent.sample]
seed = 11
min_distance_m = 40
max_distance_m = 120

[sensor]
range_m = 40
"""
METHODS = ("random", "full", "zero", "reactive")


def run_batches(folder: Path, args) -> list[Path]:
    scenario_path = folder / "bench-grid.toml"
    scenario_path.write_text(SCENARIO.format(net=REPO / "nets" / "grid", limit=args.limit_s))
    scenario = load_scenario(scenario_path)
    out = folder / "logs"
    warm = batch_jobs(scenario, (args.method,), 1, out, first_episode=args.episodes)
    run_local(warm, 1)  # traffic routes, home net, street geometry: cached from here on
    for log in out.glob("*.mcap"):
        log.unlink()
    jobs = batch_jobs(scenario, (args.method,), args.episodes, out)
    kept: list[Path] = []
    base_rate = None
    print(
        "| workers | episodes | wall [s] | episodes / min | speed-up | successes "
        "| mean episode wall in its worker [s] | CPU per episode [s] | simulated [s] "
        "| load before |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for workers in args.workers:
        for log in out.glob("*.mcap"):
            log.unlink()
        load = os.getloadavg()[0]  # others' work on the machine skews the speed-up
        cpu_before_s = _children_cpu_s()
        started = time.perf_counter()
        outcomes = run_local(jobs, workers, timeout_s=args.timeout_s)
        wall_s = time.perf_counter() - started
        cpu_s = (_children_cpu_s() - cpu_before_s) / len(jobs)
        rate = len(jobs) / wall_s * 60.0
        base_rate = base_rate or rate
        successes = sum(o.success for o in outcomes)
        inside_s = sum(o.wall_s for o in outcomes) / len(outcomes)
        simulated_s = sum(o.time_s for o in outcomes)
        print(
            f"| {workers} | {len(jobs)} | {wall_s:.1f} | {rate:.1f} | {rate / base_rate:.2f} "
            f"| {successes} | {inside_s:.1f} | {cpu_s:.1f} | {simulated_s:.0f} | {load:.2f} |",
            flush=True,
        )
        crashed = [f"{o.episode_id}: {o.reason}" for o in outcomes if o.crashed]
        if crashed:
            print(f"  crashed: {crashed}")
        kept = sorted(out.glob("*.mcap"))
    return kept


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)  # the reaped episode workers
    return usage.ru_utime + usage.ru_stime


def log_sizes(logs: list[Path]) -> None:
    total_bytes = sum(p.stat().st_size for p in logs)
    simulated_s = sum(read_episode_log(p).result["time_s"] for p in logs)
    per_minute = total_bytes / (simulated_s / 60.0)
    print(
        f"\nlog size: {len(logs)} real logs, {total_bytes / 1024:.0f} KiB for "
        f"{simulated_s:.0f} simulated s: {per_minute / 1024:.0f} KiB per simulated minute"
    )


def analysis_time(folder: Path, n_logs: int) -> None:
    logs = folder / "synthetic"
    started = time.perf_counter()
    for seed in range(n_logs):
        method = METHODS[seed % len(METHODS)]
        write_episode(logs / method / f"ep{seed:04d}", None, 60.0, seed, method)
    made_s = time.perf_counter() - started
    size_mb = sum(p.stat().st_size for p in logs.rglob("*.mcap")) / 1e6
    print(f"\n{n_logs} synthetic 60 s logs ({size_mb:.0f} MB) written in {made_s:.0f} s")
    for what, options in (
        ("load + Table 1", {}),
        ("+ CSVs", {"csv_dir": folder / "csv"}),
        ("+ CSVs + plots", {"csv_dir": folder / "csv", "plots_dir": folder / "plots"}),
    ):
        started = time.perf_counter()
        analyze([logs], out=io.StringIO(), err=io.StringIO(), **options)
        print(f"analyze {n_logs} logs, {what}: {time.perf_counter() - started:.1f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--method", default="reactive")
    parser.add_argument("--limit-s", type=float, default=150.0, help="episode time limit")
    parser.add_argument("--timeout-s", type=float, default=900.0)
    parser.add_argument("--analysis-logs", type=int, default=400, help="0: skip (c)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        logs = run_batches(folder, args)
        log_sizes(logs)
        if args.analysis_logs:
            analysis_time(folder, args.analysis_logs)


if __name__ == "__main__":
    main()
