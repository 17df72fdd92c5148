"""The street grid's direction: synthetic grids, the shipped nets, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rcr_sumo.errors import InputError
from rcr_sumo.maps.street_grid import grid_of_segments, street_grid
from tests.conftest import NETS_DIR


def _grid_segments(angle_deg: float, rng: np.random.Generator, n: int = 200) -> np.ndarray:
    """Street segments along a grid turned by angle_deg, in both directions and senses."""
    base = math.radians(angle_deg) + rng.integers(0, 4, n) * math.pi / 2
    length = rng.uniform(5.0, 80.0, n)
    return np.stack([length * np.cos(base), length * np.sin(base)], axis=1)


@given(st.floats(-44.9, 45.0), st.integers(0, 2**32 - 1))
@settings(max_examples=100, deadline=None)
def test_a_turned_grid_is_found_whatever_its_segments_sense(angle_deg, seed):
    grid = grid_of_segments(_grid_segments(angle_deg, np.random.default_rng(seed)))
    assert grid.angle_deg == pytest.approx(angle_deg, abs=1e-6)
    assert grid.strength == pytest.approx(1.0)
    assert -45.0 < grid.angle_deg <= 45.0


def test_a_turn_by_a_right_angle_is_the_same_grid_and_noise_is_weak():
    rng = np.random.default_rng(4)
    segments = _grid_segments(20.0, rng)
    turned = segments @ np.array([[0.0, 1.0], [-1.0, 0.0]])  # every segment turned 90 deg
    assert grid_of_segments(turned).angle_deg == pytest.approx(20.0)
    angles = rng.uniform(0, 2 * math.pi, 5000)
    scattered = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    assert grid_of_segments(scattered).strength < 0.1
    with pytest.raises(InputError, match="non-zero length"):
        grid_of_segments(np.zeros((3, 2)))


def test_the_shipped_nets():
    grid = street_grid(NETS_DIR / "grid" / "grid.net.xml.gz")
    assert grid.angle_deg == pytest.approx(0.0, abs=1e-6) and grid.strength == pytest.approx(1.0)
    downtown = street_grid(NETS_DIR / "downtown" / "downtown.net.xml.gz")
    # Manhattan's grid, turned about 29 degrees from north: about -21 degrees from x here
    assert -25.0 < downtown.angle_deg < -18.0 and downtown.strength > 0.9


def test_a_net_that_is_no_net(tmp_path):
    bad = tmp_path / "bad.net.xml"
    bad.write_text("<net><edge")
    with pytest.raises(InputError, match="cannot read net"):
        street_grid(bad)
