"""Scenario files: every key validated, errors name the file and the key."""

from __future__ import annotations

import numpy as np
import pytest

from rcr_sumo.errors import ScenarioError
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.maps.street_grid import street_grid
from rcr_sumo.scenario import SIDEWALKS_ONLY, load_scenario, sample_start_goal
from tests.conftest import NETS_DIR

GOOD = f"""
[scenario]
net = "{NETS_DIR / "grid"}"
seed = 3
time_limit_s = 120
output = "results"

[traffic]
kind = "random"
period_s = 4

[agent]
start_xy_m = [10.0, 10.0]
goal_xy_m = [90.0, 10.0]

[sensor]
range_m = 25

[robot]
max_speed_mps = 1.2

[relaxation]
method = "reactive"
threshold_m = 10
"""


def _write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_good_scenario_loads_with_defaults(tmp_path):
    scenario = load_scenario(_write(tmp_path, GOOD))
    assert scenario.name == "s"
    assert scenario.net.name == "grid"
    assert scenario.seed == 3 and scenario.time_limit_s == 120.0
    assert scenario.output_dir == (tmp_path / "results").resolve()
    assert scenario.traffic.kind == "random" and scenario.traffic.random.period_s == 4.0
    assert scenario.traffic.random.seed == 3  # the scenario's seed unless traffic has its own
    assert scenario.task == SIDEWALKS_ONLY
    robot, sensor = scenario.navigator.dwa, scenario.navigator.sensor  # [robot], [sensor]
    assert robot.max_speed_mps == 1.2 and robot.dt_s == 0.1
    assert sensor.range_m == 25.0
    assert scenario.relaxation.method == "reactive"
    assert scenario.relaxation.weight == pytest.approx(3.887)


def _into(table: str, line: str) -> tuple[str, str]:
    """A change of GOOD: ``line`` added to its ``[table]``."""
    return f"[{table}]", f"[{table}]\n{line}"


def _before(table: str, text: str) -> tuple[str, str]:
    """A change of GOOD: ``text`` (another table) put before its ``[table]``."""
    return f"[{table}]", f"{text}\n[{table}]"


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (_into("sensor", "range = 3"), r"sensor\.range: unknown key; did you mean range_m"),
        (_before("agent", "[agnet]"), r"agnet: unknown table; did you mean agent\?"),
        (("seed = 3", 'seed = "three"'), r"scenario\.seed = \"three\": must be an integer$"),
        (("seed = 3", "seed = 3.0"), r"scenario\.seed = 3\.0: must be an integer$"),
        (("time_limit_s = 120", "time_limit_s = -5"), r"time_limit_s = -5: must be a positive"),
        (("period_s = 4", "period_s = true"), r"traffic\.period_s = true: must be a number$"),
        (('method = "reactive"', 'method = "magic"'), r"method = \"magic\": must be one of react"),
        (("threshold_m = 10", "threshold_m = -1"), r"threshold_m = -1: must be a number >= 0"),
        (('kind = "random"', 'kind = "rush-hour"'), r"traffic\.kind = \"rush-hour\": must be one"),
        (
            ("start_xy_m = [10.0, 10.0]", "start_xy_m = [10.0]"),
            r"agent\.start_xy_m = \[10\.0\]: must be \[x, y\]",
        ),
        (("goal_xy_m = [90.0, 10.0]", ""), r"agent needs start_xy_m and goal_xy_m"),
        (("max_speed_mps = 1.2", "max_speed_mps = 0"), r"max_speed_mps = 0: must be a positive"),
        (_before("relaxation", '[task]\nformula = "F goal & G !road)"'), r"task\.formula"),
        (_before("relaxation", '[task]\nformula = "G !road"'), r"mentions .*'goal'"),
        (_into("relaxation", 'commonsense = "nope.txt"'), r"relaxation\.commonsense"),
        (
            _into("relaxation", 'manhattan_axes = "diagonal"'),
            r"relaxation\.manhattan_axes = \"diagonal\": must be one of map, streets or an angle",
        ),
        (_into("relaxation", "manhattan_axes = true"), r"manhattan_axes = true: must"),
        (_into("relaxation", "manhattan_axes = inf"), r"manhattan_axes = inf: must"),
        (
            _into("relaxation", "manhattan_axes = 20\nmanhattan_angle_deg = 20"),
            r"manhattan_axes: give it or manhattan_angle_deg, not both",
        ),
        # every key of the table is known: the error lists them
        (_into("robot", "foo = 1"), r"robot\.foo: unknown key; known: max_speed_mps, "),
        (_into("robot", "speed_samples = 2.5"), r"speed_samples = 2\.5: must be an integer"),
        (_into("robot", "predict_time_s = 0.05"), r"predict_time_s = 0\.05: must be at lea"),
        (("start_xy_m = [10.0, 10.0]", "start_xy_m = [nan, 10.0]"), r"two finite numbers"),
        # a misspelt or invented proposition is true nowhere: G !raod forbade nothing
        (
            _before("relaxation", '[task]\nformula = "F goal & G(!raod & !lava)"'),
            r"task\.formula = .*: must be a formula of known propositions, not 'lava', 'raod': "
            r"the classes unknown, sidewalk, crosswalk, road, grass, building, .*task\.propositio",
        ),
        (
            _before("relaxation", '[task]\npropositions = ["F lava"]'),
            r"task\.propositions = \[\"F lava\"\]: must be a list of proposition names",
        ),
        (
            _before("relaxation", "[task]\npropositions = [1]"),
            r"task\.propositions = \[1\]: must be a list of strings",
        ),
        # vehicles are asked for within SUMO's range only (else the world refuses mid-run)
        (
            _before("robot", "[crossing]\nvehicle_range_m = 80"),
            r"crossing\.vehicle_range_m = 80\.0: must be at most sumo\.subscription_range_m",
        ),
        (
            _before("robot", "[sumo]\nsubscription_range_m = 25\nlane_change_hold_m = 0"),
            r"sumo\.subscription_range_m = 25\.0: must be at least 30",
        ),
        (_before("robot", "[sumo]\nlane_change_hold_m = 70"), r"within 0 and subscription_r"),
        (_into("robot", "[robot.extra]"), r"robot\.extra: unknown key"),
        (_before("sensor", "[agent.sample]\nseed = 1"), r"agent.sample, not both"),
    ],
)
def test_mistakes_name_the_file_and_key(tmp_path, change, message):
    old, new = change
    assert old in GOOD
    path = _write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(ScenarioError, match=message) as info:
        load_scenario(path)
    assert str(path.resolve()) in str(info.value) or str(path) in str(info.value)


