"""Small synthetic towns for tests: label and segment grids built with numpy."""

from __future__ import annotations

import numpy as np

from rcr_sumo.maps.semantic_map import Label, SemanticMap

RESOLUTION_M = 0.5


def _fill(labels, segments, label, segment, x0, x1, y0, y1, res=RESOLUTION_M):
    """Paint the box [x0, x1) x [y0, y1) metres."""
    r0, r1 = int(round(y0 / res)), int(round(y1 / res))
    c0, c1 = int(round(x0 / res)), int(round(x1 / res))
    labels[r0:r1, c0:c1] = label
    segments[r0:r1, c0:c1] = segment


def street_town(with_crosswalk: bool = True) -> SemanticMap:
    """A 60 m x 40 m street running along x, with sidewalks, a crosswalk and buildings.

    y [0, 12): buildings      y [12, 15): grass (segment 5)   y [15, 18): south sidewalk (3)
    y [18, 24): road, split at the crosswalk into edges 0 (west) and 1 (east); crosswalk (2)
    at x [28, 32)             y [24, 27): north sidewalk (4)  y [27, 40): buildings
    """
    rows, cols = int(40 / RESOLUTION_M), int(60 / RESOLUTION_M)
    labels = np.full((rows, cols), Label.BUILDING, np.uint8)
    segments = np.full((rows, cols), -1, np.int32)
    _fill(labels, segments, Label.GRASS, 5, 0, 60, 12, 15)
    _fill(labels, segments, Label.SIDEWALK, 3, 0, 60, 15, 18)
    _fill(labels, segments, Label.ROAD, 0, 0, 28, 18, 24)
    _fill(labels, segments, Label.ROAD, 1, 28, 60, 18, 24)
    if with_crosswalk:
        _fill(labels, segments, Label.CROSSWALK, 2, 28, 32, 18, 24)
    _fill(labels, segments, Label.SIDEWALK, 4, 0, 60, 24, 27)
    return SemanticMap(labels, RESOLUTION_M, (0.0, 0.0), {"net": "street_town"}, segments)


def open_field(size_m: float = 40.0) -> SemanticMap:
    """A square of sidewalk with a building border, no segments: for DWA encounters."""
    n = int(size_m / RESOLUTION_M)
    labels = np.full((n, n), Label.SIDEWALK, np.uint8)
    labels[:2, :] = labels[-2:, :] = labels[:, :2] = labels[:, -2:] = Label.BUILDING
    return SemanticMap(labels, RESOLUTION_M, (0.0, 0.0), {"net": "open_field"})
