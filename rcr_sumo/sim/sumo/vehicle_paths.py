"""A vehicle's path ahead from the lanes it will drive: pure geometry, no simulator.

:mod:`rcr_sumo.sim.sumo.vehicle_routes` reads which lanes a vehicle takes next (its current
lane from its position on it, then the internal lanes through each junction and the lanes
after, as its route says); this module joins their centre lines into one polyline from the
front bumper on, cut as soon as it is long enough. (How long its light stays red is
:mod:`rcr_sumo.sim.sumo.signal_phases`.)
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

Shape = Sequence[tuple[float, float]]


def cut_from(shape: Shape, offset_m: float) -> list[tuple[float, float]]:
    """The part of a polyline from arc length ``offset_m`` to its end."""
    points = [(float(x), float(y)) for x, y in shape]
    walked = 0.0
    for i in range(len(points) - 1):
        (x0, y0), (x1, y1) = points[i], points[i + 1]
        length = math.hypot(x1 - x0, y1 - y0)
        if walked + length > offset_m:
            f = (offset_m - walked) / length if length > 0 else 0.0
            start = (x0 + f * (x1 - x0), y0 + f * (y1 - y0))
            return [start] + points[i + 1 :]
        walked += length
    return points[-1:]


def join_shapes(shapes: Iterable[Shape], needed_m: float) -> np.ndarray:
    """Lane centre lines end to end (each lane starts where the one before ends), stopping
    once the polyline is at least ``needed_m`` long; (N, 2)."""
    points: list[tuple[float, float]] = []
    length_m = 0.0
    for shape in shapes:
        for x, y in shape:
            point = (float(x), float(y))
            if points:
                step = math.hypot(point[0] - points[-1][0], point[1] - points[-1][1])
                if step < 1e-6:
                    continue
                length_m += step
            points.append(point)
        if length_m >= needed_m:
            break
    return np.array(points, float).reshape(-1, 2)
