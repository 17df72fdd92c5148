"""The direction of a town's street grid, from its SUMO net.

Streets of a grid town run in two perpendicular directions; an angle taken modulo 90
degrees names both. Each segment of a road (an edge with a lane for motor traffic, by the
rasteriser's ROAD_VEHICLE_CLASSES) votes with its length for its direction; the mean is taken on
the circle of 4 x angle, where directions 90 degrees apart coincide. ``strength`` is that
mean's length: 1 when every street runs along the grid, near 0 for a town with no
dominant directions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import sumolib

from rcr_sumo.errors import InputError
from rcr_sumo.maps.vehicle_classes import ROAD_VEHICLE_CLASSES


@dataclass(frozen=True)
class StreetGrid:
    angle_deg: float  # in (-45, 45]: the grid's axes are this far from the map's x/y
    strength: float  # 0..1, how many streets (by length) run along those axes
    street_length_m: float  # the road length that voted


def street_grid(net_path: str | Path) -> StreetGrid:
    """The street grid of a net (see the module docstring)."""
    try:
        net = sumolib.net.readNet(str(net_path))
    except Exception as error:  # sumolib raises anything from a bad XML
        raise InputError(f"cannot read net {net_path}: {error}") from error
    segments = []
    for edge in net.getEdges():
        if not any(set(lane.getPermissions()) & ROAD_VEHICLE_CLASSES for lane in edge.getLanes()):
            continue
        shape = np.asarray(edge.getShape(), float)
        if len(shape) >= 2:
            segments.append(np.diff(shape, axis=0))
    if not segments:
        raise InputError(f"net {net_path} has no roads to take a street grid from")
    return grid_of_segments(np.concatenate(segments))


def grid_of_segments(segments_xy_m: np.ndarray) -> StreetGrid:
    """The street grid of segment vectors (N x 2): length-weighted mean of 4 x direction."""
    dx, dy = segments_xy_m[:, 0], segments_xy_m[:, 1]
    length = np.hypot(dx, dy)
    total = float(length.sum())
    if total <= 0:
        raise InputError("a street grid needs segments of non-zero length")
    quad = 4.0 * np.arctan2(dy, dx)
    c, s = float((length * np.cos(quad)).sum()), float((length * np.sin(quad)).sum())
    angle_deg = math.degrees(math.atan2(s, c) / 4.0)
    if angle_deg <= -45.0:
        angle_deg += 90.0
    return StreetGrid(angle_deg, math.hypot(c, s) / total, total)
