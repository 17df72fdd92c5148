"""An episode's neighbourhood: the area rule, area maps against the whole map, the caches
per area, sampling without the whole map, and the edge of the area ending an episode."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rcr_sumo.errors import ConfigError, MapError, ScenarioError
from rcr_sumo.evaluation.episode import CommandReplay, _EpisodeLoop
from rcr_sumo.ltl import parse
from rcr_sumo.maps import town as town_module
from rcr_sumo.maps.area import AREA_SNAP_M, AreaConfig, at_open_edge, episode_area, net_box
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.maps.town import TownMap
from rcr_sumo.relaxation.config import RelaxationConfig
from rcr_sumo.relaxation.policies import RelaxationPolicy
from rcr_sumo.scenario import load_scenario
from rcr_sumo.scenario.model import sample_start_goal_in_town
from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.kinematic import KinematicWorld
from rcr_sumo.sim.safety import SafetyConfig, check_safety
from tests.conftest import shipped_net_files

REPO = Path(__file__).resolve().parents[2]

# Areas small enough that the 321 m grid town is mapped by part, not whole.
BY_AREA = AreaConfig(whole_town_max_km2=0.0, margin_factor=0.5, min_margin_m=40.0)


def test_the_area_is_the_pairs_box_widened_by_the_larger_margin_and_snapped():
    config = AreaConfig(margin_factor=1.0, min_margin_m=300.0)
    # 100 m apart: the floor (300 m) wins
    assert episode_area((1010.0, 1020.0), (1110.0, 1020.0), config) == (700, 700, 1450, 1350)
    # 500 m apart: the multiple of the distance (500 m) wins
    area = episode_area((1000.0, 1000.0), (1300.0, 1400.0), config)
    assert area == (500, 500, 1800, 1900)
    assert all(v % AREA_SNAP_M == 0 for v in area)
    with pytest.raises(ConfigError):
        AreaConfig(min_margin_m=0.0)


def test_only_a_side_where_the_town_goes_on_is_a_way_out():
    town, area = (0.0, 0.0, 1000.0, 1000.0), (0.0, 200.0, 500.0, 1000.0)
    assert at_open_edge(499.0, 600.0, area, town, 2.0)  # east: the town goes on
    assert at_open_edge(100.0, 201.0, area, town, 2.0)  # south: likewise
    assert not at_open_edge(1.0, 600.0, area, town, 2.0)  # west: the town's own edge
    assert not at_open_edge(250.0, 600.0, area, town, 2.0)


def test_a_small_town_is_mapped_whole_and_its_box_read_from_the_header(tmp_path):
    grid = shipped_net_files("grid")
    box = net_box(grid.net_path)
    assert 250 < box[2] - box[0] < 400 and 250 < box[3] - box[1] < 400
    whole = TownMap(grid, 1.0, AreaConfig(), tmp_path)
    assert whole.whole
    assert whole.episode_map((50.0, 50.0), (60.0, 50.0)).shape == whole.whole_map().shape
    # an area that would cover the whole town is the whole town's map
    covering = AreaConfig(whole_town_max_km2=0.0, min_margin_m=1000.0)
    big = TownMap(grid, 1.0, covering, tmp_path)
    assert not big.whole
    assert "area_m" not in big.episode_map((150.0, 150.0), (160.0, 150.0)).metadata


def test_an_area_map_is_the_whole_map_cut_to_the_area(tmp_path):
    grid = shipped_net_files("grid")
    town = TownMap(grid, 0.5, BY_AREA, tmp_path)
    whole = town.whole_map()
    part = town.episode_map((120.0, 130.0), (180.0, 160.0))
    area = part.metadata["area_m"]
    assert area == list(episode_area((120.0, 130.0), (180.0, 160.0), BY_AREA))
    assert part.shape[0] * part.shape[1] < whole.shape[0] * whole.shape[1] / 2
    col0 = round((part.origin_xy_m[0] - whole.origin_xy_m[0]) / 0.5)
    row0 = round((part.origin_xy_m[1] - whole.origin_xy_m[1]) / 0.5)
    rows, cols = part.shape
    window = (slice(row0, row0 + rows), slice(col0, col0 + cols))
    np.testing.assert_array_equal(part.labels, whole.labels[window])
    # the same map element under every cell (numbered in each map's own order)
    names_part = np.array([*part.metadata["segment_ids"], "none"])[part.segments]
    names_whole = np.array([*whole.metadata["segment_ids"], "none"])[whole.segments[window]]
    np.testing.assert_array_equal(names_part, names_whole)
    # and against the geometry: every crossing inside the area is crosswalk at its centre
    crossings = [e for e in town.elements() if e.label is Label.CROSSWALK]
    inside = [
        e.geometry.representative_point() for e in crossings
        if area[0] + 2 < e.geometry.centroid.x < area[2] - 2
        and area[1] + 2 < e.geometry.centroid.y < area[3] - 2
    ]
    assert inside
    assert all(part.label_at(p.x, p.y) == Label.CROSSWALK for p in inside)


def test_a_second_episode_in_the_area_reads_no_net_and_rasterises_nothing(tmp_path, monkeypatch):
    grid = shipped_net_files("grid")
    first = TownMap(grid, 0.5, BY_AREA, tmp_path).episode_map((120.0, 130.0), (180.0, 160.0))

    def forbidden(*args, **kwargs):
        raise AssertionError("built again, not read from the cache")

    monkeypatch.setattr(town_module, "load_elements", forbidden)
    monkeypatch.setattr(town_module, "rasterise_elements", forbidden)
    again = TownMap(grid, 0.5, BY_AREA, tmp_path).episode_map((121.0, 129.0), (179.0, 159.0))
    np.testing.assert_array_equal(first.labels, again.labels)
    # another area is rasterised (from the cached elements, still without the net)
    monkeypatch.undo()
    monkeypatch.setattr(town_module, "load_elements", forbidden)
    other = TownMap(grid, 0.5, BY_AREA, tmp_path).episode_map((20.0, 20.0), (60.0, 40.0))
    assert other.metadata["area_m"] != first.metadata["area_m"]


def test_sampling_in_a_town_draws_placeable_pairs_in_range_by_seed(tmp_path):
    town = TownMap(shipped_net_files("grid"), 0.5, BY_AREA, tmp_path)
    whole = town.whole_map()
    pairs = [
        sample_start_goal_in_town(town, np.random.default_rng([7, episode]), 60.0, 120.0)
        for episode in range(4)
    ]
    assert pairs == [
        sample_start_goal_in_town(town, np.random.default_rng([7, episode]), 60.0, 120.0)
        for episode in range(4)
    ]
    assert len(set(pairs)) == 4
    for start, goal in pairs:
        assert 60.0 <= math.dist(start, goal) <= 120.0
        for x, y in (start, goal):  # sidewalk all around the robot's disc (0.3 m)
            for dx, dy in ((0.3, 0), (-0.3, 0), (0, 0.3), (0, -0.3), (0, 0)):
                assert whole.label_at(x + dx, y + dy) == Label.SIDEWALK


class _StepWorld(KinematicWorld):
    """The kinematic stand-in with what the episode loop asks of a world beyond ``World``."""

    dt_s = 0.1
    step_timings_s = {"sumo_step": 0.0}

    def safety_report(self, near_miss_margin_m: float):
        pose = self.agent_pose()
        return check_safety(pose.x_m, pose.y_m, self.nearby_obstacles(50.0), SafetyConfig())


def test_an_agent_at_the_edge_of_its_area_ends_the_episode_with_that_reason():
    # An open field, 100 x 60 m; the episode's area is its western 50 m (the town goes on).
    labels = np.full((60, 100), Label.SIDEWALK, np.uint8)
    town_m, area_m = [0.0, 0.0, 100.0, 60.0], [0.0, 0.0, 50.0, 60.0]
    part = SemanticMap(labels[:, :50], 1.0, (0.0, 0.0), {"area_m": area_m, "town_m": town_m})
    world = _StepWorld(part, Pose(40.0, 30.0, 0.0))
    task = parse("F goal & G !road")
    policy = RelaxationPolicy(RelaxationConfig(), task, 50.0)
    walk_east = CommandReplay(world, task, [(1.0, 0.0)] * 200)
    loop = _EpisodeLoop(world, walk_east, policy, part, None, (45.0, 50.0), SafetyConfig())
    result = loop.run(60.0, None)
    assert str(result["outcome"]) == "no plan"
    assert result["reason"].startswith("left its area")
    assert "x 0..50, y 0..60" in result["reason"]
    assert 47.5 < world.agent_pose().x_m < 48.5  # stopped 2 m short of the edge
    # the same walk west ends at the town's own edge only by the time limit
    world = _StepWorld(part, Pose(10.0, 30.0, math.pi))
    walk_west = CommandReplay(world, task, [(1.0, 0.0)] * 20)
    loop = _EpisodeLoop(world, walk_west, policy, part, None, (45.0, 50.0), SafetyConfig())
    assert str(loop.run(5.0, None)["outcome"]) == "time limit"


def _grid_by_area(tmp_path, agent: str) -> Path:
    """grid-cross with its endpoints replaced and the grid town mapped by area."""
    text = (REPO / "scenarios" / "grid-cross.toml").read_text()
    text = text.replace('net = "../nets/grid"', f'net = "{REPO / "nets" / "grid"}"')
    text = text.replace("[agent]\nstart_xy_m = [40.0, 95.8]\ngoal_xy_m = [125.0, 104.2]", agent)
    text += "\n[area]\nwhole_town_max_km2 = 0\nmargin_factor = 0.5\nmin_margin_m = 40\n"
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_a_scenario_in_a_town_mapped_by_area_checks_and_maps_its_episodes(tmp_path):
    sampled = "[agent.sample]\nseed = 3\nmin_distance_m = 60\nmax_distance_m = 100"
    scenario = load_scenario(_grid_by_area(tmp_path, sampled))
    semantic = scenario.check_on_map(episodes=(0, 1), cache_dir=tmp_path / "cache")
    assert "area_m" in semantic.metadata
    again, start, goal = scenario.episode_map(scenario.town_map(tmp_path / "cache"), 0)
    assert again.metadata["area_m"] == semantic.metadata["area_m"]
    assert 60 <= math.dist(start, goal) <= 100
    off = "[agent]\nstart_xy_m = [40.0, 95.8]\ngoal_xy_m = [900.0, 104.2]"
    scenario = load_scenario(_grid_by_area(tmp_path, off))
    with pytest.raises(ScenarioError, match=r"agent.goal_xy_m = \[900.0, 104.2\] is off the map"):
        scenario.check_on_map(cache_dir=tmp_path / "cache")


def test_an_area_of_more_cells_than_an_episode_maps_is_refused(tmp_path, monkeypatch):
    town = TownMap(shipped_net_files("grid"), 0.5, BY_AREA, tmp_path)
    monkeypatch.setattr(town_module, "MAX_AREA_CELLS", 10_000)
    with pytest.raises(MapError, match="million an episode maps: place start and goal nearer"):
        town.episode_map((120.0, 130.0), (180.0, 160.0))
