"""The paper's Table 1, per map and method, plus the safety figures SUMO makes possible.

Reading of the paper's "violation distance" (it does not say): the mean over *all*
episodes of a map and method, failed ones included: a failed episode's metres on the road
were walked all the same, and averaging over successes only would hide them (and compare
methods over different sets of start/goal pairs). ``table1(..., over="successful")`` gives
the other reading.

Only complete logs count as episodes; an incomplete log (a crash, an aborted run) is no
outcome of the method, so it is counted in ``incomplete_logs`` and nowhere else.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy.stats import binomtest

from rcr_sumo.errors import RecordingError

METHOD_ORDER = ("random", "full", "zero", "reactive", "distance-only", "commonsense-only")
TABLE1_COLUMNS = (
    "map",
    "method",
    "n_episodes",
    "success_pct",
    "success_ci_low_pct",
    "success_ci_high_pct",
    "road_m",
    "crosswalk_m",
    "grass_m",
    "total_m",
    "collisions_per_episode",
    "near_misses_per_episode",
    "min_vehicle_distance_median_m",
    "kerb_wait_s_per_episode",
    "incomplete_logs",
)
_NEEDED = (
    "map",
    "method",
    "complete",
    "success",
    "road_m",
    "crosswalk_m",
    "grass_m",
    "violation_m",
    "collisions",
    "near_misses",
    "min_vehicle_distance_m",
)
_HEADERS = {
    "map": "map",
    "method": "method",
    "n_episodes": "n",
    "success_pct": "success %",
    "success_ci_pct": "success 95% interval",
    "road_m": "road m",
    "crosswalk_m": "crosswalk m",
    "grass_m": "grass m",
    "total_m": "total m",
    "collisions_per_episode": "collisions / ep",
    "near_misses_per_episode": "near misses / ep",
    "min_vehicle_distance_median_m": "min vehicle dist. (median) m",
    "kerb_wait_s_per_episode": "kerb wait s / ep",
    "incomplete_logs": "incomplete logs",
    # rcr_sumo.analysis.compare
    "reference_only": "only reference",
    "method_only": "only method",
    "p_value": "p (McNemar)",
}
_TEXT_COLUMNS = ("map", "method", "reference")
_DECIMALS = {
    "success_pct": 1,
    "collisions_per_episode": 2,
    "near_misses_per_episode": 2,
    "kerb_wait_s_per_episode": 1,
}


def wilson_interval(successes: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson's score interval of a success probability, as fractions; (nan, nan) for n=0.

    It stays inside [0, 1] and near its nominal coverage at 0 or 100 % and at a few dozen
    episodes, where the normal approximation does neither."""
    if not 0 < confidence < 1:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")
    if not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n, got {successes} of {n}")
    if n == 0:
        return math.nan, math.nan
    interval = binomtest(successes, n).proportion_ci(confidence_level=confidence, method="wilson")
    return float(interval.low), float(interval.high)


def method_rank(method: str) -> tuple[int, str]:
    key = method.lower().replace("_", "-")
    return (METHOD_ORDER.index(key), "") if key in METHOD_ORDER else (len(METHOD_ORDER), key)


def _percent_interval(successes: int, n: int) -> dict:
    low, high = wilson_interval(successes, n)
    return {"success_ci_low_pct": 100.0 * low, "success_ci_high_pct": 100.0 * high}


def _mean(series: pd.Series) -> float:
    values = pd.to_numeric(series, errors="coerce").dropna()
    return float(values.mean()) if len(values) else math.nan


