"""Synthetic towns for the relaxation situations: a street with sidewalks on both sides.

All towns: buildings below y = 15 and above y = 27, the south sidewalk y [15, 18), the
street y [18, 24), the north sidewalk y [24, 27). Along the street, pieces of road,
crosswalk and lawn are laid out by x ranges. Resolution 0.5 m.
"""

from __future__ import annotations

import numpy as np

from rcr_sumo.maps.semantic_map import Label, SemanticMap
from tests.sim.towns import RESOLUTION_M, _fill

SOUTH_Y_M = 16.5  # middle of the south sidewalk
NORTH_Y_M = 25.5  # middle of the north sidewalk


def street(length_m: float, pieces: list[tuple[Label, float, float]]) -> SemanticMap:
    """A street ``length_m`` long whose carriageway is road except for ``pieces``.

    ``pieces``: (label, x0, x1) spans of crosswalk or grass across the whole street; each
    piece and each stretch of road between them is a segment of its own.
    """
    rows, cols = int(40 / RESOLUTION_M), int(length_m / RESOLUTION_M)
    labels = np.full((rows, cols), Label.BUILDING, np.uint8)
    segments = np.full((rows, cols), -1, np.int32)
    _fill(labels, segments, Label.SIDEWALK, 0, 0, length_m, 15, 18)
    _fill(labels, segments, Label.SIDEWALK, 1, 0, length_m, 24, 27)
    segment = 2
    x = 0.0
    for label, x0, x1 in sorted(pieces, key=lambda p: p[1]):
        if x0 > x:
            _fill(labels, segments, Label.ROAD, segment, x, x0, 18, 24)
            segment += 1
        _fill(labels, segments, label, segment, x0, x1, 18, 24)
        segment += 1
        x = x1
    if x < length_m:
        _fill(labels, segments, Label.ROAD, segment, x, length_m, 18, 24)
    return SemanticMap(labels, RESOLUTION_M, (0.0, 0.0), {"net": "street"}, segments)
