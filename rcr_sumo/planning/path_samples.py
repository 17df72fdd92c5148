"""A path read at an even spacing, with arc lengths: what the crossing guard and the
conflict rules measure along (the agent's path, its line across, a vehicle's route)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rcr_sumo.planning.dwa import closest_on_polyline


@dataclass(frozen=True)
class PathSamples:
    """A path read every ``step_m``: built once per path, so a control step only slices it.

    ``vertex_s_m``: arc length at each vertex; ``s_m``: arc length of each sample ``xy_m``.
    """

    path_xy_m: np.ndarray
    vertex_s_m: np.ndarray
    xy_m: np.ndarray
    s_m: np.ndarray

    @staticmethod
    def of(path_xy_m: np.ndarray, step_m: float) -> PathSamples:
        path = np.asarray(path_xy_m, float).reshape(-1, 2)
        if len(path) < 2:
            return PathSamples(path, np.zeros(len(path)), path, np.zeros(len(path)))
        vertex_s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])
        s = np.append(np.arange(0.0, vertex_s[-1], step_m), vertex_s[-1])
        xy = np.stack([np.interp(s, vertex_s, path[:, 0]), np.interp(s, vertex_s, path[:, 1])], 1)
        return PathSamples(path, vertex_s, xy, s)

    def locate(self, xy_m) -> float:
        """Arc length of the path point closest to ``xy_m``."""
        if len(self.path_xy_m) < 2:
            return 0.0
        i, fraction = closest_on_polyline(self.path_xy_m, np.asarray(xy_m, float))
        return float(self.vertex_s_m[i] + fraction * (self.vertex_s_m[i + 1] - self.vertex_s_m[i]))

    def point_at(self, s_m: float) -> np.ndarray:
        path, s = self.path_xy_m, self.vertex_s_m
        return np.array([np.interp(s_m, s, path[:, 0]), np.interp(s_m, s, path[:, 1])])

    def between(self, from_s_m: float, to_s_m: float) -> np.ndarray:
        """The path from arc length ``from_s_m`` to ``to_s_m`` (its vertices in between)."""
        if len(self.path_xy_m) < 2 or to_s_m <= from_s_m:
            return self.point_at(from_s_m)[None] if len(self.path_xy_m) else self.path_xy_m
        inner = self.path_xy_m[(self.vertex_s_m > from_s_m) & (self.vertex_s_m < to_s_m)]
        return np.vstack([self.point_at(from_s_m)[None], inner, self.point_at(to_s_m)[None]])
