"""``rcr-sumo analyze LOGS --figure6 PNG``: the methods on one pair, drawn and tabled."""

from __future__ import annotations

import pytest

from rcr_sumo.analysis.figure6 import (
    decision_table,
    draw_figure6,
    one_pair,
    relaxed_rectangles,
)
from rcr_sumo.analysis.load import load_logs
from rcr_sumo.cli import EXIT_USER_ERROR, main
from rcr_sumo.recording.mcap_log import EpisodeRecorder
from tests.recording import logmaker

START, GOAL = [10.0, -3.0], [30.0, -3.0]
# method -> (reached the goal, the regions it relaxed: (name, label, s_d, s_c, s_s))
RUNS = {
    "zero": (False, []),
    "full": (True, []),
    "random": (True, [("grass_2", "grass", None, None, None)]),
    "reactive": (True, [("crosswalk_1", "crosswalk", 0.8, 0.59, 3.7), ("grass_2", "grass",
                  0.9, 0.44, 3.94)]),  # fmt: skip
    "distance-only": (True, [("road_3", "road", 0.95, 0.2, 0.95)]),
    "commonsense-only": (False, []),
}
CENTRES = {"crosswalk_1": (14.0, -2.0), "grass_2": (20.0, -1.0), "road_3": (16.0, -2.5)}


def _decision(method: str, chosen: tuple, others: list[str]) -> dict:
    name, label, s_d, s_c, s_s = chosen
    candidates = [
        {"region": name, "label": label, "centre_xy_m": CENTRES[name], "s_d": s_d, "s_c": s_c,
         "s_s": s_s, "chosen": True},
    ] + [
        {"region": other, "label": other.split("_")[0], "centre_xy_m": CENTRES[other],
         "s_d": 0.5, "s_c": 0.2, "s_s": 2.1, "chosen": False}
        for other in others
    ]  # fmt: skip
    return {"method": method, "chosen_region": name, "d_robot_m": float("inf"),
            "d_min_m": 30.0, "candidates": candidates}  # fmt: skip


def _write(folder, method: str, episode_id: str, start=START) -> None:
    success, relaxed = RUNS[method]
    info = logmaker.episode_info(episode_id, "grid", method, 7, episode=0)
    info |= {"start_xy_m": start, "goal_xy_m": GOAL}
    with EpisodeRecorder(folder / episode_id, logmaker.SCENARIO, info) as rec:
        logmaker.write_steps(rec, 10)
        done = []
        for k, region in enumerate(relaxed):
            t_s = 0.5 if method == "reactive" else 0.5 + k  # reactive: two in one step
            others = [name for name in CENTRES if name != region[0] and name not in done]
            done.append(region[0])
            rec.relaxation(t_s, _decision(method, region, others))
            rec.relaxed_regions(
                t_s,
                [{"region": name, "label": label, "cells_xy_m": [CENTRES[name]],
                  "cell_size_m": 0.5} for name, label, *_ in relaxed[: k + 1]],
            )  # fmt: skip
        result = logmaker.result_dict(success=success, relaxations=len(relaxed))
        rec.result(1.0, result)


def _pair_logs(folder):
    folder.mkdir(parents=True, exist_ok=True)
    for i, method in enumerate(RUNS):
        _write(folder, method, f"e{i}")
    return folder


def test_figure6_prints_each_methods_decisions_and_writes_the_picture(tmp_path, capsys):
    logs = _pair_logs(tmp_path / "logs")
    png = tmp_path / "fig" / "fig6-grid.png"
    code = main(["analyze", str(logs), "--figure6", str(png)])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"wrote {png}" in out
    # one row per method, in the paper's order, with what it relaxed in order
    rows = [line for line in out.splitlines() if "| 1.5 | 2.0 | 0.0 |" in line]
    assert [row.split(" | ")[0] for row in rows] == [
        f"| {m}" for m in ("random", "full", "zero", "reactive", "distance-only",
                           "commonsense-only")
    ]  # fmt: skip
    reactive = "| reactive | goal reached | 12.5 | 20.0 | 1.5 | 2.0 | 0.0 | 2 | crosswalk, grass |"
    assert reactive in out
    assert "| zero | time limit | 12.5 | 20.0 | 1.5 | 2.0 | 0.0 | 0 | nothing |" in out
    # one row per decision: the region chosen, its scores, the candidates it beat, the trigger
    assert (
        "| reactive | 0.5 | crosswalk_1 | crosswalk | 0.800 | 0.590 | 3.700 | "
        "1 crosswalk, 1 grass, 1 road | - | 30.0 |" in out  # no plan: no d_robot
    )
    # the second decision of the same step: its own candidates (crosswalk_1 is relaxed)
    assert "| reactive | 0.5 | grass_2 | grass | 0.900 | 0.440 | 3.940 | 1 grass, 1 road |" in out
    assert "| distance-only | 0.5 | road_3 | road | 0.950 | 0.200 | 0.950 |" in out
    assert "| random | 0.5 | grass_2 | grass | - | - | - |" in out  # no scores: drawn by lot


