"""The paper's Fig. 6: the methods side by side on one start/goal pair.

The paper shows one route per method over the map: zero relaxation fails, full relaxation
and distance-only scoring cross on the road, commonsense-only scoring finds nothing worth
relaxing, and the reactive method relaxes crosswalks and a lawn. Here, from the logs of one
pair (one log per method): one picture, two panels as the paper's (a) the relaxation
methods and (b) the scoring ablations, each method's walk and the regions it relaxed
drawn over the semantic map; and two tables, one row per method (how it ended, metres per
class, what it relaxed) and one row per relaxation decision (the chosen region, its
scores, the best candidates the log keeps, the trigger's distances).
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pandas as pd

from rcr_sumo.analysis.load import LogSet
from rcr_sumo.analysis.plots import METHOD_COLOURS, _pyplot, _save, frame_map_view, map_for
from rcr_sumo.analysis.tables import METHOD_ORDER, method_rank
from rcr_sumo.errors import InputError, RecordingError
from rcr_sumo.maps.render import draw_semantic_map
from rcr_sumo.recording import schemas as S
from rcr_sumo.recording.reader import read_episode_log

# The paper's two panels; reactive is in both, as the reference each is compared with.
PANELS = (
    ("(a) relaxation methods", ("zero", "full", "random", "reactive")),
    ("(b) scoring methods", ("distance-only", "commonsense-only", "reactive")),
)
COLOUR = {method: METHOD_COLOURS[i] for i, method in enumerate(METHOD_ORDER)}
PAIR_DIGITS = 1  # start and goal equal to 0.1 m: the same pair (logs keep them rounded)
MARGIN_M = 25.0
MAX_DECISIONS_SHOWN = 8  # per method; the rest is one row (the log has them all)


# --- which logs -----------------------------------------------------------------------------
def one_pair(logs: LogSet) -> pd.DataFrame:
    """The complete episodes, which must be one map's one start/goal pair with one log per
    method; else an InputError naming what the logs hold instead."""
    done = logs.complete_episodes
    if not len(done):
        raise InputError("--figure6: no complete episode log to draw")
    columns = ["map", "start_x_m", "start_y_m", "goal_x_m", "goal_y_m"]
    pairs = done[columns].round(PAIR_DIGITS).drop_duplicates()
    if len(pairs) > 1:
        shown = "; ".join(
            f"{row.map} ({row.start_x_m:.1f}, {row.start_y_m:.1f}) -> "
            f"({row.goal_x_m:.1f}, {row.goal_y_m:.1f})"
            for row in pairs.head(3).itertuples()
        )
        more = " ..." if len(pairs) > 3 else ""
        raise InputError(
            f"--figure6: the logs hold {len(pairs)} start/goal pairs ({shown}{more}); "
            "give the logs of one pair"
        )
    repeated = sorted(m for m, n in Counter(done["method"].astype(str)).items() if n > 1)
    if repeated:
        raise InputError(
            f"--figure6: more than one log of {', '.join(repeated)} on this pair; "
            "give one log per method"
        )
    return done.sort_values("method", key=lambda s: s.map(lambda m: method_rank(str(m))))


# --- the tables -----------------------------------------------------------------------------
def _relaxed_in_order(decisions: pd.DataFrame) -> str:
    """The labels relaxed, in order; more than a few, counted by label."""
    labels = [str(label) for label in decisions["label"]]  # log order
    if len(labels) > MAX_DECISIONS_SHOWN:
        counts = Counter(labels)
        return ", ".join(f"{n} {label}" for label, n in sorted(counts.items()))
    return ", ".join(labels) if labels else "nothing"


def method_table(episodes: pd.DataFrame, relaxations: pd.DataFrame) -> pd.DataFrame:
    """One row per method: how its episode ended, its walk, what it relaxed in order."""
    rows = []
    for episode in episodes.itertuples():
        decisions = relaxations[relaxations["episode_id"] == episode.episode_id]
        rows.append(
            {
                "method": episode.method,
                "outcome": str(episode.outcome),
                "time s": float(episode.time_s),
                "walked m": float(episode.path_length_m),
                "road m": float(episode.road_m),
                "crosswalk m": float(episode.crosswalk_m),
                "grass m": float(episode.grass_m),
                "relaxations": len(decisions),
                "relaxed (in order)": _relaxed_in_order(decisions),
            }
        )
    return pd.DataFrame.from_records(rows)


def _candidate_labels(candidates: pd.DataFrame) -> str:
    counts = Counter(str(label) for label in candidates["label"])
    return ", ".join(f"{n} {label}" for label, n in sorted(counts.items())) or "-"


def decision_table(
    episodes: pd.DataFrame,
    relaxations: pd.DataFrame,
    candidates: pd.DataFrame,
    max_per_method: int = MAX_DECISIONS_SHOWN,
) -> pd.DataFrame:
    """One row per relaxation decision of these episodes, methods in the paper's order:
    the region chosen, its scores (NaN where the method has none), the candidates by
    label, and the trigger's d_robot (NaN: no plan, as the log has it) and d_min. After
    ``max_per_method`` decisions of a method, one row counts the rest by label."""
    rows = []
    for episode in episodes.itertuples():
        decisions = relaxations[relaxations["episode_id"] == episode.episode_id]
        offered = candidates[candidates["episode_id"] == episode.episode_id]
        # Candidates follow their decisions in log order, n_candidates each: two decisions
        # in one step (the same t_s) keep their own candidates apart.
        ends = np.cumsum(decisions["n_candidates"].to_numpy(dtype=int))
        for decision, end in zip(decisions.itertuples(), ends, strict=True):
            rows.append(
                {
                    "method": episode.method,
                    "t s": float(decision.t_s),
                    "relaxed": str(decision.region),
                    "label": str(decision.label),
                    "S_d": decision.s_d,
                    "S_c": decision.s_c,
                    "S_s": decision.s_s,
                    "candidates": _candidate_labels(
                        offered.iloc[end - decision.n_candidates : end]
                    ),
                    "d_robot m": decision.d_robot_m,
                    "d_min m": decision.d_min_m,
                }
            )
        rows = _folded(rows, episode.method, max_per_method)
    columns = ["method", "t s", "relaxed", "label", "S_d", "S_c", "S_s", "candidates",
               "d_robot m", "d_min m"]  # fmt: skip
    return pd.DataFrame.from_records(rows, columns=columns)


def _folded(rows: list[dict], method: str, keep: int) -> list[dict]:
    """``rows`` with the decisions of ``method`` after its first ``keep`` folded into one
    row: how many more, by label (random relaxes dozens of regions)."""
    own = [i for i, row in enumerate(rows) if row["method"] == method]
    if len(own) <= keep:
        return rows
    rest = [rows[i] for i in own[keep:]]
    labels = Counter(row["label"] for row in rest)
    summary = {key: math.nan for key in rows[own[0]]}
    summary |= {
        "method": method,
        "t s": rest[0]["t s"],
        "relaxed": f"... {len(rest)} more, until {rest[-1]['t s']:.1f} s",
        "label": ", ".join(f"{n} {label}" for label, n in sorted(labels.items())),
        "candidates": "",
    }
    return [rows[i] for i in range(len(rows)) if i not in set(own[keep:])] + [summary]


def format_plain(table: pd.DataFrame) -> str:
    """A table of this module as GitHub markdown: numbers to 1 decimal (scores to 3),
    NaN as ``-`` (a d_robot of no plan, as logs keep it)."""

    def cell(column: str, value) -> str:
        if isinstance(value, str):
            return value
        if isinstance(value, (int, np.integer)):
            return str(int(value))
        if value is None or math.isnan(value):
            return "-"
        return f"{value:.3f}" if column.startswith("S_") else f"{value:.1f}"

    header = "| " + " | ".join(table.columns) + " |"
    numeric = [pd.api.types.is_numeric_dtype(table[c]) for c in table.columns]
    rule = "|" + "|".join("---:" if n else "---" for n in numeric) + "|"
    body = ["| " + " | ".join(cell(c, v) for c, v in row.items()) + " |" for _, row in
            table.iterrows()]  # fmt: skip
    return "\n".join([header, rule, *body]) + "\n"


# --- the picture ----------------------------------------------------------------------------
def relaxed_rectangles(log_file: str | Path) -> list[tuple[str, str, np.ndarray]]:
    """The regions relaxed by the end of an episode, from its last ``/scene/relaxed``
    message: (region, label, rows of x_centre, y_centre, width, height) per region."""
    try:
        log = read_episode_log(log_file, extra_topics=[S.RELAXED.topic])
    except RecordingError:
        return []  # the tables already said what is wrong with this log
    scenes = [m for m in log.other if m.topic == S.RELAXED.topic]
    if not scenes:
        return []
    regions = []
    for entity in scenes[-1].data.get("entities", []):
        meta = {item["key"]: item["value"] for item in entity.get("metadata", [])}
        boxes = [
            (c["pose"]["position"]["x"], c["pose"]["position"]["y"], c["size"]["x"],
             c["size"]["y"])
            for c in entity.get("cubes", [])
        ]  # fmt: skip
        name = str(entity.get("id", "")).removeprefix("relaxed/")
        regions.append((name, meta.get("label", ""), np.asarray(boxes, dtype=float)))
    return regions


class _Walk(NamedTuple):
    """What one method's panel entry shows: its row, its walk, its relaxed cells."""

    row: pd.Series
    xy_m: np.ndarray  # the walk's x, y per step
    boxes: np.ndarray  # relaxed cell runs: x_centre, y_centre, width, height


