"""The semantic sensor and the agent's growing map."""

import numpy as np
import pytest

from rcr_sumo.errors import ConfigError
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.perception import SemanticLidar, SensorConfig
from tests.sim.towns import street_town


def test_sensor_reveals_a_disc_of_its_range():
    truth = street_town()
    lidar = SemanticLidar(truth, SensorConfig(range_m=5.0))
    observation = lidar.observe(Pose(30.0, 20.0, 0.0))
    known = lidar.agent_map.known
    xs, ys = truth.cell_centre(*np.nonzero(known))
    assert np.all(np.hypot(xs - 30.0, ys - 20.0) <= 5.0)
    assert known.sum() == pytest.approx(np.pi * 25 / 0.25, rel=0.05)
    seen = lidar.agent_map.semantic_map
    assert np.array_equal(seen.labels[known], truth.labels[known])
    assert np.all(seen.labels[~known] == Label.UNKNOWN)
    assert observation.newly_seen.sum() == known.sum()
    assert not lidar.observe(Pose(30.0, 20.0, 0.0)).newly_seen.any()  # nothing new


def test_map_version_counts_changes_only():
    lidar = SemanticLidar(street_town(), SensorConfig(range_m=5.0))
    lidar.observe(Pose(30.0, 20.0, 0.0))
    version = lidar.agent_map.version
    lidar.observe(Pose(30.0, 20.0, 0.0))
    assert lidar.agent_map.version == version
    lidar.observe(Pose(40.0, 20.0, 0.0))
    assert lidar.agent_map.version == version + 1


def test_full_mode_reveals_everything():
    truth = street_town()
    lidar = SemanticLidar(truth, SensorConfig(full=True))
    lidar.observe(Pose(1.0, 1.0, 0.0))
    assert lidar.agent_map.known.all()
    assert np.array_equal(lidar.agent_map.semantic_map.labels, truth.labels)
    assert np.array_equal(lidar.agent_map.semantic_map.segments, truth.segments)


def test_line_of_sight_hides_cells_behind_buildings():
    labels = np.full((40, 40), Label.SIDEWALK, np.uint8)
    labels[:, 20:22] = Label.BUILDING  # a wall at x = 10 m
    truth = SemanticMap(labels, 0.5, (0.0, 0.0))
    lidar = SemanticLidar(truth, SensorConfig(range_m=8.0, line_of_sight=True))
    lidar.observe(Pose(7.0, 10.0, 0.0))
    known = lidar.agent_map.known
    assert known[20, 19] and known[20, 20]  # up to and including the wall
    assert not known[20, 26]  # behind it


def test_sensor_range_is_validated():
    with pytest.raises(ConfigError, match="SensorConfig.range_m = 0.0"):
        SensorConfig(range_m=0.0)


@pytest.mark.parametrize("prior", ["buildings", "metric"])
def test_a_prior_map_tells_where_there_is_no_walkable_ground_and_nothing_else(prior):
    labels = np.full((40, 60), Label.SIDEWALK, np.uint8)
    labels[:, 50:] = Label.BUILDING
    labels[30:, :20] = Label.UNKNOWN  # nothing walkable there (a fenced yard, say)
    labels[10:14, :] = Label.ROAD
    labels[0:4, 0:10] = Label.GRASS
    truth = SemanticMap(labels, 0.5, (0.0, 0.0))
    lidar = SemanticLidar(truth, SensorConfig(range_m=3.0, prior=prior))
    first = lidar.observe(Pose(15.0, 10.0, 0.0))
    known = lidar.agent_map.known
    xs, ys = truth.cell_centre(*np.indices(labels.shape))
    disc = np.hypot(xs - 15.0, ys - 10.0) <= 3.0
    told = labels == Label.BUILDING
    if prior == "metric":
        told |= labels == Label.UNKNOWN
    assert np.array_equal(known, told | disc)  # the prior and the sensor's disc, nothing more
    assert np.array_equal(first.newly_seen, told | disc)
    seen = lidar.agent_map.semantic_map.labels
    assert np.array_equal(seen[known], labels[known])
    # the walkable ground's class is left to be sensed: roads and grass far away unknown
    assert not known[(labels == Label.ROAD) & ~disc].any()
    assert not known[labels == Label.GRASS].any()
    # the prior comes once: a later observation reveals its disc only
    later = lidar.observe(Pose(5.0, 5.0, 0.0))
    assert later.newly_seen.sum() > 0 and not (later.newly_seen & told[later.window]).any()


def test_an_unknown_prior_is_refused():
    with pytest.raises(ConfigError, match="SensorConfig.prior = 'roads'.*one of none, buildings"):
        SensorConfig(prior="roads")