def test_the_figure_draws_every_method_and_its_relaxed_regions(tmp_path):
    logs = load_logs(_pair_logs(tmp_path / "logs"))
    fig = draw_figure6(logs)
    try:
        (a, b) = fig.axes
        legend = [[t.get_text() for t in ax.get_legend().get_texts()] for ax in (a, b)]
        assert legend[0] == [
            "zero: time limit, 0 relaxed",
            "full: goal reached, 0 relaxed",
            "random: goal reached, 1 relaxed",
            "reactive: goal reached, 2 relaxed",
            "start",
            "goal",
        ]
        assert legend[1][:3] == [
            "distance-only: goal reached, 1 relaxed",
            "commonsense-only: time limit, 0 relaxed",
            "reactive: goal reached, 2 relaxed",
        ]
        # the relaxed regions, one patch collection per method that relaxed any
        assert len(a.collections) == 2 and len(b.collections) == 2
        assert [len(c.get_paths()) for c in a.collections] == [1, 2]  # random, reactive
    finally:
        fig.clf()
    reactive = next(f for f, m in zip(logs.episodes["file"], logs.episodes["method"],
                                      strict=True) if m == "reactive")  # fmt: skip
    regions = relaxed_rectangles(reactive)
    assert [(name, label) for name, label, _ in regions] == [
        ("crosswalk_1", "crosswalk"),
        ("grass_2", "grass"),
    ]
    assert regions[0][2].tolist() == [[14.0, -2.0, 0.5, 0.5]]  # one cell: x, y, width, height


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        ("other pair", "--figure6: the logs hold 2 start/goal pairs (grid (10.0, -3.0) -> "
                       "(30.0, -3.0); grid (50.0, -3.0) -> (30.0, -3.0)); give the logs of one "
                       "pair"),
        ("same method", "--figure6: more than one log of reactive on this pair; give one log "
                        "per method"),
    ],
)  # fmt: skip
def test_logs_of_more_than_one_pair_or_run_are_one_line(tmp_path, capsys, extra, message):
    logs = _pair_logs(tmp_path / "logs")
    if extra == "other pair":
        _write(logs, "reactive", "e9", start=[50.0, -3.0])
    else:
        _write(logs, "reactive", "e9")
    png = tmp_path / "fig6.png"
    assert main(["analyze", str(logs), "--figure6", str(png)]) == EXIT_USER_ERROR
    out, err = capsys.readouterr()
    assert out == ""  # refused before any table
    assert err == f"rcr-sumo analyze: error: {message}\n"
    assert not png.exists()


def test_a_folder_for_the_picture_is_refused_before_reading(tmp_path, capsys):
    assert main(["analyze", str(tmp_path / "nothing"), "--figure6", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err == f"rcr-sumo analyze: error: --figure6 {tmp_path}: is a folder, not a file name\n"


def test_a_long_list_of_decisions_is_folded_into_one_row_per_method(tmp_path):
    logs = load_logs(_pair_logs(tmp_path / "logs"))
    table = decision_table(one_pair(logs), logs.relaxations, logs.candidates, max_per_method=1)
    reactive = table[table["method"] == "reactive"]
    assert list(reactive["relaxed"]) == ["crosswalk_1", "... 1 more, until 0.5 s"]
    assert list(reactive["label"]) == ["crosswalk", "1 grass"]
    assert list(table["method"]) == ["random", "reactive", "reactive", "distance-only"]
