"""Two relaxation methods on one start/goal pair, side by side: the walk and its pace.

    .venv/bin/python docs/examples/two_methods.py [OUTPUT_DIR [TIME_LIMIT_S]]

The scenario is built in code (the grid town shipped in nets/grid, a goal across a street
that the sidewalks-only task cannot reach without relaxing a crosswalk). ``zero`` never
relaxes: it walks round the blocks for a way that keeps off every crosswalk until it has
seen there is none (no plan); ``reactive`` relaxes crosswalks as the paper's method does
and crosses. Each episode runs in its own worker process (as ``rcr-sumo
run`` does); the picture goes to OUTPUT_DIR/two_methods.png (default: out/two-methods).
TIME_LIMIT_S (default 200, enough for ``reactive`` to arrive) is ``scenario.time_limit_s``,
given to each run as a setting.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed: the figure goes to a file
import matplotlib.pyplot as plt  # noqa: E402 - after choosing the backend

import rcr_sumo  # noqa: E402
from rcr_sumo.maps.render import draw_semantic_map  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
METHODS = ("zero", "reactive")

SCENARIO = {
    "scenario": {"net": str(REPO / "nets" / "grid"), "seed": 1},
    "traffic": {"kind": "random", "period_s": 4.0, "end_s": 600},
    "agent": {"start_xy_m": [40.0, 95.8], "goal_xy_m": [125.0, 104.2]},
    "sensor": {"range_m": 40},
    "task": {"formula": "F goal & G(!road & !crosswalk & !grass)"},
}


def main(output_dir: Path, time_limit_s: float = 200.0) -> Path:
    scenario = rcr_sumo.make_scenario(SCENARIO, name="two-methods")
    limit = {"scenario.time_limit_s": time_limit_s}
    results = {
        m: rcr_sumo.run(scenario, method=m, settings=limit, output=output_dir) for m in METHODS
    }
    figure, (walk, pace) = plt.subplots(1, 2, figsize=(12, 5))
    draw_semantic_map(walk, scenario.semantic_map(), legend=False)  # the town under the walks
    for method, result in results.items():
        steps = result.trajectory
        label = f"{method}: {result.outcome.outcome}, {len(result.decisions)} relaxation(s)"
        walk.plot(steps["x_m"], steps["y_m"], linewidth=2.5, label=label)
        pace.plot(steps["t_s"], steps["to_goal_m"], label=method)
        print(f"{method:>9}: {result.outcome.reason}; log {result.log_path}")
    start, goal = SCENARIO["agent"]["start_xy_m"], SCENARIO["agent"]["goal_xy_m"]
    walk.plot(*start, "ko")
    walk.plot(*goal, "k*", markersize=12)
    walk.set(title="the walk")
    walk.legend(fontsize=8, loc="upper left")
    pace.set(xlabel="simulated time [s]", ylabel="distance to goal [m]", title="the pace")
    pace.legend(fontsize=8)
    picture = output_dir / "two_methods.png"
    figure.savefig(picture, dpi=100, bbox_inches="tight")
    plt.close(figure)
    return picture


if __name__ == "__main__":  # the guard matters: each episode's worker process imports this file
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/two-methods")
    target.mkdir(parents=True, exist_ok=True)
    print(f"picture: {main(target, *map(float, sys.argv[2:3]))}")
