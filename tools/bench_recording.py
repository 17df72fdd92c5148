"""Benchmark: episode log size, recorder cost per step, and loading many logs.

    python tools/bench_recording.py [--logs 400] [--duration-s 60] [--map grid] [--repeat 3]

A "typical" episode at 10 steps/s: the agent's pose (+ /tf) and step message every step,
~10 vehicles every step, a plan (150-point path) every 10 s, two relaxation decisions
with five candidates (each followed by a task change and the relaxed regions), a few log
lines, the shipped net's semantic map once, and the result. The logs for the loading
figure are generated in a temporary folder and deleted afterwards.
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from rcr_sumo.analysis.load import load_logs
from rcr_sumo.analysis.tables import table1
from rcr_sumo.maps.nets import resolve_net
from rcr_sumo.maps.rasterise import cached_semantic_map
from rcr_sumo.maps.semantic_map import SemanticMap
from rcr_sumo.recording.mcap_log import EpisodeRecorder
from rcr_sumo.recording.records import Outcome, StepRecord

REPO = Path(__file__).resolve().parents[1]
STEP_S = 0.1
N_VEHICLES = 10
METHODS = ("random", "full", "zero", "reactive")


def _decision(rng: np.random.Generator, t_s: float) -> dict:
    scores = rng.random((5, 2))
    candidates = [
        {
            "region": f"road_{i}",
            "label": "road" if i % 2 else "crosswalk",
            "centre_xy_m": rng.random(2) * 300,
            "s_d": s_d,
            "s_c": s_c,
            "s_s": 3.887 * s_d + s_c,
            "chosen": i == 0,
        }
        for i, (s_d, s_c) in enumerate(scores)
    ]
    return {
        "method": "reactive",
        "chosen_region": "road_0",
        "d_robot_m": 400.0 + t_s,
        "d_min_m": 120.0,
        "candidates": candidates,
    }


def write_episode(
    path: Path,
    semantic_map: SemanticMap | None,
    duration_s: float,
    seed: int,
    method: str = "reactive",
) -> list[float]:
    """One typical episode; returns the time [s] of each step's recorder calls."""
    rng = np.random.default_rng(seed)
    episode = {"episode_id": f"ep{seed:04d}", "map": "bench", "method": method, "seed": seed}
    scenario = {
        "scenario": {"format": 1, "name": "bench", "net": "grid"},
        "traffic": {"kind": "random", "period_s": 2.0},
    }
    step_costs = []
    x_m, y_m, yaw = 10.0, 10.0, 0.0
    vehicles = rng.random((N_VEHICLES, 3)) * [300, 300, math.tau]
    with EpisodeRecorder(path, scenario, episode) as rec:
        if semantic_map is not None:
            rec.semantic_map(0.0, semantic_map)
        rec.task(0.0, "F goal & G(!road & !crosswalk & !grass)", "start")
        rec.log(0.0, "info", "episode starts")
        n_steps = round(duration_s / STEP_S)
        for i in range(n_steps):
            t_s = i * STEP_S
            if i % 100 == 0:
                path_xy = np.cumsum(rng.normal(0, 1, (150, 2)), axis=0) + [x_m, y_m]
                rec.plan(t_s, [f"sidewalk_{k}" for k in range(8)], 180.0, path_xy, "replan")
            if i in (n_steps // 3, 2 * n_steps // 3):
                rec.relaxation(t_s, _decision(rng, t_s))
                rec.task(t_s, "F goal & G(!(road & !road_0) & !crosswalk & !grass)", "relaxed")
                cells = rng.random((400, 2)).round(1) * 20
                rec.relaxed_regions(
                    t_s,
                    [
                        {
                            "region": "road_0",
                            "label": "road",
                            "cells_xy_m": cells,
                            "cell_size_m": 0.5,
                        }
                    ],
                )
            yaw += rng.normal(0, 0.05)
            x_m += 0.12 * math.cos(yaw)
            y_m += 0.12 * math.sin(yaw)
            vehicles[:, :2] += rng.normal(0, 0.8, (N_VEHICLES, 2))
            moving = [
                {
                    "id": f"veh{k}",
                    "x_m": vx,
                    "y_m": vy,
                    "yaw_rad": vyaw,
                    "length_m": 4.5,
                    "width_m": 1.8,
                }
                for k, (vx, vy, vyaw) in enumerate(vehicles.tolist())
            ]
            start = time.perf_counter()
            rec.pose(t_s, x_m, y_m, yaw)
            label = "sidewalk" if i % 50 else "road"
            nearest_m = float(rng.uniform(2, 40))
            rec.step(StepRecord(i, t_s, x_m, y_m, yaw, 1.2, 1.2, 0.05, label, nearest_m))
            rec.vehicles(t_s, moving)
            step_costs.append(time.perf_counter() - start)
        rec.result(
            duration_s,
            {
                "outcome": Outcome.GOAL_REACHED if seed % 10 else Outcome.TIME_LIMIT,
                "success": bool(seed % 10),
                "reason": "goal",
                "time_s": duration_s,
                "path_length_m": 70.0,
                "distance_m": {
                    "road": 5.0 + seed % 7,
                    "crosswalk": 3.0,
                    "grass": 1.0,
                    "sidewalk": 61.0,
                },
                "relaxations": 2,
                "collisions": int(seed % 25 == 0),
                "near_misses": seed % 3,
                "min_vehicle_distance_m": 2.0 + seed % 5,
                "constrained_classes": ["road", "crosswalk", "grass"],
            },
        )
    return step_costs


def _map(name: str) -> SemanticMap:
    return cached_semantic_map(resolve_net(REPO / "nets" / name), 0.5)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--logs", type=int, default=400)
    parser.add_argument("--duration-s", type=float, default=60.0)
    parser.add_argument("--map", default="grid", help="shipped net whose map is logged once")
    parser.add_argument("--repeat", type=int, default=3, help="load_logs runs (best is shown)")
    args = parser.parse_args()
    semantic_map = _map(args.map)
    minutes = args.duration_s / 60.0
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        costs = write_episode(folder / "nomap", None, args.duration_s, 1)
        size_nomap = (folder / "nomap.mcap").stat().st_size
        start = time.perf_counter()
        write_episode(folder / "map", semantic_map, args.duration_s, 2)
        whole_s = time.perf_counter() - start
        size_map = (folder / "map.mcap").stat().st_size
        per_step_us = [c * 1e6 for c in costs]
        print(f"map {args.map}: {semantic_map.shape[0]} x {semantic_map.shape[1]} cells")
        print(
            f"log size per simulated minute: {size_nomap / minutes / 1024:.0f} KiB without "
            f"the map, {size_map / minutes / 1024:.0f} KiB with it"
        )
        print(
            f"recorder per step (pose + tf + step + {N_VEHICLES} vehicles): median "
            f"{statistics.median(per_step_us):.0f} us, mean {statistics.mean(per_step_us):.0f}"
            f" us, p99 {np.percentile(per_step_us, 99):.0f} us"
        )
        print(f"writing one whole episode with its map: {whole_s:.2f} s")

        logs = folder / "logs"
        start = time.perf_counter()
        for seed in range(args.logs):
            write_episode(
                logs / METHODS[seed % 4] / f"ep{seed:04d}",
                semantic_map,
                args.duration_s,
                seed,
                METHODS[seed % 4],
            )
        generate_s = time.perf_counter() - start
        total_mb = sum(p.stat().st_size for p in logs.rglob("*.mcap")) / 1e6
        load_times_s = []
        for _ in range(args.repeat):
            start = time.perf_counter()
            loaded = load_logs(logs)
            load_times_s.append(time.perf_counter() - start)
        load_s = min(load_times_s)
        start = time.perf_counter()
        table1(loaded.episodes)
        table_s = time.perf_counter() - start
        print(
            f"{args.logs} logs of {args.duration_s:.0f} s ({total_mb:.0f} MB) generated in "
            f"{generate_s:.0f} s"
        )
        print(
            f"load_logs: best {load_s:.2f} s of {args.repeat} (median "
            f"{statistics.median(load_times_s):.2f} s; "
            f"{load_s / args.logs * 1e3:.1f} ms per log; "
            f"{len(loaded.steps)} step rows, {len(loaded.relaxations)} relaxations, "
            f"{len(loaded.problems)} problems); table1: {table_s * 1e3:.0f} ms"
        )


if __name__ == "__main__":
    main()