def _walks(logs: LogSet, episodes: pd.DataFrame) -> dict[str, _Walk]:
    walks = {}
    for _, row in episodes.iterrows():
        steps = logs.steps[logs.steps["episode_id"] == row["episode_id"]]
        boxes = [box for _, _, rows in relaxed_rectangles(row["file"]) for box in rows]
        walks[str(row["method"])] = _Walk(
            row, steps[["x_m", "y_m"]].to_numpy(dtype=float), np.asarray(boxes).reshape(-1, 4)
        )
    return walks


def _draw_walk(ax, method: str, walk: _Walk) -> None:
    """One method's relaxed regions (filled and outlined in its colour) and its walk."""
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Rectangle

    colour = COLOUR.get(method, METHOD_COLOURS[-1])
    if len(walk.boxes):
        patches = [Rectangle((x - w / 2, y - h / 2), w, h) for x, y, w, h in walk.boxes]
        ax.add_collection(
            PatchCollection(
                patches, facecolor=colour, edgecolor=colour, lw=0.6, alpha=0.55, zorder=3
            )
        )
    success = bool(walk.row["success"]) if pd.notna(walk.row["success"]) else False
    if len(walk.xy_m):
        # reactive, the reference, wide and beneath: a method that walks the same way shows
        # as a thin line inside it; a white edge keeps each walk visible over relaxed cells
        wide = method == "reactive"
        edge = _white_edge(6.5 if wide else 2.4)
        ax.plot(walk.xy_m[:, 0], walk.xy_m[:, 1], color=colour, lw=5.0 if wide else 1.4,
                zorder=4 if wide else 5, path_effects=[edge])  # fmt: skip
        end = "*" if success else "X"
        ax.plot(*walk.xy_m[-1], end, color=colour, mec="black", ms=11, zorder=6)
    ax.plot([], [], color=colour, lw=3, label=_legend_text(walk.row))


