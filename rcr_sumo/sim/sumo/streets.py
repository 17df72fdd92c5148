"""Where the agent is visible to vehicles: the net's road lanes and crossings as polygons.

Read from the net with sumolib (not libsumo) and kept in the cache folder as JSON;
:mod:`rcr_sumo.sim.sumo.street_index` answers point and ray queries on them.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import shapely
import sumolib
from shapely.geometry import LineString, Polygon

from rcr_sumo.errors import InputError
from rcr_sumo.files import atomic_write
from rcr_sumo.maps.vehicle_classes import MOTOR_TRAFFIC_CLASSES

# 2: bicycle-only lanes are no longer roads; 3, 4: lane ids; 5, 6: junctions' internal lanes;
# 7: lane and edge ids kept apart when following a junction's lanes; 8: shared lanes (motor
# traffic and pedestrians) are roads
STREETS_FORMAT_VERSION = 8


@dataclass(frozen=True)
class StreetGeometry:
    """Where the agent is visible to vehicles: road lanes and crossings as polygons."""

    road_polygons: tuple[Polygon, ...]
    crossing_polygons: tuple[Polygon, ...]
    crossing_ids: tuple[str, ...]  # edge ids, parallel to crossing_polygons
    crossing_lines: tuple[LineString, ...]
    crossing_lane_ids: tuple[str, ...]  # lane ids, parallel to crossing_polygons
    road_lane_ids: tuple[str, ...]  # lane ids, parallel to road_polygons

    @staticmethod
    def from_net(net_path: str | Path) -> StreetGeometry:
        try:
            net = sumolib.net.readNet(str(net_path), withInternal=True)
        except Exception as error:  # sumolib raises anything from a bad XML
            raise InputError(f"cannot read net {net_path}: {error}") from error
        roads, crossings, crossing_ids, lines, lane_ids, road_ids = [], [], [], [], [], []
        walkable_internal = _internal_lanes_between_walkable_edges(net)
        for edge in net.getEdges(withInternal=True):
            function = edge.getFunction()
            for lane in edge.getLanes():
                polygon = _lane_polygon(lane)
                if polygon is None:
                    continue
                if function == "internal" and lane.getID() not in walkable_internal:
                    continue
                if function == "crossing":
                    crossings.append(polygon)
                    crossing_ids.append(edge.getID())
                    lane_ids.append(lane.getID())
                    lines.append(LineString(lane.getShape()))
                elif function in ("", "internal") and carries_motor_traffic(
                    lane.getPermissions()
                ):
                    # A junction's internal lanes are roads too: left out, the person was
                    # kept on its home route there and cars turning or going straight drove
                    # through it (town10hd: half the collisions). Lanes only bicycles (or
                    # trams) use are not: mapped onto a bicycle path, SUMO stopped with
                    # "could not find sidewalk on edge" (village), as it did on an internal
                    # lane into a road with no sidewalk (downtown full episode 13).
                    roads.append(polygon)
                    road_ids.append(lane.getID())
        return StreetGeometry(
            tuple(roads),
            tuple(crossings),
            tuple(crossing_ids),
            tuple(lines),
            tuple(lane_ids),
            tuple(road_ids),
        )

    @staticmethod
    def cached(net_path: str | Path, cache_dir: str | Path) -> StreetGeometry:
        """:meth:`from_net`, kept in ``cache_dir`` as WKB in JSON (reading the net with
        sumolib takes ~0.8 s on ``downtown``, loading this file a few ms)."""
        net_path = Path(net_path)
        digest = hashlib.sha256(net_path.read_bytes()).hexdigest()[:16]
        name = net_path.name.removesuffix(".gz").removesuffix(".xml").removesuffix(".net")
        path = Path(cache_dir) / f"{name}.streets-{digest}.json"
        if path.is_file():
            try:
                return StreetGeometry._from_json(json.loads(path.read_text()))
            except (ValueError, KeyError, shapely.errors.GEOSException):
                pass  # unreadable: rebuild it
        geometry = StreetGeometry.from_net(net_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(path, "w") as stream:
            json.dump(geometry._to_json(), stream)
        return geometry

    def _to_json(self) -> dict:
        def wkb(geometries) -> list[str]:
            return [str(g) for g in shapely.to_wkb(list(geometries), hex=True)]

        return {
            "version": STREETS_FORMAT_VERSION,
            "roads": wkb(self.road_polygons),
            "crossings": wkb(self.crossing_polygons),
            "crossing_ids": list(self.crossing_ids),
            "crossing_lines": wkb(self.crossing_lines),
            "crossing_lane_ids": list(self.crossing_lane_ids),
            "road_lane_ids": list(self.road_lane_ids),
        }

    @staticmethod
    def _from_json(data: dict) -> StreetGeometry:
        if data["version"] != STREETS_FORMAT_VERSION:
            raise ValueError("old street geometry cache")

        def shapes(key: str) -> tuple:
            return tuple(shapely.from_wkb(data[key])) if data[key] else ()

        return StreetGeometry(
            shapes("roads"), shapes("crossings"), tuple(data["crossing_ids"]),
            shapes("crossing_lines"), tuple(data["crossing_lane_ids"]),
            tuple(data["road_lane_ids"]),
        )


def carries_motor_traffic(permissions) -> bool:
    """A road the agent is put on (keepRoute 6), so that vehicles on it see the agent: a
    lane of motor traffic, also where pedestrians may walk on it too (a living street, a
    service road), as the map calls it road. Left out, SUMO kept the person on its home
    route there and cars drove into it at walking pace (village reactive 42, 66 and 90 at
    ``5a40653``, all on one living street)."""
    return bool(set(permissions) & MOTOR_TRAFFIC_CLASSES)


def _internal_lanes_between_walkable_edges(net) -> set[str]:
    """Ids of the internal lanes that come from and lead to only edges a person can walk on
    (through the junction's further internal lanes of the same turn; other turns of the
    junction do not count): SUMO routes a person put on an internal lane on to the edges
    it joins, and stops the simulation where one has no lane for pedestrians."""
    def walkable(edge) -> bool:
        return any("pedestrian" in lane.getPermissions() for lane in edge.getLanes())

    lanes = set()
    for edge in net.getEdges(withInternal=True):
        if edge.getFunction() != "internal":
            continue
        for lane in edge.getLanes():
            before, after = _normal_edges_around(lane)
            if before and after and all(walkable(e) for e in before | after):
                lanes.add(lane.getID())
    return lanes


def _normal_edges_around(lane) -> tuple[set, set]:
    """The normal edges an internal lane comes from and leads to, through the further
    internal lanes of its junction (a turn split at an internal junction has two)."""
    before, after = set(), set()
    lanes_back, lanes_seen = list(lane.getIncoming()), set()
    while lanes_back:
        previous = lanes_back.pop()
        if previous.getID() not in lanes_seen:
            lanes_seen.add(previous.getID())
            if previous.getEdge().getFunction() == "internal":
                lanes_back.extend(previous.getIncoming())
            else:
                before.add(previous.getEdge())
    edges_on, edges_seen = list(lane.getEdge().getOutgoing()), set()
    while edges_on:
        following = edges_on.pop()
        if following.getID() not in edges_seen:
            edges_seen.add(following.getID())
            if following.getFunction() == "internal":
                edges_on.extend(following.getOutgoing())
            else:
                after.add(following)
    return before, after


def edge_of_lane(lane_id: str) -> str:
    return lane_id.rsplit("_", 1)[0]  # SUMO's lane ids are "<edge id>_<index>"


def _lane_polygon(lane) -> Polygon | None:
    shape = lane.getShape()
    if len(shape) < 2:
        return None
    polygon = LineString(shape).buffer(lane.getWidth() / 2, cap_style="flat")
    return polygon if polygon.area > 0 else None
