"""The navigator's regions: regrown where the sensor saw new cells, equal to a full growth."""

import numpy as np

from rcr_sumo.navigation.region_updates import RegionUpdates
from rcr_sumo.regions.growing import RegionConfig, grow_regions, split_instances
from rcr_sumo.sim.perception import AgentMap
from tests.sim.towns import street_town


def test_regrowing_what_the_sensor_saw_equals_growing_everything():
    config = RegionConfig(tile_size_m=10.0)  # 20 x 20 cells: the 80 x 120 town has 4 x 6 tiles
    agent_map = AgentMap(split_instances(street_town()))
    updates = RegionUpdates(agent_map, config)
    rng = np.random.default_rng(3)
    previous = updates.regrow()
    kept = 0
    for _ in range(8):
        r0, c0 = int(rng.integers(0, 50)), int(rng.integers(0, 90))
        window = (slice(r0, r0 + 30), slice(c0, c0 + 30))
        mask = np.zeros((30, 30), bool)
        mask[:, :8] = True  # a strip at the window's west side: its east tiles see nothing
        known_before = agent_map.known.copy()
        agent_map.reveal(mask, window)
        updates.note_seen(window)
        region_map = updates.regrow()
        full = grow_regions(agent_map.semantic_map, config, agent_map.known)
        assert region_map.regions == full.regions
        assert np.array_equal(region_map.region_of_cell, full.region_of_cell)
        assert region_map.adjacencies == full.adjacencies
        newly = (agent_map.known != known_before).reshape(4, 20, 6, 20).any(axis=(1, 3))
        for ty, tx in zip(*np.nonzero(~newly), strict=True):
            tile = int(ty) * 6 + int(tx)
            assert region_map._tiles[tile] is previous._tiles[tile]  # not regrown
            kept += int(ty) * 20 < r0 + 30 and int(ty + 1) * 20 > r0 and tx * 20 >= c0 + 8
        previous = region_map
    assert kept  # some tiles inside the sensor's window were left as they were
