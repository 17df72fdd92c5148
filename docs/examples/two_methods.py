"""Two relaxation methods on one start/goal pair, side by side: the walk and its pace.

    .venv/bin/python docs/examples/two_methods.py [OUTPUT_DIR]

The scenario is built in code (the grid town shipped in nets/grid, a goal across a street
that the sidewalks-only task cannot reach without relaxing a crosswalk). ``zero`` never
relaxes, so it has no plan and stops at once; ``reactive`` relaxes crosswalks as the paper's
method does and walks there. Each episode runs in its own worker process (as ``rcr-sumo
run`` does); the picture goes to OUTPUT_DIR/two_methods.png (default: out/two-methods).
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed: the figure goes to a file
import matplotlib.pyplot as plt  # noqa: E402 - after choosing the backend

import rcr_sumo  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
METHODS = ("zero", "reactive")

SCENARIO = {
    "scenario": {"net": str(REPO / "nets" / "grid"), "seed": 1, "time_limit_s": 40},
    "traffic": {"kind": "random", "period_s": 4.0, "end_s": 600},
    "agent": {"start_xy_m": [40.0, 95.8], "goal_xy_m": [125.0, 104.2]},
    "sensor": {"range_m": 40},
    "task": {"formula": "F goal & G(!road & !crosswalk & !grass)"},
}


def main(output_dir: Path) -> Path:
    scenario = rcr_sumo.make_scenario(SCENARIO, name="two-methods")
    results = {m: rcr_sumo.run(scenario, method=m, output=output_dir) for m in METHODS}
    figure, (walk, pace) = plt.subplots(1, 2, figsize=(11, 4.5))
    for method, result in results.items():
        steps = result.trajectory
        label = f"{method}: {result.outcome.reason}, {len(result.decisions)} relaxation(s)"
        walk.plot(steps["x_m"], steps["y_m"], label=label)
        pace.plot(steps["t_s"], steps["to_goal_m"], label=method)
        print(f"{method:>9}: {result.outcome.reason}; log {result.log_path}")
    start, goal = SCENARIO["agent"]["start_xy_m"], SCENARIO["agent"]["goal_xy_m"]
    walk.plot(*start, "ko")
    walk.plot(*goal, "k*", markersize=12)
    walk.set(xlabel="x [m]", ylabel="y [m]", title="the walk", aspect="equal")
    walk.legend(fontsize=8)
    pace.set(xlabel="simulated time [s]", ylabel="distance to goal [m]", title="the pace")
    pace.legend(fontsize=8)
    picture = output_dir / "two_methods.png"
    figure.savefig(picture, dpi=100, bbox_inches="tight")
    plt.close(figure)
    return picture


if __name__ == "__main__":  # the guard matters: each episode's worker process imports this file
    target = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/two-methods")
    target.mkdir(parents=True, exist_ok=True)
    print(f"picture: {main(target)}")
