"""Benchmark: rasterising the shipped nets, against a plain shapely rasteriser in the same run.

    python tools/bench_maps.py [--nets downtown village] [--resolutions 0.5 0.25] [--repeat 3]

The reference paints the same elements in the same order, but finds each element's cells
with ``shapely.contains_xy`` on its bounding box's cell centres (vectorised, C-backed).
"""

from __future__ import annotations

import argparse
import time
from functools import partial

import numpy as np
import shapely

from rcr_sumo.maps.nets import resolve_net
from rcr_sumo.maps.rasterise import PAINT_ORDER, Grid, load_elements, rasterise_elements


def reference_rasterise(elements, resolution_m: float, bounds_m) -> np.ndarray:
    grid = Grid.covering(bounds_m, resolution_m)
    labels = np.zeros((grid.rows, grid.cols), dtype=np.uint8)
    rank = {label: i for i, label in enumerate(PAINT_ORDER)}
    for element in sorted(elements, key=lambda e: rank[e.label]):
        xmin, ymin, xmax, ymax = element.geometry.bounds
        c0 = max(int((xmin - grid.origin_x_m) / resolution_m), 0)
        c1 = min(int((xmax - grid.origin_x_m) / resolution_m) + 1, grid.cols)
        r0 = max(int((ymin - grid.origin_y_m) / resolution_m), 0)
        r1 = min(int((ymax - grid.origin_y_m) / resolution_m) + 1, grid.rows)
        if r1 <= r0 or c1 <= c0:
            continue
        cols, rows = np.meshgrid(np.arange(c0, c1), np.arange(r0, r1))
        x = grid.origin_x_m + (cols + 0.5) * resolution_m
        y = grid.origin_y_m + (rows + 0.5) * resolution_m
        inside = shapely.contains_xy(element.geometry, x, y)
        labels[r0:r1, c0:c1][inside] = element.label
    return labels


def best_of(repeat: int, action) -> tuple[float, object]:
    times, result = [], None
    for _ in range(repeat):
        started = time.perf_counter()
        result = action()
        times.append(time.perf_counter() - started)
    return min(times), result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nets", nargs="+", default=["grid", "village", "downtown", "town10hd"])
    parser.add_argument("--resolutions", nargs="+", type=float, default=[0.5, 0.25])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    print(
        "| net | resolution | cells | read net + polygons [s] | rasterise [s] "
        "| shapely reference [s] | ratio | same labels |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name in args.nets:
        net_files = resolve_net(f"nets/{name}")
        read_s, elements = best_of(args.repeat, partial(load_elements, net_files))
        for resolution_m in args.resolutions:
            ours_s, semantic = best_of(
                args.repeat, partial(rasterise_elements, elements, resolution_m)
            )
            ref_s, reference = best_of(
                args.repeat,
                partial(reference_rasterise, elements, resolution_m, semantic.bounds_m),
            )
            same = np.mean(reference == semantic.labels)
            rows, cols = semantic.shape
            print(
                f"| {name} | {resolution_m:g} m | {rows * cols / 1e6:.1f} M | {read_s:.2f} "
                f"| {ours_s:.3f} | {ref_s:.3f} | {ref_s / ours_s:.1f}x | {same:.5f} |"
            )


if __name__ == "__main__":
    main()