@pytest.mark.parametrize(
    "formula", ["F goal & G !crosswalk_9375", "F goal & G !road_12_1", "F goal & G !lava"]
)
def test_task_names_regions_and_declared_propositions(tmp_path, formula):
    text = GOOD.replace(
        "[relaxation]", f'[task]\nformula = "{formula}"\npropositions = ["lava"]\n[relaxation]'
    )
    assert load_scenario(_write(tmp_path, text)).task == formula


def test_a_start_the_task_forbids_is_refused_on_the_map(tmp_path):
    semantic = _tiny_map()  # road at x >= 30
    on_road = GOOD.replace("start_xy_m = [10.0, 10.0]", "start_xy_m = [35.0, 10.0]")
    on_road = on_road.replace("goal_xy_m = [90.0, 10.0]", "goal_xy_m = [5.0, 30.0]")
    with pytest.raises(ScenarioError, match=r"\[35.0, 10.0\] is on road, which task\.formula"):
        load_scenario(_write(tmp_path, on_road), semantic)
    allowed = on_road.replace("[relaxation]", '[task]\nformula = "F goal & G !grass"\n[relaxation]')
    load_scenario(_write(tmp_path, allowed), semantic)  # the road is allowed: no error
    sampled = GOOD.replace(
        "start_xy_m = [10.0, 10.0]\ngoal_xy_m = [90.0, 10.0]", "[agent.sample]\nseed = 5"
    ).replace("[relaxation]", '[task]\nformula = "F goal & G !sidewalk"\n[relaxation]')
    with pytest.raises(ScenarioError, match=r"agent\.sample starts the agent on a sidewalk"):
        load_scenario(_write(tmp_path, sampled), semantic)


def test_unknown_net_and_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="scenario.net"):
        load_scenario(_write(tmp_path, GOOD.replace(str(NETS_DIR / "grid"), "nowhere")))
    with pytest.raises(ScenarioError, match="does not exist"):
        load_scenario(tmp_path / "missing.toml")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(_write(tmp_path, "[scenario\nnet = 1"))


def _tiny_map() -> SemanticMap:
    labels = np.full((40, 40), Label.SIDEWALK, dtype=np.uint8)
    labels[14:22, 14:22] = Label.BUILDING
    labels[:, 30:] = Label.ROAD
    return SemanticMap(labels, 1.0, (0.0, 0.0))


def test_start_in_a_building_or_goal_off_the_map(tmp_path):
    semantic = _tiny_map()
    inside = GOOD.replace("start_xy_m = [10.0, 10.0]", "start_xy_m = [18.0, 18.0]")
    with pytest.raises(
        ScenarioError, match=r"agent\.start_xy_m = \[18.0, 18.0\] is inside a building"
    ):
        load_scenario(_write(tmp_path, inside), semantic)
    off = GOOD.replace("goal_xy_m = [90.0, 10.0]", "goal_xy_m = [500.0, 10.0]")
    with pytest.raises(ScenarioError, match=r"agent\.goal_xy_m = \[500.0, 10.0\] is off the map"):
        load_scenario(_write(tmp_path, off), semantic)


