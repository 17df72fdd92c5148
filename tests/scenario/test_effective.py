"""The effective configuration: printed by ``run --print-config``, kept in every log, and
loaded back to the same configuration."""

from __future__ import annotations

import dataclasses

import pytest
import tomllib

from rcr_sumo.cli import main
from rcr_sumo.evaluation.episode import EpisodeRequest, run_episode
from rcr_sumo.recording.reader import read_episode_log
from rcr_sumo.scenario import TABLES, config_toml, effective_config, load_scenario
from rcr_sumo.scenario.toml_text import dumps
from tests.conftest import NETS_DIR, REPO_ROOT

SHIPPED = sorted((REPO_ROOT / "scenarios").glob("*.toml"))
# What a scenario holds besides its file's path and text: all must survive the round trip.
SETTINGS = [f.name for f in dataclasses.fields(load_scenario(SHIPPED[0])) if f.name not in (
    "path", "raw"
)]


def _printed(capsys, *argv) -> str:
    capsys.readouterr()
    assert main(["run", *map(str, argv), "--print-config"]) == 0
    captured = capsys.readouterr()
    assert not captured.err
    return captured.out


def _same_settings(first, second) -> None:
    for name in SETTINGS:
        assert getattr(first, name) == getattr(second, name), name
    assert effective_config(first) == effective_config(second)


@pytest.mark.parametrize("path", SHIPPED, ids=lambda path: path.stem)
def test_a_printed_configuration_loads_back_to_the_same(tmp_path, capsys, path):
    text = _printed(capsys, path)
    saved = tmp_path / "elsewhere" / "saved.toml"  # another folder: paths must not move
    saved.parent.mkdir()
    saved.write_text(text)
    original, loaded = load_scenario(path), load_scenario(saved)
    _same_settings(original, loaded)
    again = _printed(capsys, saved)
    assert again.splitlines()[1:] == text.splitlines()[1:]  # the first line names the file


def test_every_table_and_key_is_printed(capsys):
    printed = tomllib.loads(_printed(capsys, REPO_ROOT / "scenarios" / "downtown.toml"))
    for spec in TABLES:
        table = printed
        for part in spec.name.split("."):
            table = table[part]
        keys = {key for key, value in table.items() if not isinstance(value, dict)}
        optional = {key for key in spec.keys if spec.optional(key)}
        assert set(spec.keys) - optional <= keys <= set(spec.keys) | set(spec.extra_keys)


def test_the_command_lines_overrides_are_printed(tmp_path, capsys):
    path = REPO_ROOT / "scenarios" / "grid-cross.toml"
    printed = tomllib.loads(_printed(capsys, path, "--method", "zero", "--output", tmp_path))
    assert printed["relaxation"]["method"] == "zero"
    assert printed["scenario"]["output"] == str(tmp_path.resolve())
    assert tomllib.loads(_printed(capsys, path))["relaxation"]["method"] == "reactive"


def test_other_kinds_of_settings_round_trip(tmp_path):
    """Route files, fixed points, declared propositions, the crossover instead of the
    weight, a Numberbatch file, the street grid's angle, lists of SUMO arguments."""
    (tmp_path / "a.rou.xml").write_text("<routes/>")
    vectors = tmp_path / "vectors.txt"
    words = ("sidewalk", "road", "crosswalk", "grass")
    vectors.write_text("".join(f"{w} {i + 1} 0.5 {i}\n" for i, w in enumerate(words)))
    document = {
        "scenario": {"net": str(NETS_DIR / "grid"), "name": "other", "output": "out"},
        "traffic": {"kind": "routes", "route_files": ["a.rou.xml"]},
        "agent": {"start_xy_m": [40.0, 95.8], "goal_xy_m": [125.0, 104.2]},
        "task": {"formula": "F goal & G !lava", "propositions": ["lava"]},
        "relaxation": {
            "grass_over_crosswalk_m": 30,
            "commonsense": "vectors.txt",
            "manhattan_axes": "streets",
        },
        "sumo": {"extra_args": ["--fcd-output", "fcd.xml"], "lane_change_hold_m": 0},
        "crossing": {"enabled": False, "vehicle_range_m": 100.0},
    }
    path = tmp_path / "other.toml"
    path.write_text(dumps(document))
    scenario = load_scenario(path)
    saved = tmp_path / "elsewhere.toml"
    saved.write_text(config_toml(scenario))
    loaded = load_scenario(saved)
    for name in set(SETTINGS) - {"relaxation"}:  # word vectors are arrays: compared below
        assert getattr(scenario, name) == getattr(loaded, name), name
    assert effective_config(scenario) == effective_config(loaded)
    assert loaded.relaxation.commonsense.score("grass") == scenario.relaxation.commonsense.score(
        "grass"
    )
    assert loaded.relaxation.weight is None and loaded.relaxation.grass_over_crosswalk_m == 30.0
    assert loaded.relaxation.manhattan_angle_deg != 0.0  # the grid's streets, as a number
    assert loaded.traffic.files.route_paths == ((tmp_path / "a.rou.xml").resolve(),)


@pytest.mark.sumo
@pytest.mark.slow
def test_a_log_keeps_the_configuration_its_episode_used(tmp_path):
    fcd = tmp_path / "fcd.xml"
    document = {
        "scenario": {
            "net": str(NETS_DIR / "grid"),
            "name": "kept",
            "time_limit_s": 3,
            "output": "out",
        },
        "traffic": {"kind": "random", "period_s": 4.0, "end_s": 100},
        "agent": {"start_xy_m": [20.0, 95.8], "goal_xy_m": [80.0, 95.8]},
        "sumo": {"extra_args": ["--fcd-output", str(fcd)]},
        "safety": {"near_miss_margin_m": 2.5},
    }
    path = tmp_path / "kept.toml"
    path.write_text(dumps(document))
    request = EpisodeRequest(str(path), method="zero", output_dir=str(tmp_path / "logs"))
    outcome = run_episode(request)
    recorded = read_episode_log(outcome.log_path).scenario
    used = load_scenario(path).overridden("zero", tmp_path / "logs")
    assert recorded["config"] == effective_config(used)
    assert recorded["config"]["safety"]["near_miss_margin_m"] == 2.5
    assert recorded["content"] == document  # the file as written, too
    assert "<timestep" in fcd.read_text()  # SUMO's own output, asked for in the scenario
