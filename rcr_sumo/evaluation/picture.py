"""The picture of an episode: the map, the agent's trajectory, relaxed regions, close calls,
with the legend of the map's labels and the map data's credit (as the map's own picture)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rcr_sumo.files import atomic_write
from rcr_sumo.maps.render import (
    draw_credit,
    draw_scale_bar,
    draw_semantic_map,
    label_legend_handles,
)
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
    credit: str | None = None,
) -> Path:
    """Write a PNG of one episode, zoomed to where it happened; ``credit`` is the map data's
    credit line (``maps.nets.read_credit``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    trace = np.asarray(trace_xy_m, dtype=float).reshape(-1, 2)
    relaxed = np.asarray(relaxed_cells_xy_m, dtype=float).reshape(-1, 2)
    close = np.asarray(close_calls_xy_m, dtype=float).reshape(-1, 2)
    fig, ax = plt.subplots(figsize=(9, 7))
    try:
        draw_semantic_map(ax, semantic, legend=False, scale_bar=False)  # one legend, below
        _scatter(ax, relaxed, s=2, marker="s", color=RELAXED_COLOUR, alpha=0.35, linewidths=0)
        ax.plot(trace[:, 0], trace[:, 1], color=TRAJECTORY_COLOUR, lw=1.8, label="trajectory")
        _scatter(ax, close, s=60, marker="x", color=CLOSE_CALL_COLOUR, label="vehicle came close")
        ax.plot(*start_xy_m, "o", color="white", mec="black", ms=8, label="start")
        ax.plot(*goal_xy_m, "*", color="gold", mec="black", ms=14, label="goal")
        points = np.vstack([trace, [start_xy_m], [goal_xy_m]])
        low, high = points.min(axis=0) - VIEW_MARGIN_M, points.max(axis=0) + VIEW_MARGIN_M
        ax.set_xlim(low[0], high[0])
        ax.set_ylim(low[1], high[1])
        draw_scale_bar(ax, semantic.resolution_m)
        # One legend: the labels seen in the view, then what the episode drew on them.
        handles = label_legend_handles(_labels_in_view(semantic, low, high))
        if len(relaxed):  # a patch: the cells' 2-point markers would not show in a legend
            handles.append(Patch(color=RELAXED_COLOUR, alpha=0.6, label="relaxed regions"))
        handles += ax.get_legend_handles_labels()[0]
        ax.legend(
            handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, fontsize=8
        )
        ax.set_title(title, fontsize=9)
        draw_credit(fig, credit)
        fig.tight_layout()
        output = Path(output)
        output.parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(output) as stream:
            fig.savefig(stream, format="png", dpi=130)
    finally:
        plt.close(fig)
    return output


def _labels_in_view(semantic: SemanticMap, low, high) -> np.ndarray:
    """The label values of the cells between the view's corners (x/y metres)."""
    rows, cols = semantic.shape
    (row_low, row_high), (col_low, col_high) = (
        np.clip(semantic.cell_of([low[0], high[0]], [low[1], high[1]])[i], 0, n - 1)
        for i, n in ((0, rows), (1, cols))
    )
    return np.unique(semantic.labels[row_low : row_high + 1, col_low : col_high + 1])


def _scatter(ax, points_xy_m: np.ndarray, **style) -> None:
    """Mark ``points_xy_m`` (n x 2) on ``ax``; none, no marks (and no legend entry)."""
    if len(points_xy_m):
        ax.scatter(points_xy_m[:, 0], points_xy_m[:, 1], **style)
