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

import pandas as pd

from rcr_sumo.errors import RecordingError

METHOD_ORDER = ("random", "full", "zero", "reactive", "distance-only", "commonsense-only")
TABLE1_COLUMNS = (
    "map",
    "method",
    "n_episodes",
    "success_pct",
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
    "collisions",
    "near_misses",
    "min_vehicle_distance_m",
)
_HEADERS = {
    "map": "map",
    "method": "method",
    "n_episodes": "n",
    "success_pct": "success %",
    "road_m": "road m",
    "crosswalk_m": "crosswalk m",
    "grass_m": "grass m",
    "total_m": "total m",
    "collisions_per_episode": "collisions / ep",
    "near_misses_per_episode": "near misses / ep",
    "min_vehicle_distance_median_m": "min vehicle dist. (median) m",
    "kerb_wait_s_per_episode": "kerb wait s / ep",
    "incomplete_logs": "incomplete logs",
}
_DECIMALS = {
    "success_pct": 1,
    "collisions_per_episode": 2,
    "near_misses_per_episode": 2,
    "kerb_wait_s_per_episode": 1,
}


def _method_rank(method: str) -> tuple[int, str]:
    key = method.lower().replace("_", "-")
    return (METHOD_ORDER.index(key), "") if key in METHOD_ORDER else (len(METHOD_ORDER), key)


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
        "road_m": road,
        "crosswalk_m": crosswalk,
        "grass_m": grass,
        "total_m": road + crosswalk + grass,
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
    rows.sort(key=lambda r: (r["map"], _method_rank(r["method"])))
    return pd.DataFrame.from_records(rows, columns=TABLE1_COLUMNS)


def _cell(column: str, value) -> str:
    if isinstance(value, str):
        return value
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "-"
    if column in ("n_episodes", "incomplete_logs"):
        return str(int(value))
    return f"{float(value):.{_DECIMALS.get(column, 2)}f}"


def format_table(table: pd.DataFrame) -> str:
    """A table from :func:`table1` as GitHub markdown (NaN shows as ``-``)."""
    columns = list(table.columns)
    header = "| " + " | ".join(_HEADERS.get(c, c) for c in columns) + " |"
    rule = "|" + "|".join("---" if c in ("map", "method") else "---:" for c in columns) + "|"
    body = [
        "| " + " | ".join(_cell(c, row[c]) for c in columns) + " |" for _, row in table.iterrows()
    ]
    return "\n".join([header, rule, *body]) + "\n"
