"""The picture of an episode: the map, the agent's trajectory, relaxed regions, close calls."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rcr_sumo.maps.render import draw_scale_bar, draw_semantic_map
from rcr_sumo.maps.semantic_map import SemanticMap

TRAJECTORY_COLOUR = "#1f5fd1"
RELAXED_COLOUR = "#e0218a"
CLOSE_CALL_COLOUR = "#d11f1f"
VIEW_MARGIN_M = 25.0


def draw_episode(
    semantic: SemanticMap,
    trace_xy_m,
    relaxed_cells_xy_m,
    close_calls_xy_m,
    start_xy_m,
    goal_xy_m,
    output: str | Path,
    title: str = "",
) -> Path:
    """Write a PNG of one episode, zoomed to where it happened."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    trace = np.asarray(trace_xy_m, dtype=float).reshape(-1, 2)
    relaxed = np.asarray(relaxed_cells_xy_m, dtype=float).reshape(-1, 2)
    close = np.asarray(close_calls_xy_m, dtype=float).reshape(-1, 2)
    fig, ax = plt.subplots(figsize=(9, 7))
    try:
        draw_semantic_map(ax, semantic, scale_bar=False)
        if len(relaxed):
            ax.scatter(
                relaxed[:, 0],
                relaxed[:, 1],
                s=2,
                marker="s",
                color=RELAXED_COLOUR,
                alpha=0.35,
                linewidths=0,
                label="relaxed regions",
            )
        ax.plot(trace[:, 0], trace[:, 1], color=TRAJECTORY_COLOUR, lw=1.8, label="trajectory")
        if len(close):
            ax.scatter(
                close[:, 0],
                close[:, 1],
                s=60,
                marker="x",
                color=CLOSE_CALL_COLOUR,
                label="vehicle came close",
            )
        ax.plot(*start_xy_m, "o", color="white", mec="black", ms=8, label="start")
        ax.plot(*goal_xy_m, "*", color="gold", mec="black", ms=14, label="goal")
        points = np.vstack([trace, [start_xy_m], [goal_xy_m]])
        low, high = points.min(axis=0) - VIEW_MARGIN_M, points.max(axis=0) + VIEW_MARGIN_M
        ax.set_xlim(low[0], high[0])
        ax.set_ylim(low[1], high[1])
        draw_scale_bar(ax, semantic.resolution_m)
        handles, labels = ax.get_legend_handles_labels()
        ax.legend(
            handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, fontsize=8
        )
        ax.set_title(title, fontsize=9)
        fig.tight_layout()
        output = Path(output)
        output.parent.mkdir(parents=True, exist_ok=True)
        partial = output.with_name(f".{output.stem}.partial.png")
        fig.savefig(partial, dpi=130)
        partial.replace(output)
    finally:
        plt.close(fig)
    return output
