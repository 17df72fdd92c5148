"""Benchmark the planning stack on a rasterised town (not a timed test).

    python tools/bench_planning.py --net downtown --resolution 0.5 --pairs 40 --seed 0

Measures, on one map in one run:

- one-off costs: instance splitting and full region growing of the whole map;
- a *task replan* (the task changed, e.g. a relaxation; regions unchanged): transition
  system update (goal), product search, grid path (corridor + scipy Dijkstra + smoothing);
- a *sensing replan* (the agent saw a new 40 m x 40 m patch): incremental region growing of
  the touched tiles, then the same three steps;
- next to them, one plain scipy Dijkstra over the whole walkable grid (8-connected, every
  non-building, non-void cell), from the same starts: the reference;
- one DWA step (9 x 22 samples, 20-step rollouts, six moving obstacles, the corridor).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from rcr_sumo.ltl import parse, to_buchi  # noqa: E402
from rcr_sumo.maps.nets import resolve_net  # noqa: E402
from rcr_sumo.maps.rasterise import rasterise_net  # noqa: E402
from rcr_sumo.maps.semantic_map import Label  # noqa: E402
from rcr_sumo.planning.dwa import Circle, DwaConfig, RobotState, dwa_control  # noqa: E402
from rcr_sumo.planning.global_path import plan_global_path  # noqa: E402
from rcr_sumo.planning.task_plan import plan_task  # noqa: E402
from rcr_sumo.regions.growing import RegionGrower, split_instances  # noqa: E402
from rcr_sumo.regions.transition_system import build_transition_system  # noqa: E402

TASKS = {
    "sidewalk only": "F goal & G(!road & !crosswalk & !grass)",
    "crosswalks allowed": "F goal & G(!road & !grass)",
}


def parse_args(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--net", default="downtown")
    parser.add_argument("--resolution", type=float, default=0.5, help="cell size [m]")
    parser.add_argument("--pairs", type=int, default=40, help="start/goal pairs per task")
    parser.add_argument("--dwa-steps", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--min-distance", type=float, default=150.0, help="start-goal [m]")
    return parser.parse_args(argv)


def percentiles_ms(samples_s) -> tuple[float, float]:
    values = np.asarray(samples_s) * 1e3
    return float(np.percentile(values, 50)), float(np.percentile(values, 95))


def sidewalk_pairs(smap, rng, count, min_distance_m):
    rows, cols = np.nonzero(smap.labels == Label.SIDEWALK)
    xs, ys = smap.cell_centre(rows, cols)
    pairs = []
    while len(pairs) < count:
        i, j = rng.integers(len(xs), size=2)
        if math.hypot(xs[i] - xs[j], ys[i] - ys[j]) >= min_distance_m:
            pairs.append(((float(xs[i]), float(ys[i])), (float(xs[j]), float(ys[j]))))
    return pairs


def full_grid_graph(smap):
    """The 8-connected graph of every walkable cell (the plain reference)."""
    labels = smap.labels
    walkable = (labels != Label.BUILDING) & (labels != Label.UNKNOWN)
    rows, cols = labels.shape
    node = np.full(labels.size, -1, np.int64)
    cells = np.flatnonzero(walkable.ravel())
    node[cells] = np.arange(cells.size)
    grid = node.reshape(rows, cols)
    sources, targets, weights = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = grid[: rows - dr, max(0, -dc) : cols - max(0, dc)]
        b = grid[dr:, max(0, dc) : cols - max(0, -dc)] if dc >= 0 else grid[dr:, : cols + dc]
        a, b = a.ravel(), b.ravel()
        both = (a >= 0) & (b >= 0)
        sources.append(a[both])
        targets.append(b[both])
        weights.append(np.full(int(both.sum()), smap.resolution_m * math.hypot(dr, dc)))
    n = cells.size
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(sources), np.concatenate(targets))), shape=(n, n)
    ).tocsr()
    return graph, grid


def one_replan(region_map, buchi, start, goal):
    ts = build_transition_system(region_map, goal_xy_m=goal)
    plan = plan_task(ts, buchi, ts.region_at(*start, 2.0))
    path = None
    if plan.found:
        path = plan_global_path(ts, plan.waypoints, plan.all_regions, start, goal)
    return plan, path


def bench_dwa(smap, region_map, pairs, buchi, rng, steps):
    config = DwaConfig()
    for start, goal in pairs:
        plan, path = one_replan(region_map, buchi, start, goal)
        if path is not None and path.found and len(path.raw_xy_m) > 40:
            break
    else:
        raise SystemExit("no plan found for the DWA benchmark")
    times = []
    raw = path.raw_xy_m
    for k in range(steps):
        x, y = raw[(k * 7) % len(raw)]
        state = RobotState(x, y, float(rng.uniform(-np.pi, np.pi)), float(rng.uniform(0, 1.4)), 0.0)
        obstacles = [
            Circle(
                x + rng.uniform(-8, 8),
                y + rng.uniform(-8, 8),
                rng.uniform(-2, 2),
                rng.uniform(-2, 2),
                0.4,
            )
            for _ in range(5)
        ] + [Circle(x + 6.0, y, -5.0, 0.0, 1.2)]
        t0 = time.perf_counter()
        dwa_control(state, path.smoothed_xy_m, path.corridor, obstacles, config)
        times.append(time.perf_counter() - t0)
    return times


def main(argv=None) -> int:
    args = parse_args(argv)
    rng = np.random.default_rng(args.seed)
    t0 = time.perf_counter()
    truth = rasterise_net(resolve_net(args.net), resolution_m=args.resolution)
    t_raster = time.perf_counter() - t0
    t0 = time.perf_counter()
    instances = split_instances(truth)
    t_instances = time.perf_counter() - t0
    grower = RegionGrower()
    t0 = time.perf_counter()
    region_map = grower.grow(instances)
    t_grow = time.perf_counter() - t0
    rows, cols = truth.shape
    print(
        f"# {args.net} at {args.resolution} m: {rows} x {cols} = {rows * cols / 1e6:.1f} M cells, "
        f"{len(region_map.regions)} regions, {len(region_map.adjacency.first)} adjacencies"
    )
    print(
        f"rasterise {t_raster:.2f} s, split instances {t_instances:.2f} s, "
        f"grow all regions {t_grow:.2f} s"
    )

    pairs = sidewalk_pairs(truth, rng, args.pairs, args.min_distance)
    graph, grid = full_grid_graph(truth)
    reference = []
    for start, _ in pairs:
        r, c = truth.cell_of(*start)
        t0 = time.perf_counter()
        dijkstra(graph, directed=False, indices=int(grid[r, c]))
        reference.append(time.perf_counter() - t0)
    ref50, ref95 = percentiles_ms(reference)
    print("\n| what | p50 [ms] | p95 [ms] | notes |\n|---|---|---|---|")
    print(
        f"| plain full-grid scipy Dijkstra (reference) | {ref50:.1f} | {ref95:.1f} | "
        f"{graph.shape[0] / 1e6:.2f} M walkable cells, one source |"
    )

    for name, task in TASKS.items():
        buchi = to_buchi(parse(task))
        times, found, lengths = [], 0, []
        for start, goal in pairs:
            t0 = time.perf_counter()
            plan, path = one_replan(region_map, buchi, start, goal)
            times.append(time.perf_counter() - t0)
            if path is not None and path.found:
                found += 1
                lengths.append(path.length_m)
        p50, p95 = percentiles_ms(times)
        median_length = f", median path {np.median(lengths):.0f} m" if lengths else ""
        print(
            f"| task replan, {name} | {p50:.1f} | {p95:.1f} | "
            f"{found}/{len(pairs)} plans{median_length} |"
        )

    # Sensing replans: the agent has seen all but some patches; each replan reveals one.
    buchi = to_buchi(parse(TASKS["crosswalks allowed"]))
    known = np.ones(truth.shape, bool)
    patch = int(round(40.0 / args.resolution))
    patches = [
        (int(rng.integers(0, rows - patch)), int(rng.integers(0, cols - patch))) for _ in pairs
    ]
    for r0, c0 in patches:
        known[r0 : r0 + patch, c0 : c0 + patch] = False

    def agent_map():
        labels = np.where(known, instances.labels, Label.UNKNOWN)
        segments = np.where(known, instances.segments, -1)
        return instances.with_labels(labels, segments)

    sensing_grower = RegionGrower()
    sensing_grower.grow(agent_map(), known)
    grow_times, replan_times = [], []
    for (start, goal), (r0, c0) in zip(pairs, patches, strict=True):
        known[r0 : r0 + patch, c0 : c0 + patch] = True
        smap = agent_map()  # the sensor's copy; not part of the replan
        window = (slice(r0, r0 + patch), slice(c0, c0 + patch))
        t0 = time.perf_counter()
        updated = sensing_grower.grow(smap, known, window)
        t1 = time.perf_counter()
        one_replan(updated, buchi, start, goal)
        t2 = time.perf_counter()
        grow_times.append(t1 - t0)
        replan_times.append(t2 - t0)
    g50, g95 = percentiles_ms(grow_times)
    s50, s95 = percentiles_ms(replan_times)
    print(
        f"| incremental region growing (40 m x 40 m seen) | {g50:.1f} | {g95:.1f} | "
        "touched tiles only |"
    )
    print(
        f"| sensing replan (regrow + TS + search + path) | {s50:.1f} | {s95:.1f} | "
        "crosswalks allowed |"
    )

    dwa = bench_dwa(truth, region_map, pairs, buchi, rng, args.dwa_steps)
    d50, d95 = percentiles_ms(dwa)
    print(f"| DWA step | {d50:.2f} | {d95:.2f} | 9 x 22 samples, 20 steps, 6 obstacles |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
