"""Point and ray queries on the street geometry, cheap enough for every step (no libsumo)."""

from __future__ import annotations

import math

import numpy as np
from shapely import STRtree, contains_xy, get_coordinates, prepare
from shapely.geometry import LineString, Point
from shapely.ops import unary_union

from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.sumo.streets import StreetGeometry


class StreetIndex:
    """Point and ray queries on :class:`StreetGeometry`, cheap enough for every step.

    Most steps the agent is on no road and near no crossing: prepared unions and bounding
    circles answer those with one vectorised call; shapely trees only name the crossing.
    """

    def __init__(self, geometry: StreetGeometry):
        self.geometry = geometry
        self._roads = unary_union(list(geometry.road_polygons)) if geometry.road_polygons else None
        self._crossings = STRtree(list(geometry.crossing_polygons))
        self._road_tree = STRtree(list(geometry.road_polygons))
        self._crossing_union = (
            unary_union(list(geometry.crossing_polygons)) if geometry.crossing_polygons else None
        )
        for union in (self._roads, self._crossing_union):
            if union is not None:
                prepare(union)
        centres, radii = [], []
        for polygon in geometry.crossing_polygons:
            centre = polygon.centroid
            centres.append((centre.x, centre.y))
            radii.append(max(centre.distance(Point(p)) for p in get_coordinates(polygon)))
        self._centres = np.array(centres, dtype=float).reshape(-1, 2)
        self._radii = np.array(radii, dtype=float)
        self._last_point: tuple[float, float, int | None] | None = None

    def crossing_at(self, x_m: float, y_m: float) -> int | None:
        # asked twice per step for the same point (placement mode, signal ahead)
        if self._last_point is not None and self._last_point[:2] == (x_m, y_m):
            return self._last_point[2]
        found = None
        if self._crossing_union is not None and contains_xy(self._crossing_union, x_m, y_m):
            hits = self._crossings.query(Point(x_m, y_m), predicate="intersects")
            found = int(min(hits)) if len(hits) else None
        self._last_point = (x_m, y_m, found)
        return found

    def on_road(self, x_m: float, y_m: float) -> bool:
        return self._roads is not None and bool(contains_xy(self._roads, x_m, y_m))

    def road_lanes_at(self, x_m: float, y_m: float) -> list[str]:
        """The road lanes whose polygons hold the point, the one it is deepest inside first
        (where lanes overlap: at an edge's end, and a junction's internal lanes)."""
        point = Point(x_m, y_m)
        hits = sorted(int(i) for i in self._road_tree.query(point, predicate="intersects"))
        polygons = self.geometry.road_polygons
        depth = [-_depth_m(polygons[i], point) for i in hits]
        return [self.geometry.road_lane_ids[hits[i]] for i in np.argsort(depth, kind="stable")]

    def crossing_ahead(self, pose: Pose, lookahead_m: float) -> tuple[int, float] | None:
        """The crossing under the agent (distance 0) or the nearest one its heading meets."""
        here = self.crossing_at(pose.x_m, pose.y_m)
        if here is not None:
            return here, 0.0
        if lookahead_m <= 0 or not len(self._radii):
            return None
        reach = np.hypot(self._centres[:, 0] - pose.x_m, self._centres[:, 1] - pose.y_m)
        candidates = np.flatnonzero(reach <= self._radii + lookahead_m)
        if not len(candidates):
            return None
        start = Point(pose.x_m, pose.y_m)
        end = (
            pose.x_m + lookahead_m * math.cos(pose.yaw_rad),
            pose.y_m + lookahead_m * math.sin(pose.yaw_rad),
        )
        ray = LineString([(pose.x_m, pose.y_m), end])
        best: tuple[int, float] | None = None
        for index in candidates:
            polygon = self.geometry.crossing_polygons[int(index)]
            if not ray.intersects(polygon):
                continue
            distance = start.distance(polygon)
            if best is None or distance < best[1]:
                best = (int(index), distance)
        return best


def _depth_m(polygon, point: Point) -> float:
    """How far inside the lane's polygon the point lies: its distance to the exterior of the
    part that holds it. A flat-capped buffer of a lane that folds back on itself is a
    MultiPolygon (village: the full method's pair 4 crashed on one at ``6d1599a``)."""
    if polygon.geom_type == "Polygon":  # every lane but a few: no extra test per step
        return polygon.exterior.distance(point)
    return max(
        (part.exterior.distance(point) for part in polygon.geoms if part.intersects(point)),
        default=0.0,
    )