def test_sampled_endpoints_are_on_sidewalks_and_reproducible(tmp_path):
    text = GOOD.replace(
        "start_xy_m = [10.0, 10.0]\ngoal_xy_m = [90.0, 10.0]",
        "[agent.sample]\nseed = 5\nmin_distance_m = 10\nmax_distance_m = 25",
    )
    scenario = load_scenario(_write(tmp_path, text))
    semantic = _tiny_map()
    first = [scenario.endpoints(semantic, episode) for episode in range(20)]
    again = [scenario.endpoints(semantic, episode) for episode in range(20)]
    assert first == again
    assert len(set(first)) > 10  # episodes differ
    for start, goal in first:
        assert semantic.label_at(*start) == Label.SIDEWALK
        assert semantic.label_at(*goal) == Label.SIDEWALK
        assert 10.0 <= np.hypot(goal[0] - start[0], goal[1] - start[1]) <= 25.0


def test_sampling_keeps_clearance_from_other_labels():
    semantic = _tiny_map()
    rng = np.random.default_rng(0)
    for _ in range(50):
        start, goal = sample_start_goal(semantic, rng, 1.0, 60.0, clearance_m=2.0)
        for x, y in (start, goal):
            around = semantic.label_at(
                np.array([x - 2, x + 2, x, x]), np.array([y, y, y - 2, y + 2])
            )
            assert (around == Label.SIDEWALK).all()


def test_an_edit_of_the_map_redraws_only_the_pairs_on_the_ground_it_changed():
    semantic = _tiny_map()
    edited_labels = semantic.labels.copy()
    edited_labels[2:6, 2:6] = Label.GRASS  # a lawn laid in one corner
    edited = semantic.with_labels(edited_labels)
    before = [
        sample_start_goal(semantic, np.random.default_rng([3, e]), 5.0, 20.0) for e in range(40)
    ]
    after = [sample_start_goal(edited, np.random.default_rng([3, e]), 5.0, 20.0) for e in range(40)]
    lawn = [x < 7.0 and y < 7.0 for pair in before for x, y in pair]
    assert 0 < sum(lawn) < 10  # some endpoints were drawn near the new lawn, most not
    near_lawn = np.array(lawn).reshape(-1, 2)
    for pair, moved, lawn_pair in zip(before, after, near_lawn, strict=True):
        if not lawn_pair.any():
            assert moved == pair  # drawn where nothing changed: the same pair
        else:
            for x, y in moved:
                assert edited.label_at(x, y) == Label.SIDEWALK


def test_sampled_pairs_are_joined_by_walkable_ground():
    # a pocket of sidewalk (x, y in [3, 12)) walled in by buildings: no walk joins it to
    # the rest, so no pair has an end in it
    labels = _tiny_map().labels.copy()
    labels[2:13, 2:13] = Label.BUILDING
    labels[3:12, 3:12] = Label.SIDEWALK
    semantic = SemanticMap(labels, 1.0, (0.0, 0.0))
    ends = [
        xy
        for e in range(60)
        for xy in sample_start_goal(semantic, np.random.default_rng([4, e]), 10.0, 30.0)
    ]
    assert not any(3 <= x < 12 and 3 <= y < 12 for x, y in ends)


def test_impossible_sampling_is_a_clear_error():
    semantic = _tiny_map()
    with pytest.raises(ScenarioError, match="no two sidewalk points"):
        sample_start_goal(semantic, np.random.default_rng(0), 500.0, 600.0, attempts=20)


@pytest.mark.parametrize(
    ("value", "angle_deg"), [(None, 0.0), ('"map"', 0.0), ("-21.5", -21.5), ("30", 30.0)]
)
def test_manhattan_axes_by_name_or_angle(tmp_path, value, angle_deg):
    text = (
        GOOD
        if value is None
        else GOOD.replace("[relaxation]", f"[relaxation]\nmanhattan_axes = {value}")
    )
    scenario = load_scenario(_write(tmp_path, text))
    assert scenario.relaxation.manhattan_angle_deg == angle_deg


def test_manhattan_axes_along_the_streets_of_the_net(tmp_path):
    downtown = GOOD.replace(str(NETS_DIR / "grid"), str(NETS_DIR / "downtown")).replace(
        "[relaxation]", '[relaxation]\nmanhattan_axes = "streets"'
    )
    scenario = load_scenario(_write(tmp_path, downtown))
    want = street_grid(scenario.net.net_path).angle_deg
    assert scenario.relaxation.manhattan_angle_deg == want and -25 < want < -18


@pytest.mark.parametrize(
    "path", sorted((NETS_DIR.parent / "scenarios").glob("*.toml")), ids=lambda p: p.name
)
def test_every_shipped_scenario_loads(path):
    scenario = load_scenario(path)
    assert scenario.net.net_path.is_file()
    assert scenario.output_dir.is_relative_to(NETS_DIR.parent)  # results stay in the checkout
