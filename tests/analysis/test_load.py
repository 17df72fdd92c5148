"""load_logs: good logs become tables; bad ones become problems naming the file."""

from __future__ import annotations

import pytest

from rcr_sumo.analysis.load import STEP_COLUMNS, load_logs, result_outcome
from rcr_sumo.errors import RcrError, RecordingError
from rcr_sumo.recording.crash_note import write_crash_note
from rcr_sumo.recording.mcap_log import EpisodeRecorder
from rcr_sumo.recording.records import STEP_FIELDS, Outcome
from tests.conftest import TEST_DATA_DIR
from tests.recording import logmaker
from tests.recording.test_reader import write_foreign_mcap

# Written by rcr-sumo at f34dcab, before results named their outcome (tests/data/README.md).
OLD_LOG = TEST_DATA_DIR / "logs" / "f34dcab-no-plan.mcap"


def _good_logs(folder, n=3):
    for i in range(n):
        logmaker.write_full_log(
            folder / f"ep{i}",
            episode=logmaker.episode_info(f"e{i}", "grid", "reactive" if i % 2 else "zero", i),
            result=logmaker.result_dict(success=i != 1, road_m=float(i)),
        )


def test_a_folder_of_logs_becomes_tables(tmp_path):
    _good_logs(tmp_path)
    logs = load_logs(tmp_path)
    assert logs.problems == ()
    episodes = logs.episodes.sort_values("episode_id").reset_index(drop=True)
    assert list(episodes["episode_id"]) == ["e0", "e1", "e2"]
    assert list(episodes["method"]) == ["zero", "reactive", "zero"]
    assert list(episodes["seed"]) == [0, 1, 2]
    assert list(episodes["success"]) == [True, False, True]
    assert list(episodes["road_m"]) == [0.0, 1.0, 2.0]
    assert list(episodes["violation_m"]) == [2.0, 3.0, 4.0]  # road + crosswalk + grass
    assert list(episodes["outcome"]) == ["goal reached", "time limit", "goal reached"]
    assert episodes["complete"].all() and (episodes["n_steps"] == 20).all()
    # three of the 20 steps held at the kerb (logmaker): one for red, two for a vehicle
    assert list(episodes["waiting_s"]) == pytest.approx([0.3] * 3)
    assert list(episodes["waiting_red_signal_s"]) == pytest.approx([0.1] * 3)
    assert list(episodes["waiting_vehicle_approaching_s"]) == pytest.approx([0.2] * 3)
    # escapes on the crossing (logmaker): steps 9-11 (stepping back, then hurrying), 14
    assert list(episodes["escapes"]) == [2.0] * 3
    assert list(episodes["escapes_back"]) == [1.0] * 3
    for column in (
        "map",
        "reason",
        "time_s",
        "path_length_m",
        "crosswalk_m",
        "grass_m",
        "sidewalk_m",
        "relaxations",
        "collisions",
        "near_misses",
        "min_vehicle_distance_m",
        "file",
        "rcr_sumo_version",
    ):
        assert column in episodes.columns
    assert len(logs.steps) == 60
    assert set(logs.steps.columns) >= {
        "episode_id",
        "t_s",
        "x_m",
        "y_m",
        "yaw_rad",
        "v_mps",
        "omega_radps",
        "label",
    }
    assert len(logs.relaxations) == 3
    row = logs.relaxations.iloc[0]
    assert (row["region"], row["label"], row["n_candidates"]) == ("road_3", "road", 2)
    assert row["s_s"] == pytest.approx(3.7)
    assert len(logs.candidates) == 6 and logs.candidates["chosen"].sum() == 3
    assert len(logs.tasks) == 6 and len(logs.plans) == 6


def test_the_step_table_has_the_step_record_s_fields():
    assert STEP_COLUMNS == ("episode_id", *STEP_FIELDS)


def test_violations_are_the_metres_on_what_the_task_forbids(tmp_path):
    # a task that lets the agent walk roads and crosswalks but forbids grass
    result = logmaker.result_dict(road_m=7.0, crosswalk_m=2.0, grass_m=0.5)
    logmaker.write_full_log(tmp_path / "g", result={**result, "constrained_classes": ["grass"]})
    logmaker.write_full_log(
        tmp_path / "s",
        episode=logmaker.episode_info("e1"),
        result={**result, "constrained_classes": ["sidewalk", "road"]},
    )
    episodes = load_logs(tmp_path).episodes.set_index("episode_id")
    assert episodes.loc["e0", "violation_m"] == 0.5
    assert episodes.loc["e0", "constrained_classes"] == "grass"
    assert episodes.loc["e1", "violation_m"] == 16.5 + 7.0  # sidewalk + road
    assert episodes.loc["e0", "road_m"] == 7.0  # walked, just not forbidden


def test_a_log_written_before_outcomes_were_recorded_loads_with_its_outcome():
    logs = load_logs(OLD_LOG)
    assert logs.problems == ()
    row = logs.episodes.iloc[0]
    assert row["rcr_sumo_version"] == "0.1.0" and row["complete"]
    assert row["reason"].startswith("no_plan: ")
    assert row["outcome"] == Outcome.NO_PLAN.value  # from the reason's text
    # it named no constrained classes: the sidewalks-only task's, as the analysis then took
    assert row["constrained_classes"] == "road,crosswalk,grass"
    assert row["violation_m"] == pytest.approx(1.0 + 2.0 + 0.5)
    assert list(logs.steps.columns) == list(STEP_COLUMNS) and len(logs.steps) == 4


