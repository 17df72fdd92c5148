"""``rcr-sumo analyze``: the table on stdout, CSVs and PNGs on request, problems on stderr."""

from __future__ import annotations

import os
import shutil

import pandas as pd
import pytest

from rcr_sumo.analysis.plots import figure7, map_for, trajectories
from rcr_sumo.analysis.tables import table1
from rcr_sumo.cli import EXIT_USER_ERROR, main
from tests.recording import logmaker

METHODS = ("zero", "reactive")


def _logs(folder, n=4):
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(n):
        logmaker.write_full_log(
            folder / f"ep{i}",
            # e0/e1 and e2/e3 run the same start/goal pair (episode 0 and 1) by two methods
            episode=logmaker.episode_info(f"e{i}", "grid", METHODS[i % 2], 7, episode=i // 2),
            result=logmaker.result_dict(success=i != 1, road_m=float(i)),
        )
    return folder


def test_analyze_prints_table1_and_writes_csvs_and_pngs(tmp_path, capsys):
    logs = _logs(tmp_path / "logs")
    code = main(
        ["analyze", str(logs), "--csv", str(tmp_path / "csv"), "--plots", str(tmp_path / "png")]
    )
    out, err = capsys.readouterr()
    assert code == 0, err
    assert err == ""
    header = "| map | method | n | success % | success 95% interval | road m | crosswalk m |"
    assert header in out
    # Wilson's interval of 2 of 2 and 1 of 2 (worked by hand)
    assert "| grid | zero | 2 | 100.0 | 34.2-100.0 | 1.00 | 2.00 | 0.00 | 3.00 |" in out
    assert "| grid | reactive | 2 | 50.0 | 9.5-90.5 | 2.00 | 2.00 | 0.00 | 4.00 |" in out
    assert "| map | method | logs | goal reached | time limit |" in out
    # pair 0: zero reached the goal, reactive not; pair 1: both did
    assert "| grid | zero | reactive | 2 | 1 | 0 | 1 | 0 | 1.000 |" in out
    assert "| map | method | n | kerb wait s / ep | red signal s / ep |" in out
    for name in ("episodes", "steps", "relaxations", "table1", "outcomes", "kerb_waits", "paired"):
        assert (tmp_path / "csv" / f"{name}.csv").is_file()
    episodes = pd.read_csv(tmp_path / "csv" / "episodes.csv")
    assert sorted(episodes["episode_id"]) == ["e0", "e1", "e2", "e3"]
    assert len(pd.read_csv(tmp_path / "csv" / "steps.csv")) == 4 * 20
    assert list(pd.read_csv(tmp_path / "csv" / "table1.csv")["method"]) == ["zero", "reactive"]
    for name in ("fig7-grid.png", "success-time-grid.png", "trajectories-grid.png"):
        png = tmp_path / "png" / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_over_successful_averages_the_successes_only(tmp_path, capsys):
    logs = _logs(tmp_path / "logs")
    assert main(["analyze", str(logs), "--over", "successful"]) == 0
    out = capsys.readouterr().out
    assert "| grid | reactive | 2 | 50.0 | 9.5-90.5 | 3.00 |" in out  # e3 alone (road 3)


def test_a_truncated_log_is_reported_and_the_rest_analysed(tmp_path, capsys):
    logs = _logs(tmp_path / "logs")
    cut = tmp_path / "cut.mcap"
    shutil.copy(logs / "ep0.mcap", cut)
    os.truncate(cut, cut.stat().st_size // 2)
    (tmp_path / "notes.mcap").write_text("not a log\n")
    code = main(["analyze", str(logs / "ep1.mcap"), str(logs / "ep2.mcap"), str(cut),
                 str(tmp_path / "notes.mcap")])  # fmt: skip
    out, err = capsys.readouterr()
    assert code == 0
    lines = err.splitlines()
    assert any(str(cut) in line and "incomplete" in line for line in lines), err
    assert any("notes.mcap" in line and "not an MCAP file" in line for line in lines), err
    assert all(line.startswith("warning: ") for line in lines)
    assert "| grid | zero | 1 | 100.0 | 20.7-100.0 | 2.00 |" in out  # ep2; the cut ep0 is none
    assert "| grid | reactive | 1 | 0.0 | 0.0-79.3 | 1.00 |" in out


@pytest.mark.parametrize("name", ["readme.txt", "fake.mcap"])
def test_a_folder_without_a_readable_log_is_one_line_and_exit_2(tmp_path, capsys, name):
    (tmp_path / name).write_text("hello\n")
    assert main(["analyze", str(tmp_path)]) == EXIT_USER_ERROR
    out, err = capsys.readouterr()
    assert out == ""
    assert len(err.strip().splitlines()) == 1
    assert err.startswith("rcr-sumo analyze: error: no readable episode logs")


def test_plots_without_the_net_draw_on_plain_axes(tmp_path):
    logs_dir = _logs(tmp_path / "logs", n=2)
    from rcr_sumo.analysis.load import load_logs

    logs = load_logs(logs_dir)
    episodes = logs.episodes.assign(map="atlantis")  # no such net anywhere
    steps = logs.steps
    assert map_for("atlantis") is None
    assert trajectories(steps, episodes, "atlantis", tmp_path / "t.png").stat().st_size > 5_000
    table = table1(episodes)
    assert figure7(table, "atlantis", tmp_path / "f.png").stat().st_size > 5_000
