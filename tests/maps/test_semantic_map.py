"""SemanticMap: coordinates, validation, and the file round trip."""

from __future__ import annotations

import numpy as np
import pytest

from rcr_sumo.errors import MapError
from rcr_sumo.maps.semantic_map import Label, SemanticMap


def _map() -> SemanticMap:
    labels = np.zeros((4, 6), dtype=np.uint8)
    labels[1, 2] = Label.ROAD
    labels[3, 5] = Label.GRASS
    segments = np.arange(24, dtype=np.int32).reshape(4, 6)
    return SemanticMap(labels, 0.5, (100.0, -20.0), {"net": "test"}, segments)


def test_rows_grow_with_y_and_columns_with_x():
    semantic = _map()
    assert semantic.label_at(100.0 + 2 * 0.5 + 0.1, -20.0 + 1 * 0.5 + 0.1) == Label.ROAD
    assert semantic.label_at(102.9, -18.1) == Label.GRASS
    assert semantic.cell_centre(1, 2) == (101.25, -19.25)
    assert semantic.bounds_m == (100.0, -20.0, 103.0, -18.0)


def test_points_off_the_grid_are_unknown():
    semantic = _map()
    labels = semantic.label_at(np.array([99.9, 103.01, 101.0]), np.array([-19.0, -19.0, -17.9]))
    assert labels.tolist() == [Label.UNKNOWN] * 3


def test_labels_are_read_only():
    semantic = _map()
    with pytest.raises(ValueError):
        semantic.labels[0, 0] = 1


def test_save_load_round_trip(tmp_path):
    semantic = _map()
    path = semantic.save(tmp_path / "m.npz")
    loaded = SemanticMap.load(path)
    assert np.array_equal(loaded.labels, semantic.labels)
    assert np.array_equal(loaded.segments, semantic.segments)
    assert loaded.resolution_m == 0.5 and loaded.origin_xy_m == (100.0, -20.0)
    assert loaded.metadata == {"net": "test"}
    assert not list(tmp_path.glob("*.partial"))


def test_two_writers_of_one_map_both_succeed(tmp_path, monkeypatch):
    # A batch's workers cache the same map at once: another writer finishes while this one
    # is still writing (here: inside this one's write).
    semantic, path = _map(), tmp_path / "m.npz"
    real_savez = np.savez_compressed
    writers = []

    def savez_while_another_saves(out, **arrays):
        writers.append(out)
        if len(writers) == 1:
            semantic.save(path)  # the other writer, from start to rename
        real_savez(out, **arrays)

    monkeypatch.setattr(np, "savez_compressed", savez_while_another_saves)
    assert semantic.save(path) == path
    assert len(writers) == 2
    assert np.array_equal(SemanticMap.load(path).labels, semantic.labels)
    assert not list(tmp_path.glob("*.partial"))


@pytest.mark.parametrize(
    ("labels", "resolution_m", "message"),
    [
        (np.zeros((0, 3)), 1.0, "non-empty"),
        (np.zeros(5), 1.0, "2-D"),
        (np.zeros((2, 2)), 0.0, "positive"),
        (np.full((2, 2), 99), 1.0, "unknown label"),
    ],
)
def test_invalid_maps_are_rejected(labels, resolution_m, message):
    with pytest.raises(MapError, match=message):
        SemanticMap(labels, resolution_m, (0.0, 0.0))


def test_loading_something_else_is_a_clear_error(tmp_path):
    other = tmp_path / "other.npz"
    np.savez(other, something=np.zeros(3))
    with pytest.raises(MapError, match="not an rcr-sumo semantic map"):
        SemanticMap.load(other)
    with pytest.raises(MapError, match="does not exist"):
        SemanticMap.load(tmp_path / "missing.npz")
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"garbage")
    with pytest.raises(MapError, match="not an rcr-sumo semantic map"):
        SemanticMap.load(garbage)


def test_label_keys_round_trip():
    for label in Label:
        assert Label.from_key(label.key) is label
    with pytest.raises(MapError, match="unknown label 'lava'"):
        Label.from_key("lava")