def _white_edge(width: float):
    from matplotlib import patheffects

    return patheffects.withStroke(linewidth=width, foreground="white")


def _extent(ends: np.ndarray, walks: dict[str, _Walk]) -> tuple[np.ndarray, np.ndarray]:
    """The box around the endpoints, every walk and every relaxed cell, plus a margin."""
    points = np.vstack([ends, *(w.xy_m for w in walks.values()),
                        *(w.boxes[:, :2] for w in walks.values())])  # fmt: skip
    return points.min(axis=0) - MARGIN_M, points.max(axis=0) + MARGIN_M


def draw_figure6(logs: LogSet, cache_dir: Path | None = None):
    """The figure of one pair's logs (see :func:`one_pair`): two panels over the map, one
    legend entry per method drawn. The caller closes it (:func:`figure6` saves it)."""
    episodes = one_pair(logs)
    first = episodes.iloc[0]
    semantic = map_for(str(first["map"]), cache_dir)
    walks = _walks(logs, episodes)
    ends = np.array([[first.start_x_m, first.start_y_m], [first.goal_x_m, first.goal_y_m]])
    low, high = _extent(ends, walks)
    # Panels shaped as the walks' box, 7 inches high (4-11 wide); room below for legends.
    aspect = (high[1] - low[1]) / (high[0] - low[0])
    width_in = float(np.clip(7.0 / aspect, 4.0, 11.0))
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(2 * width_in + 1.0, min(width_in * aspect, 9.0) + 3.0))
    try:
        for ax, (title, methods) in zip(axes, PANELS, strict=True):
            if semantic is not None:
                draw_semantic_map(ax, semantic, legend=False, scale_bar=False)
            for method in methods:
                if method in walks:
                    _draw_walk(ax, method, walks[method])
            ax.plot(*ends[0], "o", color="white", mec="black", ms=10, zorder=7, label="start")
            ax.plot(*ends[1], "P", color="gold", mec="black", ms=12, zorder=7, label="goal")
            ax.set_title(title)
            frame_map_view(ax, semantic, (low, high))
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2, fontsize=8)
        fig.suptitle(
            f"{first['map']}: the methods on one start/goal pair (walks; the regions each "
            "relaxed filled in its colour; star: goal reached, X: failed)",
            fontsize=10,
        )
        fig.tight_layout()
    except BaseException:
        plt.close(fig)  # a figure half drawn is no figure
        raise
    return fig


def figure6(logs: LogSet, output: str | Path, cache_dir: Path | None = None) -> Path:
    """:func:`draw_figure6` saved as a PNG at ``output``."""
    fig = draw_figure6(logs, cache_dir)
    try:
        return _save(fig, Path(output))
    finally:
        _pyplot().close(fig)


def _legend_text(row: pd.Series) -> str:
    return f"{row['method']}: {row['outcome']}, {int(row['relaxations'])} relaxed"
