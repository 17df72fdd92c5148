"""Region growing: locality, stable names, adjacency, incremental updates."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rcr_sumo.errors import MapError
from rcr_sumo.ltl import parse
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.regions.growing import RegionConfig, RegionGrower, grow_regions, split_instances
from tests.sim.towns import street_town


def _labels_by_name(region_map):
    return {r.name: r.label for r in region_map.regions}


def test_street_town_regions_follow_labels_segments_and_tiles():
    region_map = grow_regions(street_town())
    names = _labels_by_name(region_map)
    # The road is one connected blob but two SUMO edges; each edge is also cut by the 50 m tile.
    roads = [n for n, label in names.items() if label is Label.ROAD]
    assert len(roads) == 3
    assert sum(label is Label.CROSSWALK for label in names.values()) == 1
    # Every cell of a region has the region's label, and regions never cross tiles.
    labels = region_map.semantic_map.labels.ravel()
    for i, region in enumerate(region_map.regions):
        cells = region_map.cells_of(i)
        assert cells.size == region.cell_count
        assert np.all(labels[cells] == region.label)
    assert region_map.region_of_cell[0, 0] == -1  # buildings have no region


def test_region_areas_and_centres():
    region_map = grow_regions(street_town())
    crosswalk = next(r for r in region_map.regions if r.label is Label.CROSSWALK)
    assert crosswalk.area_m2 == pytest.approx(4.0 * 6.0)
    assert crosswalk.centre_xy_m == pytest.approx((30.0, 21.0))


def test_names_are_ltl_propositions():
    region_map = grow_regions(split_instances(street_town()))
    for region in region_map.regions:
        assert parse(region.name).propositions == frozenset({region.name})


def test_adjacency_is_symmetric_local_and_correct():
    region_map = grow_regions(street_town())
    regions = region_map.regions
    pairs = {(regions[a.first].name, regions[a.second].name) for a in region_map.adjacencies}
    crosswalk = next(r.name for r in regions if r.label is Label.CROSSWALK)
    touching = {b if a == crosswalk else a for a, b in pairs if crosswalk in (a, b)}
    assert {regions[region_map.index_of_name[n]].label for n in touching} == {
        Label.SIDEWALK,
        Label.ROAD,
    }
    # The two sidewalks never touch each other (the road lies between them).
    south = region_map.region_at(5.0, 16.5).name
    north = region_map.region_at(5.0, 25.5).name
    assert (min(south, north), max(south, north)) not in pairs
    assert (south, north) not in pairs and (north, south) not in pairs


def test_large_regions_are_split_by_fixed_tiles():
    labels = np.full((200, 200), Label.GRASS, np.uint8)  # a 100 m x 100 m park
    region_map = grow_regions(SemanticMap(labels, 0.5, (0.0, 0.0)), RegionConfig(tile_size_m=25.0))
    assert len(region_map.regions) == 16
    assert all(r.area_m2 == pytest.approx(625.0) for r in region_map.regions)


def test_partial_map_names_match_full_map_names():
    """A region seen in part keeps the name it has on the full map (stability for relaxation)."""
    truth = split_instances(street_town())
    full = _labels_by_name(grow_regions(truth))
    known = np.zeros(truth.shape, bool)
    known[:, :70] = True  # the western 35 m seen
    partial_labels = np.where(known, truth.labels, Label.UNKNOWN)
    partial_segments = np.where(known, truth.segments, -1)
    partial = grow_regions(truth.with_labels(partial_labels, partial_segments), known=known)
    seen = {r.name for r in partial.regions if r.label is not Label.UNKNOWN}
    assert seen and seen <= set(full)
    assert any(r.label is Label.UNKNOWN for r in partial.regions)  # the unseen rest


def test_known_void_has_no_region_but_unseen_unknown_does():
    labels = np.zeros((10, 10), np.uint8)
    smap = SemanticMap(labels, 0.5, (0.0, 0.0))
    assert len(grow_regions(smap).regions) == 0  # full mode: UNKNOWN is void
    unknown = grow_regions(smap, known=np.zeros((10, 10), bool))
    assert [r.label for r in unknown.regions] == [Label.UNKNOWN]


def test_split_instances_separates_the_two_sidewalks_of_one_street():
    truth = street_town()
    segments = truth.segments.copy()
    segments[truth.labels == Label.SIDEWALK] = 7  # one street id for both sidewalks
    merged = truth.with_labels(truth.labels, segments)
    pieces = [r for r in grow_regions(merged).regions if r.piece > 0]
    assert pieces  # without instances, one key falls apart into two pieces
    assert not [r for r in grow_regions(split_instances(merged)).regions if r.piece > 0]


def test_known_mask_shape_is_checked():
    with pytest.raises(MapError):
        grow_regions(street_town(), known=np.ones((3, 3), bool))


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_incremental_growth_equals_full_growth(seed):
    rng = np.random.default_rng(seed)
    config = RegionConfig(tile_size_m=2.0)
    labels = rng.integers(0, 5, (12, 12)).astype(np.uint8)
    known = rng.random((12, 12)) < 0.5
    grower = RegionGrower(config)
    grower.grow(SemanticMap(labels.copy(), 0.5, (0.0, 0.0)), known)
    for _ in range(3):
        r0, c0 = rng.integers(0, 12, 2)
        r1, c1 = min(12, r0 + rng.integers(1, 6)), min(12, c0 + rng.integers(1, 6))
        known[r0:r1, c0:c1] |= rng.random((r1 - r0, c1 - c0)) < 0.7
        labels[r0:r1, c0:c1] = rng.integers(0, 5, (r1 - r0, c1 - c0))
        smap = SemanticMap(labels.copy(), 0.5, (0.0, 0.0))
        incremental = grower.grow(smap, known, (slice(r0, r1), slice(c0, c1)))
        full = grow_regions(smap, config, known)
        assert [r.name for r in incremental.regions] == [r.name for r in full.regions]
        assert np.array_equal(incremental.region_of_cell, full.region_of_cell)
        assert incremental.adjacencies == full.adjacencies


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1))
def test_growth_narrowed_to_changed_cells_equals_full_growth(seed):
    """Told exactly which cells of the window changed, the grower regrows only their tiles
    (the others' arrays are the previous map's) and still matches a full growth."""
    rng = np.random.default_rng(seed)
    config = RegionConfig(tile_size_m=2.0)  # 4 x 4 cells: a 12 x 12 grid has 9 tiles
    labels = rng.integers(0, 5, (12, 12)).astype(np.uint8)
    known = rng.random((12, 12)) < 0.5
    grower = RegionGrower(config)
    previous = grower.grow(SemanticMap(labels.copy(), 0.5, (0.0, 0.0)), known)
    for _ in range(3):
        r0, c0 = rng.integers(0, 12, 2)
        r1, c1 = min(12, r0 + rng.integers(1, 9)), min(12, c0 + rng.integers(1, 9))
        window = (slice(r0, r1), slice(c0, c1))
        before_known, before_labels = known.copy(), labels.copy()
        flip = rng.random((r1 - r0, c1 - c0)) < 0.1  # a few cells of the window change
        known[window] |= flip
        labels[window] = np.where(flip, rng.integers(0, 5, flip.shape), labels[window])
        changed = (known[window] != before_known[window]) | (
            labels[window] != before_labels[window]
        )
        smap = SemanticMap(labels.copy(), 0.5, (0.0, 0.0))
        incremental = grower.grow(smap, known, window, changed)
        full = grow_regions(smap, config, known)
        assert [r for r in incremental.regions] == [r for r in full.regions]
        assert np.array_equal(incremental.region_of_cell, full.region_of_cell)
        assert incremental.adjacencies == full.adjacencies
        for i in range(len(full.regions)):
            assert np.array_equal(incremental.cells_of(i), full.cells_of(i))
        rows, cols = np.nonzero(np.ones((12, 12), bool))
        assert np.array_equal(
            incremental.index_at_cells(rows, cols), full.index_at_cells(rows, cols)
        )
        for tile in range(9):
            ty, tx = divmod(tile, 3)
            cells = np.zeros((12, 12), bool)
            cells[window] = changed
            if not cells[4 * ty : 4 * ty + 4, 4 * tx : 4 * tx + 4].any():
                assert incremental._tiles[tile] is previous._tiles[tile]  # not regrown
        previous = incremental


def _pieces_by_flood_fill(key):
    """The reference numbering: pieces of equal key >= 0 (4-connected), key by key in
    ascending order, within a key in the raster order of their first cell."""
    h, w = key.shape
    piece = np.full(key.shape, -1)
    firsts = []  # (key, first cell) per piece, in discovery (raster) order
    for r in range(h):
        for c in range(w):
            if key[r, c] < 0 or piece[r, c] >= 0:
                continue
            piece[r, c] = len(firsts)
            stack = [(r, c)]
            while stack:
                y, x = stack.pop()
                for ny, nx in ((y - 1, x), (y + 1, x), (y, x - 1), (y, x + 1)):
                    if 0 <= ny < h and 0 <= nx < w and piece[ny, nx] < 0:
                        if key[ny, nx] == key[r, c]:
                            piece[ny, nx] = len(firsts)
                            stack.append((ny, nx))
            firsts.append((int(key[r, c]), r * w + c))
    order = sorted(range(len(firsts)), key=lambda i: firsts[i])
    number = {old: new for new, old in enumerate(order)}
    local = np.vectorize(lambda p: number.get(p, -1))(piece)
    keys = [firsts[i][0] for i in order]
    ranks = [keys[:i].count(k) for i, k in enumerate(keys)]
    return local, keys, ranks


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 9), st.integers(1, 9))
def test_pieces_of_a_tile_are_numbered_key_by_key_in_raster_order(seed, h, w):
    from rcr_sumo.regions.growing import _components_by_key

    key = np.random.default_rng(seed).integers(-1, 3, (h, w)) * 7  # -7: no region
    key[key < 0] = -1
    local, keys, ranks = _components_by_key(key)
    expected_local, expected_keys, expected_ranks = _pieces_by_flood_fill(key)
    assert np.array_equal(local, expected_local)
    assert keys == expected_keys
    assert ranks == expected_ranks
