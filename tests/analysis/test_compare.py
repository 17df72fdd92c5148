"""Success intervals, outcome classes and the paired comparison, against brute force."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import norm

from rcr_sumo.analysis.compare import (
    INCOMPLETE,
    OTHER,
    OUTCOMES,
    PAIRED_COLUMNS,
    kerb_wait_table,
    outcome_column,
    outcome_table,
    paired_comparison,
)
from rcr_sumo.analysis.load import waiting_column
from rcr_sumo.analysis.tables import format_table, table1, wilson_interval
from rcr_sumo.errors import RecordingError
from rcr_sumo.recording.records import Outcome

GOAL, TIME_LIMIT, COLLISION = (
    o.value for o in (Outcome.GOAL_REACHED, Outcome.TIME_LIMIT, Outcome.COLLISION)
)


def _wilson_by_inversion(k: int, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """Wilson's interval from its definition: the p whose score test |p_hat - p| <=
    z * sqrt(p (1 - p) / n) accepts, found by bisection on each side of p_hat."""
    p_hat = k / n

    def accepted(p: float) -> bool:
        return abs(p_hat - p) <= z * math.sqrt(p * (1 - p) / n) + 1e-15

    def edge(inside: float, outside: float) -> float:
        for _ in range(200):
            middle = (inside + outside) / 2
            inside, outside = (middle, outside) if accepted(middle) else (inside, middle)
        return inside

    low = 0.0 if k == 0 else edge(p_hat, 0.0)
    high = 1.0 if k == n else edge(p_hat, 1.0)
    return low, high


@given(st.integers(1, 400).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
@settings(max_examples=200, deadline=None)
def test_wilson_interval_is_the_score_test_inversion(case):
    k, n = case
    low, high = wilson_interval(k, n)
    want_low, want_high = _wilson_by_inversion(k, n)
    assert low == pytest.approx(want_low, abs=1e-9)
    assert high == pytest.approx(want_high, abs=1e-9)
    assert 0.0 <= low <= k / n <= high <= 1.0


def _wilson_closed_form(k: int, n: int, confidence: float) -> tuple[float, float]:
    """The interval as rcr-sumo computed it before scipy did (centre and half-width)."""
    z = float(norm.ppf(0.5 + confidence / 2))
    p = k / n
    denominator = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denominator
    low = 0.0 if k == 0 else max(0.0, centre - half)
    high = 1.0 if k == n else min(1.0, centre + half)
    return low, high


def _many_counts():
    """Every k of every n up to 30, and k spread over larger n (scipy's test is ~2 ms)."""
    small = [(k, n) for n in range(1, 31) for k in range(n + 1)]
    large = [(k, n) for n in (47, 100, 333, 1000, 5000) for k in {0, 1, 2, n // 3, n - 1, n}]
    return small + large


def test_wilson_interval_agrees_with_the_closed_form_it_replaced():
    for confidence in (0.9, 0.95, 0.99):
        for k, n in _many_counts():
            low, high = wilson_interval(k, n, confidence)
            want_low, want_high = _wilson_closed_form(k, n, confidence)
            assert abs(low - want_low) <= 1e-12 and abs(high - want_high) <= 1e-12, (k, n)


def test_wilson_interval_by_hand_and_bad_input():
    low, high = wilson_interval(50, 100)
    assert (round(100 * low, 1), round(100 * high, 1)) == (40.4, 59.6)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
    wider = wilson_interval(50, 100, confidence=0.99)
    assert wider[0] < low and wider[1] > high
    for bad in ((5, 4, 0.95), (-1, 4, 0.95), (1, 4, 1.0), (1, 4, 0.0)):
        with pytest.raises(ValueError):
            wilson_interval(*bad)


@pytest.mark.parametrize(
    "outcome, complete, column",
    [
        *((o.value, True, o.value) for o in Outcome),
        (Outcome.COLLISION, True, COLLISION),
        (None, True, OTHER),  # the loader could not tell
        (math.nan, True, OTHER),
        ("goal reached", False, INCOMPLETE),  # no result to trust in a cut log
    ],
)
def test_outcome_columns(outcome, complete, column):
    assert outcome_column(outcome, complete) == column


def test_every_outcome_has_a_column_of_its_own():
    assert OUTCOMES[: len(Outcome)] == tuple(o.value for o in Outcome)
    assert len(set(OUTCOMES)) == len(OUTCOMES) == len(Outcome) + 2


def _episodes(rows) -> pd.DataFrame:
    columns = ["map", "method", "episode", "complete", "success", "outcome"]
    frame = pd.DataFrame(rows, columns=columns)
    frame["success"] = frame["success"].astype("boolean")
    return frame


def test_outcome_table_counts_every_log_once():
    frame = _episodes(
        [
            ("grid", "full", 0, True, True, GOAL),
            ("grid", "full", 1, True, False, COLLISION),
            ("grid", "full", 2, False, pd.NA, None),
            ("grid", "reactive", 0, True, False, TIME_LIMIT),
            ("grid", "reactive", 1, True, True, GOAL),
        ]
    )
    table = outcome_table(frame).set_index("method")
    assert list(table.index) == ["full", "reactive"]  # the paper's order
    assert list(table.columns) == ["map", "logs", GOAL, TIME_LIMIT, COLLISION, INCOMPLETE]
    assert table.loc["full", [GOAL, COLLISION, INCOMPLETE, TIME_LIMIT]].tolist() == [1, 1, 1, 0]
    assert table.loc["reactive", "logs"] == 2
    assert (table[list(table.columns[2:])].sum(axis=1) == table["logs"]).all()


def _brute_force_mcnemar(b: int, c: int) -> float:
    """Two-sided exact p: the probability, under a fair split of the b + c discordant
    pairs, of every split no more likely than the one seen."""
    n = b + c
    if n == 0:
        return 1.0
    pmf = [math.comb(n, i) / 2**n for i in range(n + 1)]
    return min(1.0, sum(p for p in pmf if p <= pmf[b] * (1 + 1e-7)))


@given(
    st.lists(st.tuples(st.booleans(), st.booleans(), st.booleans(), st.booleans()), max_size=60),
    st.integers(0, 2**32 - 1),
)
@settings(max_examples=100, deadline=None)
def test_paired_comparison_against_counting_by_hand(pairs, seed):
    """Per episode: (reference succeeded, other succeeded, reference log complete, other
    log complete); episodes appear in a shuffled order, as logs are read."""
    rows = []
    for episode, (ref_ok, other_ok, ref_done, other_done) in enumerate(pairs):
        rows.append(("m", "reactive", episode, ref_done, ref_ok, ""))
        rows.append(("m", "full", episode, other_done, other_ok, ""))
    frame = _episodes(rows) if rows else _episodes([("m", "reactive", 0, True, True, "")])
    frame = frame.sample(frac=1.0, random_state=np.random.default_rng(seed).integers(2**31))
    table = paired_comparison(frame)
    if not rows:
        assert len(table) == 0
        return
    used = [(r, o) for r, o, rd, od in pairs if rd and od]
    if not (any(p[2] for p in pairs) and any(p[3] for p in pairs)):
        assert "full" not in set(table["method"])  # a method needs complete logs for a row
        return
    row = table.set_index("method").loc["full"]
    assert row["pairs"] == len(used)
    assert row["both"] == sum(r and o for r, o in used)
    assert row["reference_only"] == sum(r and not o for r, o in used)
    assert row["method_only"] == sum(o and not r for r, o in used)
    assert row["neither"] == sum(not r and not o for r, o in used)
    b, c = row["reference_only"], row["method_only"]
    assert row["p_value"] == pytest.approx(_brute_force_mcnemar(b, c), rel=1e-6)


def test_paired_comparison_rows_and_missing_reference():
    frame = _episodes(
        [
            ("a", "reactive", 0, True, True, ""),
            ("a", "zero", 0, True, False, ""),
            ("a", "full", 0, True, True, ""),
            ("b", "zero", 0, True, False, ""),  # no reactive on map b: no rows for it
        ]
    )
    table = paired_comparison(frame)
    assert tuple(table.columns) == PAIRED_COLUMNS
    assert list(zip(table["map"], table["method"], strict=True)) == [("a", "full"), ("a", "zero")]
    assert len(paired_comparison(frame, reference="random")) == 0
    with pytest.raises(RecordingError, match="lacks columns episode"):
        paired_comparison(frame.drop(columns=["episode"]))


def test_format_table_shows_the_interval_as_one_column_and_p_values():
    frame = _episodes([("a", "reactive", 0, True, True, ""), ("a", "zero", 0, True, False, "")])
    for column in ("road_m", "crosswalk_m", "grass_m", "violation_m", "collisions", "near_misses"):
        frame[column] = 0.0
    frame["min_vehicle_distance_m"] = math.nan
    text = format_table(table1(frame))
    assert "| success % | success 95% interval | road m |" in text
    assert "| a | zero | 1 | 0.0 | 0.0-79.3 |" in text
    paired = format_table(paired_comparison(frame))
    assert "| a | zero | reactive | 1 | 0 | 1 | 0 | 0 | 1.000 |" in paired


def test_waiting_columns_are_named_from_the_reason():
    assert waiting_column("red signal") == "waiting_red_signal_s"
    assert waiting_column("Signal about-to change!") == "waiting_signal_about_to_change_s"
    assert waiting_column("") == "waiting_unnamed_s"


def test_kerb_waits_average_complete_logged_episodes_with_zero_for_reasons_never_met():
    frame = _episodes(
        [
            ("a", "reactive", 0, True, True, ""),
            ("a", "reactive", 1, True, False, ""),
            ("a", "reactive", 2, False, pd.NA, ""),  # incomplete: left out
            ("a", "full", 0, True, True, ""),  # logged before waits were: left out
        ]
    )
    frame["waiting_s"] = [30.0, 10.0, 99.0, math.nan]
    frame["waiting_red_signal_s"] = [20.0, math.nan, 99.0, math.nan]
    frame["waiting_vehicle_approaching_s"] = [10.0, 10.0, math.nan, math.nan]
    table = kerb_wait_table(frame)
    assert list(table["method"]) == ["reactive"]
    row = table.iloc[0]
    assert row["n_episodes"] == 2
    assert row["waiting_s"] == pytest.approx(20.0)
    assert row["waiting_red_signal_s"] == pytest.approx(10.0)  # (20 + 0) / 2
    assert row["waiting_vehicle_approaching_s"] == pytest.approx(10.0)
    assert "| kerb wait s / ep | red signal s / ep | vehicle approaching s / ep |" in (
        format_table(table)
    )


def test_success_within_a_budget_counts_arrivals_by_then():
    from rcr_sumo.analysis.plots import success_within

    frame = _episodes(
        [
            ("a", "reactive", 0, True, True, ""),
            ("a", "reactive", 1, True, True, ""),
            ("a", "reactive", 2, True, False, ""),  # timed out at 600 s: never counts
            ("a", "reactive", 3, False, pd.NA, ""),  # incomplete: not an episode
        ]
    )
    frame["time_s"] = [120.0, 300.0, 600.0, 50.0]
    budgets = np.array([0.0, 119.9, 120.0, 299.0, 300.0, 600.0])
    share = success_within(frame, budgets)
    want = [sum(t <= b for t in (120.0, 300.0)) / 3 for b in budgets]
    assert share == pytest.approx(want)