@pytest.mark.parametrize(
    "reason, outcome",
    [
        ("goal reached", Outcome.GOAL_REACHED),
        ("time limit 600 s", Outcome.TIME_LIMIT),
        ("collision with a vehicle", Outcome.COLLISION),
        ("no_plan: no accepting state is reachable from sidewalk_3", Outcome.NO_PLAN),
        ("violated: the run left the task's language at road_4", Outcome.TASK_VIOLATED),
        ("something new", None),
    ],
)
def test_the_outcome_of_an_old_result_is_read_from_its_reason(reason, outcome):
    assert result_outcome({"success": False, "reason": reason}) is outcome


def test_a_recorded_outcome_is_taken_as_it_is():
    assert result_outcome({"outcome": "collision", "reason": "goal reached"}) is Outcome.COLLISION
    assert result_outcome({"outcome": "beamed up", "reason": "goal reached"}) is None
    assert result_outcome({}) is None


def test_bad_files_are_problems_and_the_good_ones_still_load(tmp_path):
    _good_logs(tmp_path, 2)
    (tmp_path / "other.mcap").write_text("not a log at all\n")
    write_foreign_mcap(tmp_path / "foreign.mcap")
    (tmp_path / "notes.txt").write_text("ignored: not a log name\n")
    full = logmaker.write_full_log(
        tmp_path / "sub" / "cut",
        episode=logmaker.episode_info("cut"),
        n_steps=200,
        chunk_size_bytes=4096,
    )
    data = full.read_bytes()
    full.unlink()
    (tmp_path / "sub" / "cut.mcap.partial").write_bytes(data[: len(data) // 2])
    logs = load_logs([tmp_path])
    text = "\n".join(logs.problems)
    assert "other.mcap is not an MCAP file" in text
    assert "foreign.mcap is an MCAP file but not an rcr-sumo episode log" in text
    assert "cut.mcap.partial: incomplete log" in text
    assert "notes.txt" not in text
    episodes = logs.episodes.set_index("episode_id")
    assert sorted(episodes.index) == ["cut", "e0", "e1"]
    assert not episodes.loc["cut", "complete"]
    assert "no episode result" in episodes.loc["cut", "incomplete_reason"]
    assert episodes.loc["cut", "n_steps"] > 0
    assert (logs.steps["episode_id"] == "cut").sum() == episodes.loc["cut", "n_steps"]


def test_an_empty_folder_is_a_clear_error(tmp_path):
    with pytest.raises(RecordingError, match="no episode logs"):
        load_logs(tmp_path)
    with pytest.raises(RcrError, match="no such file or folder"):
        load_logs([tmp_path / "nowhere"])


def test_nothing_readable_is_an_error_naming_every_file(tmp_path):
    (tmp_path / "a.mcap").write_bytes(b"garbage")
    write_foreign_mcap(tmp_path / "b.mcap")
    with pytest.raises(RecordingError) as caught:
        load_logs(tmp_path)
    assert "a.mcap" in str(caught.value) and "b.mcap" in str(caught.value)


def test_a_mix_of_versions_is_reported(tmp_path):
    _good_logs(tmp_path, 2)
    logmaker.write_full_log(
        tmp_path / "new", episode=logmaker.episode_info("e9"), scenario={"scenario": {"format": 2}}
    )
    logs = load_logs(tmp_path)
    (problem,) = logs.problems
    assert "scenario schema versions" in problem and "new.mcap" in problem
    assert "1 (2 logs)" in problem and "2 (1 logs)" in problem
    assert len(logs.episodes) == 3  # the analysis still has them all


def test_a_duplicate_episode_keeps_the_complete_log(tmp_path):
    logmaker.write_full_log(tmp_path / "a", with_result=False)
    logmaker.write_full_log(tmp_path / "b")
    logs = load_logs(tmp_path)
    assert len(logs.episodes) == 1 and logs.episodes["complete"].all()
    assert logs.episodes["file"].iloc[0].endswith("b.mcap")
    assert any("a.mcap: duplicate of episode" in p for p in logs.problems)


def test_steps_can_be_left_out(tmp_path):
    _good_logs(tmp_path, 1)
    logs = load_logs(tmp_path / "ep0.mcap", steps=False)
    assert logs.steps.empty and len(logs.episodes) == 1


def test_a_crashed_episode_is_reported_with_the_reason_its_note_gives(tmp_path):
    _good_logs(tmp_path, n=1)
    rec = EpisodeRecorder(
        tmp_path / "cut", logmaker.SCENARIO, logmaker.episode_info("cut"), chunk_size_bytes=4096
    )
    logmaker.write_steps(rec, 100)  # and then the worker is killed: no close
    write_crash_note(rec.partial_path, "killed by SIGKILL")
    write_crash_note(tmp_path / "early.mcap", "exit code 1 before sending a result")  # no log
    logs = load_logs(tmp_path)
    row = logs.episodes.set_index("episode_id").loc["cut"]
    assert not row["complete"] and row["incomplete_reason"].startswith("crashed: killed by SIGKILL")
    assert any(
        "cut.mcap.partial: incomplete log: crashed: killed by SIGKILL" in line
        for line in logs.problems
    ), logs.problems
    assert any(
        "early.crash.json: crashed before its log began: exit code 1" in line
        for line in logs.problems
    ), logs.problems
    rec.close()
