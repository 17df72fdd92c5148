"""A vehicle's path ahead from the lanes it will drive: pure geometry, no simulator.

The SUMO bridge reads which lanes a vehicle takes next (its current lane from its position
on it, then the internal lanes through each junction and the lanes after, as its route
says); this module joins their centre lines into one polyline from the front bumper on, cut
as soon as it is long enough, and works out how long a vehicle's light stays red.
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


def red_for_s(
    phases: Sequence[tuple[float, str]], index: int, phase_left_s: float, link_index: int
) -> float:
    """How long a signal link stays red (``r``, or red-yellow ``u``: no vehicle may go)
    from now: the rest of phase ``index`` and the red phases after it (round the cycle at
    most once); 0 if it is not red now."""
    if not phases or not 0 <= index < len(phases) or not _red(phases[index][1], link_index):
        return 0.0
    total_s = phase_left_s
    for step in range(1, len(phases)):
        duration_s, states = phases[(index + step) % len(phases)]
        if not _red(states, link_index):
            break
        total_s += duration_s
    return total_s


def _red(states: str, link_index: int) -> bool:
    return link_index < len(states) and states[link_index] in "ru"
