"""How the episodes ended, where their time went, and how far two methods' success rates
really differ.

(The success rate's confidence interval is in Table 1, see
:func:`rcr_sumo.analysis.tables.wilson_interval`.)

- **Outcomes**: why the episodes ended (goal, time limit, collision, no plan, ...), per map
  and method: a success rate says nothing of how the others failed.
- **Kerb waits**: seconds per episode held before a road or crosswalk, by the crossing
  guard's reason (red signal, signal about to change, vehicle approaching).
- **Paired comparison**: every method runs the same start/goal pairs (episode *i* of
  every method has the same pair, see ``rcr-sumo eval``), so two methods are compared pair
  by pair: in how many pairs both reached the goal, only one of them, or neither.
  McNemar's exact test asks whether the pairs only one method solved split evenly; its
  p-value is the two-sided binomial probability of a split at least as uneven.
"""

from __future__ import annotations

import pandas as pd
from scipy.stats import binomtest

from rcr_sumo.analysis.load import WAITING_PREFIX
from rcr_sumo.analysis.tables import method_rank
from rcr_sumo.errors import RecordingError
from rcr_sumo.recording.records import Outcome

# The columns of the outcome table: every Outcome, then the logs that say none.
INCOMPLETE = "incomplete log"  # no result to trust (a crash, an aborted run)
OTHER = "other"  # a result whose outcome this rcr-sumo cannot tell (a newer one's)
OUTCOMES = (*(outcome.value for outcome in Outcome), INCOMPLETE, OTHER)
PAIRED_COLUMNS = (
    "map",
    "method",
    "reference",
    "pairs",
    "both",
    "reference_only",
    "method_only",
    "neither",
    "p_value",
)


def outcome_column(outcome, complete: bool) -> str:
    """The outcome table's column of one log: its :class:`Outcome`'s value (the
    ``outcome`` column of the episode table), else :data:`INCOMPLETE` or :data:`OTHER`."""
    if not complete:
        return INCOMPLETE
    try:
        return Outcome(outcome).value
    except ValueError:  # None, NaN: the loader could not tell
        return OTHER


def outcome_table(episodes: pd.DataFrame) -> pd.DataFrame:
    """Per (map, method): how many logs ended in each outcome (columns: :data:`OUTCOMES`,
    those that never occur left out; incomplete logs included, as ``incomplete log``)."""
    _require(episodes, ("map", "method", "complete", "outcome"), "outcome_table")
    outcome = [
        outcome_column(o, bool(c))
        for o, c in zip(episodes["outcome"], episodes["complete"], strict=True)
    ]
    counts = (
        pd.DataFrame({"map": episodes["map"], "method": episodes["method"], "outcome": outcome})
        .groupby(["map", "method", "outcome"], sort=False)
        .size()
        .unstack("outcome", fill_value=0)
    )
    present = [o for o in OUTCOMES if o in counts.columns]
    table = counts.reindex(columns=present).reset_index()
    table.insert(2, "logs", table[present].sum(axis=1))
    return _sorted(table)


def kerb_wait_table(episodes: pd.DataFrame) -> pd.DataFrame:
    """Per (map, method), over complete episodes that logged their waits: how many, and the
    mean seconds per episode held at kerbs in all and for each reason (columns
    ``waiting_<reason>_s``, see :func:`rcr_sumo.analysis.load.waiting_column`)."""
    _require(episodes, ("map", "method", "complete", "waiting_s"), "kerb_wait_table")
    reasons = sorted(
        c
        for c in episodes.columns
        if c.startswith(WAITING_PREFIX) and c.endswith("_s") and c != "waiting_s"
    )
    logged = episodes[episodes["complete"].astype(bool) & episodes["waiting_s"].notna()]
    # An episode that logged its waits but never waited for a reason held 0 s for it.
    seconds = logged[["waiting_s", *reasons]].apply(pd.to_numeric, errors="coerce").fillna(0.0)
    frame = pd.concat([logged[["map", "method"]], seconds], axis=1)
    grouped = frame.groupby(["map", "method"], sort=False)
    table = grouped.mean().reset_index()
    table.insert(2, "n_episodes", grouped.size().to_numpy())
    return _sorted(table) if len(table) else table


def paired_comparison(episodes: pd.DataFrame, reference: str = "reactive") -> pd.DataFrame:
    """``reference`` against every other method of each map, over the start/goal pairs both
    have a complete log of (columns: :data:`PAIRED_COLUMNS`). A pair is an ``episode``
    number under one ``seed`` (where the table has seeds); episodes without a number pair
    with nothing. Maps without the reference method give no rows."""
    _require(episodes, ("map", "method", "complete", "success", "episode"), "paired_comparison")
    keys = [c for c in ("seed", "episode") if c in episodes.columns]
    done = episodes[episodes["complete"].astype(bool) & episodes["episode"].notna()]
    success = done["success"].astype("boolean").fillna(False).astype(bool)
    done = done.assign(_success=success)
    rows = []
    for map_name, on_map in done.groupby("map", sort=True):
        by_method = {
            str(method): group.drop_duplicates(keys).set_index(keys)["_success"]
            for method, group in on_map.groupby("method", sort=False)
        }
        if reference not in by_method:
            continue
        ours = by_method[reference]
        for method, theirs in by_method.items():
            if method != reference:
                rows.append(_paired_row(str(map_name), method, reference, ours, theirs))
    table = pd.DataFrame.from_records(rows, columns=PAIRED_COLUMNS)
    return _sorted(table) if len(table) else table


def _paired_row(map_name, method, reference, ref: pd.Series, other: pd.Series) -> dict:
    ref, other = ref.align(other, join="inner")
    both = int((ref & other).sum())
    reference_only = int((ref & ~other).sum())
    method_only = int((~ref & other).sum())
    discordant = reference_only + method_only
    p_value = binomtest(reference_only, discordant, 0.5).pvalue if discordant else 1.0
    return {
        "map": map_name,
        "method": method,
        "reference": reference,
        "pairs": len(ref),
        "both": both,
        "reference_only": reference_only,
        "method_only": method_only,
        "neither": len(ref) - both - discordant,
        "p_value": float(p_value),
    }


def _require(episodes: pd.DataFrame, columns: tuple[str, ...], who: str) -> None:
    missing = [c for c in columns if c not in episodes.columns]
    if missing:
        raise RecordingError(f"{who}: the episode table lacks columns {', '.join(missing)}")


def _sorted(table: pd.DataFrame) -> pd.DataFrame:
    order = sorted(
        range(len(table)),
        key=lambda i: (str(table["map"].iat[i]), method_rank(str(table["method"].iat[i]))),
    )
    return table.iloc[order].reset_index(drop=True)
