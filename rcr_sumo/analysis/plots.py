"""Figures of a set of episodes: the paper's Fig. 7 per map, and trajectory overlays.

Fig. 7 (paper): (a) success rate per method; (b) violation distance per constrained class
per method, once summed over road + crosswalk + grass and once for the road alone (the
class that matters most among traffic). Files only (matplotlib's Agg backend).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from rcr_sumo.analysis.tables import method_rank, table1
from rcr_sumo.errors import RcrError
from rcr_sumo.files import atomic_write
from rcr_sumo.maps.nets import resolve_net
from rcr_sumo.maps.rasterise import cached_semantic_map
from rcr_sumo.maps.render import draw_scale_bar, draw_semantic_map
from rcr_sumo.maps.semantic_map import SemanticMap

CLASS_COLOURS = {"road": "#7a7a7a", "crosswalk": "#e8c547", "grass": "#5aa05a"}
METHOD_COLOURS = ("#1f5fd1", "#d1491f", "#2a9d4a", "#8e44ad", "#c0392b", "#16a085")
TRAJECTORY_MARGIN_M = 20.0
# Where map folders are looked for, in order: ./nets (a checkout), the repository's nets.
NETS_DIRS = (Path("nets"), Path(__file__).resolve().parents[2] / "nets")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")  # files only; never open a window
    import matplotlib.pyplot as plt

    return plt


def _save(fig, output: Path) -> Path:
    output.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(output) as stream:  # a reader never sees half a PNG
        fig.savefig(stream, format="png", dpi=120)
    return output


def _safe_name(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in text) or "map"


def figure7(table: pd.DataFrame, map_name: str, output: str | Path) -> Path:
    """Fig. 7 of one map from its :func:`table1` rows: success, violations (all, road)."""
    plt = _pyplot()
    rows = table[table["map"] == map_name]
    methods = list(rows["method"])
    x = np.arange(len(methods))
    fig, (ax_a, ax_b, ax_c) = plt.subplots(1, 3, figsize=(13, 4))
    try:
        success = rows["success_pct"].fillna(0.0).to_numpy(dtype=float)
        ax_a.bar(x, success, color="#1f5fd1")
        if {"success_ci_low_pct", "success_ci_high_pct"} <= set(rows.columns):
            below = success - rows["success_ci_low_pct"].fillna(0.0).to_numpy(dtype=float)
            above = rows["success_ci_high_pct"].fillna(0.0).to_numpy(dtype=float) - success
            ax_a.errorbar(x, success, yerr=[below, above], fmt="none", ecolor="black", capsize=4)
        ax_a.set_ylim(0, 105)
        ax_a.set_ylabel("success rate [%] (bars: 95% interval)")
        ax_a.set_title("(a) success rate")
        bottom = np.zeros(len(methods))
        for label, colour in CLASS_COLOURS.items():
            metres = rows[f"{label}_m"].fillna(0.0).to_numpy(dtype=float)
            ax_b.bar(x, metres, bottom=bottom, color=colour, label=label)
            bottom += metres
        ax_b.set_ylabel("violation distance per episode [m]")
        ax_b.set_title("(b) violations: road + crosswalk + grass")
        ax_b.legend(frameon=False, fontsize=8)
        ax_c.bar(x, rows["road_m"].fillna(0.0), color=CLASS_COLOURS["road"])
        ax_c.set_ylabel("road distance per episode [m]")
        ax_c.set_title("(c) violations: road only")
        for ax in (ax_a, ax_b, ax_c):
            ax.set_xticks(x, methods, rotation=20)
        n = ", ".join(f"{m} {int(k)}" for m, k in zip(methods, rows["n_episodes"], strict=True))
        fig.suptitle(f"{map_name}: episodes per method: {n}", fontsize=9)
        fig.tight_layout()
        return _save(fig, Path(output))
    finally:
        plt.close(fig)


def map_for(map_name: str, cache_dir: Path | None = None) -> SemanticMap | None:
    """The semantic map of a net in ``nets/`` (rasterised once, then cached under
    ``cache_dir``), or None when that net is not on this machine (logs analysed away from
    the checkout)."""
    for nets_dir in NETS_DIRS:
        try:
            net = resolve_net(map_name, nets_dir=nets_dir)
        except RcrError:
            continue
        try:
            return cached_semantic_map(net, cache_dir=cache_dir)
        except RcrError:
            return None
    return None


def frame_map_view(ax, semantic: SemanticMap | None, view=None) -> None:
    """A map's axes: the view ``(low, high)`` corners if given, metres, equal scale, and the
    scale bar where there is a map."""
    if view is not None:
        low, high = view
        ax.set_xlim(low[0], high[0])
        ax.set_ylim(low[1], high[1])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if semantic is not None:
        draw_scale_bar(ax, semantic.resolution_m)


def trajectories(
    steps: pd.DataFrame,
    episodes: pd.DataFrame,
    map_name: str,
    output: str | Path,
    semantic: SemanticMap | None = None,
) -> Path:
    """Every episode of one map drawn over its semantic map, one colour per method;
    start (circle) and goal reached (star) or not (cross)."""
    plt = _pyplot()
    on_map = episodes[episodes["map"] == map_name]
    methods = sorted(on_map["method"].unique(), key=str)
    colour = {m: METHOD_COLOURS[i % len(METHOD_COLOURS)] for i, m in enumerate(methods)}
    fig, ax = plt.subplots(figsize=(9, 8))
    try:
        if semantic is not None:
            draw_semantic_map(ax, semantic, legend=False, scale_bar=False)
        points = _draw_paths(ax, steps, on_map, colour)
        for method in methods:
            ax.plot([], [], color=colour[method], lw=2, label=method)
        view = None
        if len(points):
            margin_m = TRAJECTORY_MARGIN_M
            view = (points.min(axis=0) - margin_m, points.max(axis=0) + margin_m)
        frame_map_view(ax, semantic, view)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False, fontsize=8)
        ax.set_title(f"{map_name}: {len(on_map)} episodes", fontsize=10)
        fig.tight_layout()
        return _save(fig, Path(output))
    finally:
        plt.close(fig)


def _draw_paths(ax, steps: pd.DataFrame, episodes: pd.DataFrame, colour: dict) -> np.ndarray:
    wanted = steps[steps["episode_id"].isin(set(episodes["episode_id"]))]
    by_episode = dict(tuple(wanted.groupby("episode_id", sort=False)))
    reached = episodes["success"].astype("boolean").fillna(False).astype(bool)
    drawn = []
    for (_, episode), success in zip(episodes.iterrows(), reached, strict=True):
        path = by_episode.get(episode["episode_id"])
        if path is None or path.empty:
            continue
        xy = path[["x_m", "y_m"]].to_numpy(dtype=float)
        c = colour[episode["method"]]
        ax.plot(xy[:, 0], xy[:, 1], color=c, lw=1.0, alpha=0.7)
        ax.plot(*xy[0], "o", color="white", mec=c, ms=5)
        ax.plot(*xy[-1], "*" if success else "x", color=c, ms=9 if success else 6)
        drawn.append(xy)
    return np.vstack(drawn) if drawn else np.zeros((0, 2))


def success_within(episodes: pd.DataFrame, budgets_s: np.ndarray) -> np.ndarray:
    """The fraction of complete ``episodes`` that reached the goal within each time budget
    (a method that only walks slower shows as a curve that rises later, to the same end)."""
    done = episodes[episodes["complete"].astype(bool)]
    if not len(done):
        return np.full(len(budgets_s), np.nan)
    reached = done["success"].astype("boolean").fillna(False).astype(bool).to_numpy()
    times = pd.to_numeric(done["time_s"], errors="coerce").to_numpy(dtype=float)
    arrival_s = np.sort(times[reached & np.isfinite(times)])
    return np.searchsorted(arrival_s, budgets_s, side="right") / len(done)


def success_over_time(episodes: pd.DataFrame, map_name: str, output: str | Path) -> Path:
    """Per method of one map: the share of episodes that had reached the goal by each
    moment, up to the longest episode (the scenario's time limit)."""
    plt = _pyplot()
    on_map = episodes[(episodes["map"] == map_name) & episodes["complete"].astype(bool)]
    methods = sorted(on_map["method"].unique(), key=lambda m: method_rank(str(m)))
    end_s = float(pd.to_numeric(on_map["time_s"], errors="coerce").max()) if len(on_map) else 1
    budgets_s = np.linspace(0.0, end_s if end_s > 0 else 1.0, 301)
    fig, ax = plt.subplots(figsize=(6.5, 4))
    try:
        for i, method in enumerate(methods):
            group = on_map[on_map["method"] == method]
            share = 100.0 * success_within(group, budgets_s)
            colour = METHOD_COLOURS[i % len(METHOD_COLOURS)]
            ax.step(budgets_s, share, where="post", color=colour, label=f"{method} ({len(group)})")
        ax.set_xlim(0, budgets_s[-1])
        ax.set_ylim(0, 100)
        ax.set_xlabel("time budget [s]")
        ax.set_ylabel("episodes at the goal [%]")
        ax.set_title(f"{map_name}: success within a time budget", fontsize=10)
        ax.legend(frameon=False, fontsize=8, loc="upper left")
        fig.tight_layout()
        return _save(fig, Path(output))
    finally:
        plt.close(fig)


def write_plots(
    episodes: pd.DataFrame,
    steps: pd.DataFrame,
    folder: str | Path,
    *,
    over: str = "all",
    cache_dir: Path | None = None,
) -> list[Path]:
    """``fig7-<map>.png``, ``success-time-<map>.png`` and ``trajectories-<map>.png`` per
    map, in ``folder``."""
    folder = Path(folder)
    table = table1(episodes, over=over)
    written = []
    complete = episodes[episodes["complete"].astype(bool)]
    for map_name in sorted(table["map"].unique(), key=str):
        name = _safe_name(str(map_name))
        written.append(figure7(table, map_name, folder / f"fig7-{name}.png"))
        written.append(success_over_time(episodes, map_name, folder / f"success-time-{name}.png"))
        written.append(
            trajectories(
                steps,
                complete,
                map_name,
                folder / f"trajectories-{name}.png",
                semantic=map_for(str(map_name), cache_dir),
            )
        )
    return written