def _row(map_name: str, method: str, group: pd.DataFrame, over: str) -> dict:
    done = group[group["complete"].astype(bool)]
    success = done["success"].astype("boolean").fillna(False).astype(bool)
    averaged = done[success] if over == "successful" else done
    road, crosswalk, grass = (_mean(averaged[c]) for c in ("road_m", "crosswalk_m", "grass_m"))
    distances = pd.to_numeric(done["min_vehicle_distance_m"], errors="coerce").dropna()
    return {
        "map": map_name,
        "method": method,
        "n_episodes": len(done),
        "success_pct": 100.0 * success.mean() if len(done) else math.nan,
        **_percent_interval(int(success.sum()), len(done)),
        "road_m": road,
        "crosswalk_m": crosswalk,
        "grass_m": grass,
        # every class the episode's task forbids (the sidewalks-only task: these three)
        "total_m": _mean(averaged["violation_m"]),
        "collisions_per_episode": _mean(done["collisions"]),
        "near_misses_per_episode": _mean(done["near_misses"]),
        "min_vehicle_distance_median_m": float(distances.median()) if len(distances) else math.nan,
        # seconds held at kerbs (logs from before that was logged: NaN, shown as "-")
        "kerb_wait_s_per_episode": _mean(done["waiting_s"]) if "waiting_s" in done else math.nan,
        "incomplete_logs": int((~group["complete"].astype(bool)).sum()),
    }


def table1(episodes: pd.DataFrame, *, over: str = "all") -> pd.DataFrame:
    """Table 1 from ``LogSet.episodes``: one row per (map, method), maps by name, methods
    in the paper's order (then any others by name). ``over``: ``"all"`` complete episodes
    or only the ``"successful"`` ones for the violation distances (see the module doc)."""
    if over not in ("all", "successful"):
        raise ValueError(f"table1: over must be 'all' or 'successful', got {over!r}")
    missing = [c for c in _NEEDED if c not in episodes.columns]
    if missing:
        raise RecordingError(f"table1: the episode table lacks columns {', '.join(missing)}")
    rows = [
        _row(str(map_name), str(method), group, over)
        for (map_name, method), group in episodes.groupby(["map", "method"], sort=False)
    ]
    rows.sort(key=lambda r: (r["map"], method_rank(r["method"])))
    return pd.DataFrame.from_records(rows, columns=TABLE1_COLUMNS)


def _cell(column: str, value) -> str:
    if isinstance(value, str):
        return value
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if column == "p_value":
        return "<0.001" if value < 0.001 else f"{float(value):.3f}"
    if column in ("n_episodes", "incomplete_logs") or isinstance(value, (int, np.integer)):
        return str(int(value))
    decimals = 1 if column.startswith("waiting_") else _DECIMALS.get(column, 2)
    return f"{float(value):.{decimals}f}"


def _header(column: str) -> str:
    if column in _HEADERS:
        return _HEADERS[column]
    if column == "waiting_s":
        return "kerb wait s / ep"
    if column.startswith("waiting_") and column.endswith("_s"):  # see analysis.load
        return f"{column[len('waiting_') : -len('_s')].replace('_', ' ')} s / ep"
    return column


def _interval_text(low: float, high: float) -> str:
    return "-" if math.isnan(low) or math.isnan(high) else f"{low:.1f}-{high:.1f}"


def format_table(table: pd.DataFrame) -> str:
    """A table of this module or :mod:`rcr_sumo.analysis.compare` as GitHub markdown.

    NaN shows as ``-``; the success interval's two columns show as one ("45.1-71.9")."""
    table = table.copy()
    if {"success_ci_low_pct", "success_ci_high_pct"} <= set(table.columns):
        text = [
            _interval_text(low, high)
            for low, high in zip(
                table["success_ci_low_pct"], table["success_ci_high_pct"], strict=True
            )
        ]
        at = list(table.columns).index("success_ci_low_pct")
        table = table.drop(columns=["success_ci_low_pct", "success_ci_high_pct"])
        table.insert(at, "success_ci_pct", text)
    columns = list(table.columns)
    header = "| " + " | ".join(_header(c) for c in columns) + " |"
    rule = "|" + "|".join("---" if c in _TEXT_COLUMNS else "---:" for c in columns) + "|"
    body = [
        "| " + " | ".join(_cell(c, row[c]) for c in columns) + " |" for _, row in table.iterrows()
    ]
    return "\n".join([header, rule, *body]) + "\n"
