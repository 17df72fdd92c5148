"""The Python API (``import rcr_sumo``), a user's own policy in a real episode, and the
Foxglove layout against the log that episode wrote."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

import rcr_sumo
from rcr_sumo.errors import InputError, ScenarioError
from rcr_sumo.recording.reader import iter_messages, read_episode_log
from tests.conftest import NETS_DIR, REPO_ROOT
from tests.recording import logcheck

EXAMPLES = REPO_ROOT / "docs" / "examples"
LAYOUT = REPO_ROOT / "docs" / "foxglove" / "rcr-sumo.json"
POLICY = "nearest_crosswalk_policy:NearestCrosswalk"
START, GOAL = [40.0, 95.8], [125.0, 104.2]  # across a street of the grid town
ACROSS = {
    "scenario": {"net": str(NETS_DIR / "grid"), "seed": 1, "time_limit_s": 25},
    "traffic": {"kind": "random", "period_s": 4.0, "end_s": 600},
    "agent": {"start_xy_m": START, "goal_xy_m": GOAL},
    "sensor": {"range_m": 40},
    "task": {"formula": "F goal & G(!road & !crosswalk & !grass)"},
}


@pytest.fixture(scope="module")
def policy_episode(tmp_path_factory):
    """25 simulated seconds across the street, relaxed by the example policy, in a worker
    (which starts with this process's sys.path, so it imports the policy too)."""
    out = tmp_path_factory.mktemp("api")
    with pytest.MonkeyPatch.context() as patch:
        patch.syspath_prepend(str(EXAMPLES))
        scenario = rcr_sumo.make_scenario(ACROSS, folder=out, name="across")
        yield rcr_sumo.run(scenario, method=POLICY, output=out / "logs")


# --- the API without an episode -------------------------------------------------------------
def test_import_rcr_sumo_stays_light_and_names_the_api():
    code = (
        "import sys, rcr_sumo; heavy = {'pandas', 'scipy', 'libsumo', 'matplotlib'};"
        "print(sorted(heavy & set(sys.modules)));"
        "from rcr_sumo.analysis.load import load_logs; print(rcr_sumo.load_logs is load_logs)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.split("\n")[:2] == ["[]", "True"]
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        rcr_sumo.nothing  # noqa: B018


def test_settings_change_any_key_dotted_or_nested(tmp_path):
    scenario = rcr_sumo.make_scenario(ACROSS, folder=tmp_path, name="across")
    changed = rcr_sumo.with_settings(
        scenario, {"robot.max_speed_mps": 0.9, "relaxation": {"threshold_m": 4.0}}
    )
    assert changed.navigator.dwa.max_speed_mps == 0.9 and changed.relaxation.threshold_m == 4.0
    assert scenario.navigator.dwa.max_speed_mps == 1.4  # the original is left as it was
    assert changed.raw["robot"] == {"max_speed_mps": 0.9}  # what the log's metadata keeps
    # None removes a key: the fixed endpoints give way to sampled ones
    sampled = rcr_sumo.with_settings(
        scenario,
        {"agent.start_xy_m": None, "agent.goal_xy_m": None, "agent.sample.min_distance_m": 30},
    )
    assert sampled.start_xy_m is None and sampled.sampling.min_distance_m == 30


BAD_SETTINGS = [
    ({"robot.max_speed_mps": -1}, ScenarioError, r"^settings: .*robot\.max_speed_mps = -1: must"),
    ({"robot": {"top_speed": 2}}, ScenarioError, r"^settings: .*robot.*top_speed"),
    ({"scenario.seed.x": 1}, InputError, r"^settings: 'scenario\.seed\.x': scenario\.seed is a va"),
    ({"robot..x": 1}, InputError, r"^settings: 'robot\.\.x' is not a key"),
    ({"relaxation.method": "nosuch:X"}, ScenarioError, r"module 'nosuch' does not import"),
]


@pytest.mark.parametrize(("settings", "error", "message"), BAD_SETTINGS)
def test_a_bad_setting_is_one_line_before_any_episode(tmp_path, settings, error, message):
    scenario = rcr_sumo.make_scenario(ACROSS, folder=tmp_path, name="across")
    with pytest.raises(error, match=message) as raised:
        rcr_sumo.run(scenario, settings=settings, output=tmp_path / "out")
    assert "\n" not in str(raised.value)
    assert not (tmp_path / "out").exists()


# --- one episode with the example policy ----------------------------------------------------
@pytest.mark.sumo
@pytest.mark.slow
def test_a_users_policy_relaxes_in_a_real_episode_and_the_log_names_it(policy_episode):
    result = policy_episode
    assert not result.outcome.crashed, result.outcome.reason
    assert result.outcome.method == POLICY
    assert result.log_path.name == "across-nearest_crosswalk_policy.NearestCrosswalk-0000.mcap"
    log = read_episode_log(result.log_path)
    assert log.complete and log.episode["method"] == POLICY
    assert log.relaxations, "the task forbids every crosswalk: the policy must relax one"
    assert {d["method"] for d in log.relaxations} == {POLICY}
    for decision in log.relaxations:  # the policy made no scores: only its choice is listed
        (candidate,) = decision["candidates"]
        assert candidate["chosen"] and candidate["s_s"] is None
        assert candidate["label"] == "crosswalk"  # never grass or road
    assert list(result.decisions["region"]) == list(result.outcome.relaxed_regions)


@pytest.mark.sumo
@pytest.mark.slow
def test_the_result_holds_the_trajectory_of_the_log(policy_episode):
    steps = policy_episode.trajectory
    assert len(steps) == policy_episode.outcome.steps > 100
    assert steps["t_s"].is_monotonic_increasing
    first = steps.iloc[0]
    assert first["to_goal_m"] == pytest.approx(math.dist((first["x_m"], first["y_m"]), GOAL))
    assert steps["to_goal_m"].iloc[-1] < steps["to_goal_m"].iloc[0] - 10  # it got closer


@pytest.mark.sumo
@pytest.mark.slow
def test_every_message_of_an_episode_log_matches_its_embedded_schema(policy_episode):
    topics = logcheck.assert_messages_match_their_schemas(policy_episode.log_path)
    assert {"/agent/step", "/scene/vehicles", "/relaxation/decision", "/map/semantic"} <= topics


@pytest.mark.sumo
@pytest.mark.slow
def test_an_episode_runs_in_process_from_a_scenario_file_with_settings(tmp_path):
    path = tmp_path / "across.toml"
    path.write_text(
        f'[scenario]\nnet = "{NETS_DIR / "grid"}"\ntime_limit_s = 300\n[traffic]\nkind = "none"\n'
        f"[agent]\nstart_xy_m = {START}\ngoal_xy_m = {GOAL}\n"
    )
    result = rcr_sumo.run(
        path, method="zero", seed=5, settings={"scenario.time_limit_s": 3}, in_process=True
    )
    assert result.outcome.reason == "time limit 3 s" and result.outcome.seed == 5
    assert result.log_path.parent == tmp_path / "out" / "across"  # the file's own output
    assert len(result.trajectory) == result.outcome.steps == 30
    assert result.decisions.empty  # zero never relaxes


# --- the Foxglove layout --------------------------------------------------------------------
def _layout_panels(tree) -> list[str]:
    if isinstance(tree, str):
        return [tree]
    return _layout_panels(tree["first"]) + _layout_panels(tree["second"])


def _topic_paths(layout: dict) -> list[tuple[str, str]]:
    """(topic, field path or "") of everything the layout's panels show."""
    shown = []
    for panel_id, config in layout["configById"].items():
        kind = panel_id.split("!")[0]
        if kind == "3D":
            shown += [(topic, "") for topic in config["topics"]]
        elif kind == "RawMessages":
            topic, _, field = config["topicPath"].partition(".")
            shown.append((topic, field))
        else:  # Plot, StateTransitions: "/topic.field"
            for path in config["paths"]:
                topic, _, field = path["value"].partition(".")
                shown.append((topic, field))
    return shown


def test_the_layout_is_a_foxglove_layout_of_known_panels():
    layout = json.loads(LAYOUT.read_text())
    assert set(layout) >= {"configById", "layout", "globalVariables"}
    panels = _layout_panels(layout["layout"])
    assert sorted(panels) == sorted(layout["configById"])  # each panel placed once
    kinds = {panel.split("!")[0] for panel in panels}
    assert kinds == {"3D", "RawMessages", "Plot", "StateTransitions"}


@pytest.mark.sumo
@pytest.mark.slow
def test_the_layout_shows_topics_and_fields_the_log_has(policy_episode):
    layout = json.loads(LAYOUT.read_text())
    shown = _topic_paths(layout)
    topics = {topic for topic, _ in shown}
    messages = {topic: [] for topic in topics}
    for message in iter_messages(policy_episode.log_path, topics=topics):
        messages[message.topic].append(message.data)
    for topic, field in shown:
        assert messages[topic], f"the layout shows {topic}, which the log does not have"
        if field:
            values = [body[field] for body in messages[topic] if field in body]
            assert values, f"no {topic} message has {field!r}"
    plotted = [p["value"] for c in layout["configById"].values() for p in c.get("paths", [])]
    for path in plotted:
        topic, _, field = path.partition(".")
        if field != "label" and field != "waiting":
            assert all(isinstance(body[field], float) for body in messages[topic]), path
    assert "/agent/step.to_goal_m" in plotted and "/agent/step.speed_mps" in plotted


# --- the example script ---------------------------------------------------------------------
@pytest.mark.sumo
@pytest.mark.slow
def test_the_two_methods_example_runs_and_draws_both(tmp_path):
    script = EXAMPLES / "two_methods.py"
    done = subprocess.run(
        [sys.executable, str(script), str(tmp_path), "10"],  # 10 simulated seconds, not 200
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert "zero: time limit 10 s" in done.stdout and "reactive: time limit 10 s" in done.stdout
    picture = tmp_path / "two_methods.png"
    assert picture.stat().st_size > 20_000
    assert sorted(p.name for p in tmp_path.glob("*.mcap")) == [
        "two-methods-reactive-0000.mcap",
        "two-methods-zero-0000.mcap",
    ]
