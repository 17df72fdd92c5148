"""Table 1 on a hand-made set of episodes."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from rcr_sumo.analysis.tables import TABLE1_COLUMNS, format_table, table1


def _episodes() -> pd.DataFrame:
    rows = [
        # map, method, complete, success, road, crosswalk, grass, collisions, near, min dist
        ("village", "reactive", True, True, 10.0, 2.0, 4.0, 0, 1, 3.0),
        ("village", "reactive", True, False, 20.0, 0.0, 0.0, 1, 3, 0.5),
        ("village", "reactive", True, True, 0.0, 4.0, 2.0, 0, 0, 5.0),
        (
            "village",
            "reactive",
            False,
            pd.NA,
            math.nan,
            math.nan,
            math.nan,
            math.nan,
            math.nan,
            math.nan,
        ),
        ("village", "zero", True, False, 0.0, 0.0, 0.0, 0, 0, math.nan),
        ("village", "full", True, True, 30.0, 1.0, 8.0, 2, 4, 1.0),
        ("village", "full", True, True, 10.0, 3.0, 0.0, 0, 2, 2.0),
        ("downtown", "random", True, True, 5.0, 5.0, 0.0, 0, 1, 4.0),
    ]
    columns = [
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
    ]
    frame = pd.DataFrame(rows, columns=columns)
    frame["success"] = frame["success"].astype("boolean")
    # the sidewalks-only task: its violations are road + crosswalk + grass
    frame["violation_m"] = frame[["road_m", "crosswalk_m", "grass_m"]].sum(axis=1, min_count=3)
    return frame


def test_table1_by_hand():
    table = table1(_episodes())
    assert tuple(table.columns) == TABLE1_COLUMNS
    assert list(zip(table["map"], table["method"], strict=True)) == [
        ("downtown", "random"),
        ("village", "full"),
        ("village", "zero"),
        ("village", "reactive"),
    ]  # maps by name, methods in the paper's order
    reactive = table.set_index("method").loc["reactive"]
    assert reactive["n_episodes"] == 3 and reactive["incomplete_logs"] == 1
    assert reactive["success_pct"] == pytest.approx(200 / 3)
    assert reactive["road_m"] == pytest.approx(10.0)  # (10 + 20 + 0) / 3
    assert reactive["crosswalk_m"] == pytest.approx(2.0)
    assert reactive["grass_m"] == pytest.approx(2.0)
    assert reactive["total_m"] == pytest.approx(14.0)
    assert reactive["collisions_per_episode"] == pytest.approx(1 / 3)
    assert reactive["near_misses_per_episode"] == pytest.approx(4 / 3)
    assert reactive["min_vehicle_distance_median_m"] == pytest.approx(3.0)
    full = table.set_index("method").loc["full"]
    assert (full["success_pct"], full["road_m"], full["total_m"]) == (100.0, 20.0, 26.0)
    assert full["min_vehicle_distance_median_m"] == pytest.approx(1.5)
    zero = table.set_index("method").loc["zero"]
    assert zero["success_pct"] == 0.0 and math.isnan(zero["min_vehicle_distance_median_m"])


def test_table1_over_successful_episodes_only():
    reactive = table1(_episodes(), over="successful").set_index("method").loc["reactive"]
    assert reactive["road_m"] == pytest.approx(5.0)  # (10 + 0) / 2
    assert reactive["total_m"] == pytest.approx(11.0)
    assert reactive["n_episodes"] == 3  # success rate still over all complete episodes
    with pytest.raises(ValueError):
        table1(_episodes(), over="some")


def test_the_total_is_what_each_episode_s_task_forbids():
    episodes = _episodes()
    episodes["violation_m"] = episodes["grass_m"]  # tasks that forbid only grass
    reactive = table1(episodes).set_index("method").loc["reactive"]
    assert reactive["total_m"] == pytest.approx(2.0)  # (4 + 0 + 2) / 3, no road or crosswalk
    assert reactive["road_m"] == pytest.approx(10.0)  # walked all the same


def test_format_table_is_markdown():
    text = format_table(table1(_episodes()))
    lines = text.strip().splitlines()
    assert lines[0].startswith("| map | method | n | success % | success 95% interval | road m |")
    assert lines[1].startswith("|---|---|---:|")
    assert lines[2].startswith("| downtown | random | 1 | 100.0 | 20.7-100.0 | 5.00 | 5.00 |")
    zero = next(line for line in lines if "| zero |" in line)
    assert zero.split("|")[-3].strip() == "-"  # no vehicle ever seen: no median
    assert len(lines) == 6


def test_kerb_waiting_is_averaged_over_complete_episodes_and_optional():
    episodes = _episodes()
    before = table1(episodes).set_index("method")  # logs from before it was logged
    assert math.isnan(before.loc["reactive", "kerb_wait_s_per_episode"])
    episodes["waiting_s"] = [30.0, 90.0, 0.0, math.nan, 0.0, 5.0, 15.0, 2.0]
    table = table1(episodes).set_index("method")
    assert table.loc["reactive", "kerb_wait_s_per_episode"] == pytest.approx(40.0)
    assert table.loc["full", "kerb_wait_s_per_episode"] == pytest.approx(10.0)
    assert "| kerb wait s / ep |" in format_table(table1(episodes))
