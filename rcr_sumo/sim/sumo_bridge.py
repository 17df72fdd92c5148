"""The agent in live SUMO traffic: the one module of rcr-sumo that imports libsumo.

:class:`SumoWorld` implements :class:`rcr_sumo.sim.interface.World` on top of libsumo. It
starts SUMO with the net and the traffic, adds the agent as a person, and every step moves
that person to the pose the bridge integrated from the navigator's command, so SUMO's
vehicles react to it; it reports the vehicles near the agent and the pedestrian light of the
crossing ahead.

How the person is moved (measured with SUMO 1.28, see ../shared/notes/sumo.md and
tests/sim/test_sumo_bridge.py):

- the person lives on a lone pedestrian "home" edge far away from the town, added to a
  derived copy of the net (:func:`home_net`); its route is that edge and a very long
  waiting stage, so it never arrives anywhere and never vanishes;
- each step ``person.moveToXY`` places it with ``keepRoute``
  - 6 (free, mapped onto any lane) while the agent stands on a road lane: vehicles in that
    lane see it and stop;
  - 0 (mapped onto a pedestrian lane: the crossing's, named in the call) while it stands on
    a crossing: the person is then on the crossing lane itself and vehicles stop at the stop
    line; keepRoute 6 would map it onto a vehicle's internal lane up to 0.5 m away;
  - 3 (free, keep the home route) elsewhere: exact anywhere, seen by no vehicle. That
    includes a junction's interior off its crossings: keepRoute 6 there maps the person onto
    curved internal lanes up to 0.5 m away, so vehicles inside a junction do not see it;
- after leaving a road or crossing, its route is reset to the home edge, otherwise
  keepRoute 3 snaps it up to 2.8 m towards the ends of the road edge it was mapped onto;
  on a crossing it is reset before every move (see :meth:`SumoWorld._place` for the
  segfaults this avoids).

SUMO then has the person where the bridge put it: 0 cm over long walks on grid and
downtown, at most 11 cm (one step of 90 000, at a bend of a road lane's polyline, keepRoute
6) in random walks on the four shipped nets; :attr:`SumoWorld.max_placement_error_m` keeps
count. keepRoute 2 and 6 segfaulted on nets with walking areas in the notes' runs (none of
those random walks crashed); a segfault kills the process, so episodes run in worker
processes (:mod:`rcr_sumo.sim.worker`).

libsumo holds one simulation per process: a second ``start`` silently replaces the first.
:data:`_OPEN_SIMULATION` guards against that; it is the one module-level mutable state, and
it must be module-level because libsumo's own state is.
"""

from __future__ import annotations

import gzip
import hashlib
import json
import math
import os
import re
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import libsumo
import numpy as np
import shapely
import sumolib
from shapely import STRtree, contains_xy, prepare
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import unary_union

from rcr_sumo.caches import cache_root
from rcr_sumo.errors import (
    InputError,
    SimulationError,
    require,
    require_arguments,
    require_integer,
    require_non_negative,
    require_one_of,
    require_positive,
)
from rcr_sumo.maps.semantic_map import SemanticMap
from rcr_sumo.maps.vehicle_classes import MOTOR_TRAFFIC_CLASSES
from rcr_sumo.sim.interface import (  # unicycle_step: re-exported for older imports
    MovingObstacle,
    PedestrianSignal,
    Pose,
    UnicycleAgent,
    VehicleRoute,
)
from rcr_sumo.sim.safety import SafetyConfig, SafetyReport, check_safety
from rcr_sumo.sim.traffic import TrafficFiles
from rcr_sumo.sim.vehicle_paths import cut_from, join_shapes, red_for_s
from rcr_sumo.sumo_tools import binary

HOME_EDGE_ID = "rcr_home"
HOME_EDGE_LENGTH_M = 100.0
HOME_DISTANCE_M = 1000.0  # from the town's bounding box: far beyond any sensing range
AGENT_PERSON_ID = "rcr_agent"
AGENT_TYPE_ID = "rcr_agent_type"
WAITING_S = 1.0e7  # the home stage's wait: longer than any episode
# SUMO measures a context subscription's range to a vehicle's front bumper, the bridge to its
# centre: subscribing this much further finds every vehicle whose centre is in range
# (half the longest vehicle SUMO defines by default, a 16.5 m trailer, plus slack)
SUBSCRIPTION_MARGIN_M = 10.0
# 2: bicycle-only lanes are no longer roads; 3, 4: lane ids; 5, 6: junctions' internal lanes;
# 7: lane and edge ids kept apart when following a junction's lanes
STREETS_FORMAT_VERSION = 7
_WALKING_AREA_SUFFIX = re.compile(r"_w\d+$")  # SUMO's walking area edge ids: ":J_w0"
_CROSSING_SUFFIX = re.compile(r"_c\d+$")  # and its crossings': ":J_c0"
# SUMO's laneChangeMode with every reason to change lanes switched off
NO_LANE_CHANGES = 0
# a held vehicle has passed the agent once its rear is this far beyond the agent's disc
# (SUMO changes lanes in one step: the whole body moves over at once)
PASSED_AGENT_M = 2.0
# A vehicle this close to the agent that will drive over a road lane under it picks the lane
# SUMO puts the person on (SumoWorld._threatened_lane), looking this many lanes ahead.
LANE_THREAT_RANGE_M = 30.0
LANES_AHEAD = 4
# A queue held by a red light is followed this far and this many vehicles back.
QUEUE_LOOKAHEAD_M = 60.0
QUEUE_DEPTH = 8
# vType jmStoplineGap's default: a vehicle at a red light stops this far before its stop line
STOPLINE_GAP_M = 1.0
# person.moveToXY keepRoute codes (bit 0 keep route, bit 1 leave the lanes, bit 2 any lane)
KEEP_ROUTE_SNAP = 0
KEEP_ROUTE_FREE_HOME = 3
KEEP_ROUTE_FREE_ANY_LANE = 6

_VEHICLE_VARIABLES = (
    libsumo.constants.VAR_POSITION,
    libsumo.constants.VAR_ANGLE,
    libsumo.constants.VAR_SPEED,
    libsumo.constants.VAR_LENGTH,
    libsumo.constants.VAR_WIDTH,
)

# The guard of "one simulation per process" (see the module docstring): the world that holds
# libsumo now, or None.
_OPEN_SIMULATION: SumoWorld | None = None


# --------------------------------------------------------------------------- configuration


PEDESTRIAN_MODELS = ("striping", "nonInteracting", "jupedsim")
COLLISION_ACTIONS = ("none", "warn", "teleport", "remove")  # SUMO's --collision.action


@dataclass(frozen=True)
class SumoConfig:
    """How SUMO runs and how the agent appears in it."""

    step_length_s: float = 0.1
    seed: int = 0
    agent_radius_m: float = 0.3
    # vehicles are gathered by SUMO within this range of the agent (nearby_obstacles may
    # ask for less, never more)
    subscription_range_m: float = 60.0
    # a crossing counts as "ahead" while the agent is on it or it starts within this
    # distance along the agent's heading
    signal_lookahead_m: float = 5.0
    # traffic runs this long before the agent appears, so the town is not empty at t=0
    warmup_s: float = 0.0
    pedestrian_model: str = "striping"  # nonInteracting ignores moveToXY; jupedsim crashed
    collision_action: str = "warn"  # SUMO's own reports are unreliable: see safety.py
    # SUMO must place the person within this distance of the commanded position
    placement_tolerance_m: float = 0.05
    # while the agent is on a road lane, vehicles on the other lanes of its edge within this
    # range that have not passed it change no lanes (SumoWorld._hold_lane_changes); 0: off
    lane_change_hold_m: float = 50.0
    # SUMO sees the person this much wider on each side than its disc (see _add_agent)
    agent_lateral_margin_m: float = 0.3
    # more sumo options, after rcr-sumo's own: outputs ("--fcd-output", "fcd.xml"), ...
    extra_args: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        require_positive(
            self, "step_length_s", "agent_radius_m", "subscription_range_m", "placement_tolerance_m"
        )
        require_non_negative(self, "signal_lookahead_m", "agent_lateral_margin_m", "warmup_s")
        within = f"within 0 and subscription_range_m ({self.subscription_range_m})"
        hold_m = self.lane_change_hold_m
        require(self, "lane_change_hold_m", 0 <= hold_m <= self.subscription_range_m, within)
        require_one_of(self, "pedestrian_model", PEDESTRIAN_MODELS)
        require_one_of(self, "collision_action", COLLISION_ACTIONS)
        require_integer(self, "seed")
        require_arguments(self, "extra_args")


@dataclass(frozen=True)
class SignalState:
    """A pedestrian light: ``state`` is ``green``, ``red``, ``yellow`` or ``off``.

    ``seconds_to_switch``: until the light shows another state (over as many phases of its
    program as keep this one); ``seconds_since_switch``: since it began showing this one;
    ``clearance_s`` (green only): how long after this green ends every vehicle stream it
    held at red stays red (the amber and all-red time of the crossing traffic).
    """

    crossing_id: str
    state: str
    seconds_to_switch: float
    seconds_since_switch: float | None = None
    clearance_s: float = 0.0

    @property
    def green(self) -> bool:
        return self.state == "green"


# --------------------------------------------------------------------------- the home edge


@dataclass(frozen=True)
class HomeNet:
    """The derived net SUMO runs on: the source net plus the lone home edge."""

    path: Path
    source_path: Path
    edge_id: str
    start_xy_m: tuple[float, float]


def home_net(source_net: str | Path, cache_dir: str | Path) -> HomeNet:
    """The source net with the home edge added, built once into ``cache_dir``.

    The edge is written into the net's XML text (not rebuilt with netconvert, which moved
    lane shapes by up to 7.6 m on the OSM-derived ``downtown`` net): everything else stays
    byte for byte what the semantic map was rasterised from. The file is keyed by a digest
    of the source net and written atomically, so parallel workers may share the cache.
    """
    source_net = Path(source_net)
    if not source_net.is_file():
        raise InputError(f"net file {source_net} does not exist")
    raw = source_net.read_bytes()
    digest = hashlib.sha256(raw).hexdigest()[:16]
    name = source_net.name.removesuffix(".gz").removesuffix(".xml").removesuffix(".net")
    cache_dir = Path(cache_dir)
    target = cache_dir / f"{name}.home-{digest}.net.xml.gz"
    text = _net_text(raw, source_net)
    x0, y0 = _home_start(text, source_net)
    if not target.is_file():
        cache_dir.mkdir(parents=True, exist_ok=True)
        _write_atomically(target, _with_home_edge(text, x0, y0, source_net).encode())
    return HomeNet(target, source_net, HOME_EDGE_ID, (x0, y0))


def _net_text(raw: bytes, path: Path) -> str:
    try:
        data = gzip.decompress(raw) if raw[:2] == b"\x1f\x8b" else raw
        return data.decode("utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(f"cannot read net {path}: {error}") from error


def _home_start(text: str, path: Path) -> tuple[float, float]:
    match = re.search(r'<location[^>]*convBoundary="([^"]+)"', text)
    if not match:
        raise InputError(f"{path} is not a SUMO net (no <location convBoundary=...>)")
    xmin, ymin, _xmax, _ymax = (float(v) for v in match.group(1).split(","))
    return xmin - HOME_DISTANCE_M, ymin - HOME_DISTANCE_M


def _with_home_edge(text: str, x0: float, y0: float, path: Path) -> str:
    if f'id="{HOME_EDGE_ID}"' in text:
        raise InputError(f"{path} already has an element with id {HOME_EDGE_ID!r}")
    x1 = x0 + HOME_EDGE_LENGTH_M
    edge = (
        f'    <edge id="{HOME_EDGE_ID}" from="{HOME_EDGE_ID}_a" to="{HOME_EDGE_ID}_b" '
        f'priority="-1">\n'
        f'        <lane id="{HOME_EDGE_ID}_0" index="0" allow="pedestrian" speed="1.50" '
        f'length="{HOME_EDGE_LENGTH_M:.2f}" width="3.00" '
        f'shape="{x0:.2f},{y0:.2f} {x1:.2f},{y0:.2f}"/>\n'
        f"    </edge>\n\n"
    )
    junctions = "".join(
        f'    <junction id="{HOME_EDGE_ID}_{end}" type="dead_end" x="{x:.2f}" y="{y0:.2f}" '
        f'incLanes="{inc}" intLanes="" shape="{x:.2f},{y0 + 1.5:.2f} {x:.2f},{y0 - 1.5:.2f}"/>\n'
        for end, x, inc in (("a", x0, ""), ("b", x1, f"{HOME_EDGE_ID}_0"))
    )
    # edges come before traffic lights and junctions; junctions before connections. A tag
    # name must end in white space: netconvert's header comment lists its options, and
    # "<connection-files value=...>" there once took the junctions into the comment.
    first_after_edges = re.search(r"^\s*<(tlLogic|junction)\s", text, re.M)
    if first_after_edges is None:
        raise InputError(f"{path} has no junctions: not a SUMO net")
    text = text[: first_after_edges.start()] + "\n" + edge + text[first_after_edges.start() + 1 :]
    after_junctions = re.search(r"^\s*<(connection|prohibition|roundabout)\s|^</net>", text, re.M)
    if after_junctions is None:
        raise InputError(f"{path} is truncated (no </net>)")
    cut = after_junctions.start()
    return text[:cut] + junctions + text[cut:]


def _write_atomically(target: Path, data: bytes) -> None:
    handle, temporary = tempfile.mkstemp(dir=target.parent, suffix=".tmp")
    try:
        with os.fdopen(handle, "wb") as stream:
            stream.write(gzip.compress(data, compresslevel=5, mtime=0))
        os.chmod(temporary, 0o644)  # mkstemp's 0600 would hide the cache from other users
        os.replace(temporary, target)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


# --------------------------------------------------------------------------- net geometry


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
                elif function in ("", "internal") and _carries_motor_traffic(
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
        handle, temporary = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(handle, "w") as stream:
            json.dump(geometry._to_json(), stream)
        os.chmod(temporary, 0o644)  # mkstemp's 0600 would hide the cache from other users
        os.replace(temporary, path)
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


def _carries_motor_traffic(permissions) -> bool:
    """A road the agent is put on (keepRoute 6), so that vehicles on it see the agent."""
    permissions = set(permissions)
    return "pedestrian" not in permissions and bool(permissions & MOTOR_TRAFFIC_CLASSES)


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


def _has_passed(vehicle: MovingObstacle, pose: Pose) -> bool:
    """Whether the agent is behind the vehicle's front (it drives away from the agent)."""
    front_x = vehicle.x_m + math.cos(vehicle.heading_rad) * vehicle.length_m / 2
    front_y = vehicle.y_m + math.sin(vehicle.heading_rad) * vehicle.length_m / 2
    along = (pose.x_m - front_x) * math.cos(vehicle.heading_rad) + (
        pose.y_m - front_y
    ) * math.sin(vehicle.heading_rad)
    return along < 0.0


def _edge_of_lane(lane_id: str) -> str:
    return lane_id.rsplit("_", 1)[0]  # SUMO's lane ids are "<edge id>_<index>"


def _lane_polygon(lane) -> Polygon | None:
    shape = lane.getShape()
    if len(shape) < 2:
        return None
    polygon = LineString(shape).buffer(lane.getWidth() / 2, cap_style="flat")
    return polygon if polygon.area > 0 else None


class _StreetIndex:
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
            radii.append(max(centre.distance(Point(p)) for p in polygon.exterior.coords))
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
        depth = [-polygons[i].exterior.distance(point) for i in hits]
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


# --------------------------------------------------------------------------- kinematics


def sumo_angle_deg(yaw_rad: float) -> float:
    """SUMO's angle (degrees clockwise from north) of a yaw (radians ccw from +x)."""
    return (90.0 - math.degrees(yaw_rad)) % 360.0


def yaw_from_sumo_angle(angle_deg: float) -> float:
    return math.remainder(math.radians(90.0 - angle_deg), math.tau)


def vehicle_obstacle(
    vehicle_id: str, front_xy_m: tuple[float, float], angle_deg: float, speed_mps: float,
    length_m: float, width_m: float, rear_xy_m: tuple[float, float] | None = None,
) -> MovingObstacle:
    """A vehicle as an oriented box: SUMO's position is its front bumper's centre.

    Without ``rear_xy_m`` the box lies along SUMO's angle. With it (where the front was one
    length ago, see :class:`_VehicleTrails`) the box spans front to rear: SUMO's angle is
    the lane's at the front bumper, so on a junction's tight turn a box along it swings the
    car's rear out over the kerb, where the real body cuts the turn's inside.
    """
    yaw = yaw_from_sumo_angle(angle_deg)
    ux, uy = math.cos(yaw), math.sin(yaw)
    heading = yaw
    if rear_xy_m is None:
        x = front_xy_m[0] - ux * length_m / 2
        y = front_xy_m[1] - uy * length_m / 2
    else:
        x = (front_xy_m[0] + rear_xy_m[0]) / 2
        y = (front_xy_m[1] + rear_xy_m[1]) / 2
        heading = math.atan2(front_xy_m[1] - rear_xy_m[1], front_xy_m[0] - rear_xy_m[0])
    return MovingObstacle(
        vehicle_id, x, y, speed_mps * ux, speed_mps * uy,
        heading_rad=heading, length_m=length_m, width_m=width_m,
    )


class _VehicleTrails:
    """Where each vehicle's front bumper has been lately, to place its rear on its path."""

    def __init__(self, spacing_m: float = 0.25):
        self._spacing_m = spacing_m
        self._trails: dict[str, list[tuple[float, float]]] = {}  # newest last
        self._kept_m: dict[str, float] = {}  # the length each trail was last trimmed to

    def update(self, fronts: dict[str, tuple[float, float]], keep_m: dict[str, float]) -> None:
        """Record this step's fronts; forget vehicles not seen now; keep ``keep_m`` of each."""
        trails = {}
        for vid, front in fronts.items():
            trail = self._trails.get(vid, [])
            if not trail or math.dist(trail[-1], front) >= self._spacing_m:
                trail.append(front)
                _trim(trail, keep_m[vid])
            elif keep_m[vid] != self._kept_m.get(vid):
                _trim(trail, keep_m[vid])
            # (an unchanged trail of an unchanged length stays trimmed: most cars in range
            # stand or crawl, and trimming each of them every step was a tenth of the bridge)
            trails[vid] = trail
        self._trails = trails
        self._kept_m = dict(keep_m)

    def rear(self, vid: str, front: tuple[float, float], length_m: float):
        """The point ``length_m`` behind ``front`` along the trail; None if it is shorter."""
        walked_m, previous = 0.0, front
        for point in reversed(self._trails.get(vid, ())):
            step_m = math.dist(previous, point)
            if walked_m + step_m >= length_m and step_m > 0:
                t = (length_m - walked_m) / step_m
                return (
                    previous[0] + t * (point[0] - previous[0]),
                    previous[1] + t * (point[1] - previous[1]),
                )
            walked_m, previous = walked_m + step_m, point
        return None


def _trim(trail: list[tuple[float, float]], keep_m: float) -> None:
    """Drop the oldest points beyond the first one ``keep_m`` behind the newest."""
    walked_m = 0.0
    for i in range(len(trail) - 1, 0, -1):
        walked_m += math.dist(trail[i], trail[i - 1])
        if walked_m >= keep_m:
            del trail[: i - 1]
            return


# --------------------------------------------------------------------------- the world


def sumo_command(
    net_path: Path, traffic: TrafficFiles, config: SumoConfig
) -> list[str]:
    """The argument list ``libsumo.start`` gets (no shell, no GUI)."""
    args = [str(binary("sumo"))]
    if traffic.sumocfg is not None:
        args += ["-c", str(traffic.sumocfg)]  # given first: the options below override it
    args += ["-n", str(net_path)]
    if traffic.route_paths:
        args += ["-r", ",".join(str(p) for p in traffic.route_paths)]
    args += [
        "--step-length", f"{config.step_length_s:g}",
        "--seed", str(config.seed),
        "--pedestrian.model", config.pedestrian_model,
        "--collision.action", config.collision_action,
        "--no-step-log", "true",
        "--no-warnings", "true",  # e.g. "entered crossing without registering approach"
        "--duration-log.disable", "true",
        *config.extra_args,
    ]
    return args


class SumoWorld(UnicycleAgent):
    """An agent among SUMO traffic (implements ``rcr_sumo.sim.interface.World``).

    Use as a context manager::

        with SumoWorld(net_path, traffic, ground_map, start, config, cache_dir) as world:
            world.apply_command(1.0, 0.0)
            world.step()

    ``net_path`` is the original net (the one ``ground_map`` was rasterised from); SUMO runs
    on its derived copy with the home edge (cached in ``cache_dir``).
    """

    def __init__(
        self,
        net_path: str | Path,
        traffic: TrafficFiles,
        ground_map: SemanticMap,
        start: Pose,
        config: SumoConfig = SumoConfig(),
        cache_dir: str | Path | None = None,
        geometry: StreetGeometry | None = None,
    ):
        self._net_path = Path(net_path)
        self._traffic = traffic
        self._ground_map = ground_map
        self._start = start
        self.config = config
        self._cache_dir = cache_root(cache_dir)
        self._geometry = geometry
        self._index: _StreetIndex | None = None
        self._open = False
        self._pose = start
        self._command = (0.0, 0.0)
        self._speed_mps = 0.0
        self._yaw_rate_radps = 0.0
        self._start_time_s = 0.0
        self._sumo_time_s = 0.0  # after the last step; read once per step
        self._obstacles: list[MovingObstacle] = []  # vehicles around, as of _obstacles_at_s
        self._obstacles_at_s = math.nan
        self._trails = _VehicleTrails()
        self._keep_route = KEEP_ROUTE_FREE_HOME
        self._road_lane = ""  # the road lane the last move named ("" off the roads)
        self._held_lane_change_modes: dict[str, int] = {}  # vehicle -> its own mode
        self._signal_links: dict[str, list[tuple[str, int]]] = {}
        self._programs: dict[tuple[str, str], tuple[tuple[float, str], ...]] = {}
        self._pedestrian_links: dict[str, set[int]] = {}  # light -> its crossings' links
        self._lanes: dict[str, tuple[tuple, float]] = {}  # lane -> (shape, speed limit)
        self._successor: dict[str, str] = {}  # internal lane -> the lane it leads into
        self.max_placement_error_m = 0.0
        self.placement_misses = 0  # steps where SUMO's position left the tolerance
        self.keep_route_counts: dict[int, int] = {}
        # where step() spends its time [s]: SUMO's own step, placing the person (mode choice
        # + moveToXY), the rest (integration, placement check); for benchmarks
        self.step_timings_s = {"sumo_step": 0.0, "place": 0.0, "other": 0.0}

    # -- lifetime ------------------------------------------------------------------------

    def __enter__(self) -> SumoWorld:
        self.start()
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

    def start(self) -> None:
        global _OPEN_SIMULATION
        if _OPEN_SIMULATION is not None:
            raise SimulationError(
                "a SUMO simulation is already open in this process (libsumo holds one per "
                "process): close it first, or run each episode in a worker process"
            )
        net = home_net(self._net_path, self._cache_dir)
        geometry = self._geometry or StreetGeometry.cached(self._net_path, self._cache_dir)
        self._index = _StreetIndex(geometry)
        command = sumo_command(net.path, self._traffic, self.config)
        try:
            libsumo.start(command)
        except libsumo.TraCIException as error:
            raise SimulationError(f"SUMO did not start: {error}") from error
        _OPEN_SIMULATION = self
        self._open = True
        try:
            self._add_agent(net)
            self._signal_links = self._read_signal_links()
            for pairs in self._signal_links.values():
                for tls_id, link_index in pairs:
                    self._pedestrian_links.setdefault(tls_id, set()).add(link_index)
        except libsumo.TraCIException as error:
            self.close()
            raise SimulationError(f"SUMO could not add the agent: {error}") from error
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        global _OPEN_SIMULATION
        if not self._open:
            return
        self._open = False
        if _OPEN_SIMULATION is self:
            _OPEN_SIMULATION = None
        try:
            libsumo.close()
        except libsumo.TraCIException:
            pass  # already closed by SUMO (e.g. it reached its end time)

    def _add_agent(self, net: HomeNet) -> None:
        for _ in range(self._steps(self.config.warmup_s)):
            libsumo.simulationStep()
        libsumo.vehicletype.copy("DEFAULT_PEDTYPE", AGENT_TYPE_ID)
        diameter_m = 2 * self.config.agent_radius_m
        libsumo.vehicletype.setLength(AGENT_TYPE_ID, diameter_m)
        # A car passes a person whose width does not overlap its own, to the centimetre: on
        # village (full, episodes 18 and 19) cars drove into an agent standing 1.1 m off its
        # lane's centre, the disc 0.1 m into the car's path. A driver keeps a margin.
        margin_m = self.config.agent_lateral_margin_m
        libsumo.vehicletype.setWidth(AGENT_TYPE_ID, diameter_m + 2 * margin_m)
        libsumo.vehicletype.setMinGap(AGENT_TYPE_ID, 0.0)
        libsumo.person.add(AGENT_PERSON_ID, net.edge_id, 0.0, typeID=AGENT_TYPE_ID)
        libsumo.person.appendWaitingStage(AGENT_PERSON_ID, WAITING_S)
        libsumo.simulationStep()  # the person departs; only then may it be moved
        self._place(self._start)
        libsumo.person.subscribeContext(
            AGENT_PERSON_ID,
            libsumo.constants.CMD_GET_VEHICLE_VARIABLE,
            self.config.subscription_range_m + SUBSCRIPTION_MARGIN_M,
            list(_VEHICLE_VARIABLES),
        )
        self._simulation_step()
        self._start_time_s = self._sumo_time_s

    def _steps(self, duration_s: float) -> int:
        return int(round(duration_s / self.config.step_length_s))

    def _require_open(self) -> None:
        if not self._open:
            raise SimulationError("the SUMO world is not started (use it as a context manager)")

    # -- World ---------------------------------------------------------------------------

    @property
    def ground_map(self) -> SemanticMap:
        return self._ground_map

    @property
    def time_s(self) -> float:
        """Seconds since the agent appeared (SUMO's clock minus the warm-up)."""
        return self._sumo_time_s - self._start_time_s

    @property
    def sumo_time_s(self) -> float:
        """SUMO's own clock (traffic lights and route files count from its 0)."""
        return self._sumo_time_s

    @property
    def dt_s(self) -> float:
        return self.config.step_length_s

    def step(self) -> None:
        """Integrate the command, move the person there, advance SUMO by one step."""
        self._require_open()
        began = time.perf_counter()
        pose = self._commanded_pose(self.config.step_length_s)
        placing = time.perf_counter()
        self._place(pose)
        self._hold_lane_changes(pose)
        stepping = time.perf_counter()
        self._simulation_step()
        stepped = time.perf_counter()
        self._moved_to(pose)
        self._check_placement()
        timings = self.step_timings_s
        timings["sumo_step"] += stepped - stepping
        timings["place"] += stepping - placing
        timings["other"] += placing - began + time.perf_counter() - stepped

    def nearby_obstacles(self, range_m: float) -> list[MovingObstacle]:
        """Vehicles whose footprint centre is within ``range_m`` of the agent."""
        self._require_open()
        if range_m > self.config.subscription_range_m:
            raise SimulationError(
                f"range_m {range_m} exceeds SumoConfig.subscription_range_m "
                f"{self.config.subscription_range_m}"
            )
        return self._within(self._subscribed_obstacles(), range_m)

    def pedestrian_signal_ahead(self) -> PedestrianSignal | None:
        """The light of the crossing the agent is on or heads into (None if unsignalled)."""
        self._require_open()
        assert self._index is not None
        found = self._index.crossing_ahead(self._pose, self.config.signal_lookahead_m)
        if found is None:
            return None
        crossing_id = self._index.geometry.crossing_ids[found[0]]
        signal = self.pedestrian_signal(crossing_id)
        if signal is None:
            return None
        return PedestrianSignal(
            crossing_id, signal.green, found[1], signal.seconds_to_switch, signal.state,
            signal.seconds_since_switch, signal.clearance_s,
        )

    def pedestrian_signal_at(self, x_m: float, y_m: float) -> PedestrianSignal | None:
        """The light of the crossing at a point (None: no crossing there, or unsignalled).

        The navigator asks about the point where its path enters a crosswalk: the agent's
        heading at the kerb need not point into the crossing it is about to take.
        """
        self._require_open()
        assert self._index is not None
        index = self._index.crossing_at(x_m, y_m)
        if index is None:
            return None
        crossing_id = self._index.geometry.crossing_ids[index]
        signal = self.pedestrian_signal(crossing_id)
        if signal is None:
            return None
        distance_m = math.hypot(x_m - self._pose.x_m, y_m - self._pose.y_m)
        return PedestrianSignal(
            crossing_id, signal.green, distance_m, signal.seconds_to_switch, signal.state,
            signal.seconds_since_switch, signal.clearance_s,
        )

    # -- SUMO-specific reads -------------------------------------------------------------

    def pedestrian_signal(self, crossing_id: str) -> SignalState | None:
        """State of a crossing's pedestrian light and seconds to its next switch.

        None for a crossing no traffic light controls. A crossing has one link from each
        walking area; SUMO gives them the same state, the first is reported. A light due
        to switch at time t still shows its old state after the step to t, with 0 s to
        the switch; the new state shows from the next step.
        """
        self._require_open()
        links = self._signal_links.get(crossing_id)
        if not links:
            return None
        tls_id, link_index = links[0]
        lights = libsumo.trafficlight
        state = _signal_name(lights.getRedYellowGreenState(tls_id)[link_index])
        phase_left_s = max(0.0, lights.getNextSwitch(tls_id) - self._sumo_time_s)
        phases = self._phases(tls_id)
        index = lights.getPhase(tls_id)
        if not 0 <= index < len(phases):  # e.g. a light switched off: this phase only
            return SignalState(crossing_id, state, phase_left_s)
        phase_done_s = max(0.0, lights.getPhaseDuration(tls_id) - phase_left_s)
        clearance_s = 0.0
        if state == "green":
            walkers = self._pedestrian_links[tls_id]
            clearance_s = _clearance_after_green_s(phases, index, link_index, walkers)
        return SignalState(
            crossing_id,
            state,
            phase_left_s + _same_state_s(phases, index, link_index, state, +1),
            phase_done_s + _same_state_s(phases, index, link_index, state, -1),
            clearance_s,
        )

    def vehicle_routes(
        self, vehicle_ids: Sequence[str], horizon_s: float
    ) -> dict[str, VehicleRoute]:
        """Where each vehicle goes within ``horizon_s``: its front bumper's path along the
        lanes its route takes (SUMO's best lanes, through each junction's internal lanes),
        its top speed there, its acceleration, and its red light ahead. A vehicle SUMO
        cannot tell about (gone, or off any lane) has none."""
        self._require_open()
        routes, holds = {}, {}
        for vid in vehicle_ids:
            try:
                routes[vid] = self._vehicle_route(vid, horizon_s, holds)
            except (libsumo.TraCIException, LookupError):
                continue
        return routes

    def _vehicle_route(self, vid: str, horizon_s: float, holds: dict) -> VehicleRoute:
        vehicle = libsumo.vehicle
        lane = vehicle.getLaneID(vid)
        if not lane:
            raise LookupError(vid)
        lanes = [lane, *self._lanes_ahead(vid, lane)]
        speed_mps = vehicle.getSpeed(vid)
        limit_mps = max(self._lane(name)[1] for name in lanes) * vehicle.getSpeedFactor(vid)
        top_mps = max(speed_mps, min(limit_mps, vehicle.getMaxSpeed(vid)))
        here = cut_from(self._lane(lane)[0], vehicle.getLanePosition(vid))
        shapes = [here, *(self._lane(name)[0] for name in lanes[1:])]
        stop_at_m, red_s = self._held_by_red(vid, holds)
        return VehicleRoute(
            vid, join_shapes(shapes, top_mps * horizon_s), speed_mps, top_mps,
            vehicle.getAccel(vid), vehicle.getLength(vid), vehicle.getWidth(vid),
            vehicle.getDecel(vid), stop_at_m, red_s,
        )

    def _lanes_ahead(self, vid: str, lane: str) -> list[str]:
        """The lanes after ``lane`` on the vehicle's way: the rest of the junction it is in,
        then for each link ahead its internal lanes and the lane it leads into."""
        lanes = self._through_junction(lane) if lane.startswith(":") else []
        for link in libsumo.vehicle.getNextLinks(vid):
            into, via = link[0], link[4]  # (lane, priority, open, foe, via, state, ...)
            if into in lanes:
                continue
            lanes += [via, *self._through_junction(via)] if via else []
            if not lanes or lanes[-1] != into:
                lanes.append(into)
        return [name for name in lanes if name]

    def _through_junction(self, internal_lane: str) -> list[str]:
        """The lanes an internal lane leads into up to and including the first normal lane
        (a junction may chain internal lanes)."""
        chain, lane = [], internal_lane
        while lane.startswith(":") and len(chain) < 8:
            if lane not in self._successor:
                links = libsumo.lane.getLinks(lane)
                self._successor[lane] = links[0][0] if links else ""
            lane = self._successor[lane]
            if not lane:
                break
            chain.append(lane)
        return chain

    def _lane(self, lane: str) -> tuple[tuple, float]:
        """(shape, speed limit) of a lane, read once."""
        if lane not in self._lanes:
            self._lanes[lane] = (
                tuple(libsumo.lane.getShape(lane)), libsumo.lane.getMaxSpeed(lane)
            )
        return self._lanes[lane]

    def _held_by_red(
        self, vid: str, known: dict[str, tuple[float | None, float]], depth: int = 0
    ) -> tuple[float | None, float]:
        """(how far its front can go, for how long) of a vehicle held by a red light: its own
        (:meth:`_red_light_ahead`), or its leader's: a car queued behind one waiting at red
        gets no further than its leader can until that light changes. (None, 0) if none."""
        if vid in known:
            return known[vid]
        stop_at_m, red_s = self._red_light_ahead(vid)
        leader = libsumo.vehicle.getLeader(vid, QUEUE_LOOKAHEAD_M) if depth < QUEUE_DEPTH else None
        if leader and leader[0]:
            leader_stop_m, leader_red_s = self._held_by_red(leader[0], known, depth + 1)
            queued_m = None if leader_stop_m is None else max(0.0, leader[1]) + leader_stop_m
            if queued_m is not None and (stop_at_m is None or queued_m < stop_at_m):
                stop_at_m, red_s = queued_m, leader_red_s
        known[vid] = (stop_at_m, red_s)
        return stop_at_m, red_s

    def _red_light_ahead(self, vid: str) -> tuple[float | None, float]:
        """(how far its front can go, seconds the light stays red) of the vehicle's next
        light if that shows it red now, else (None, 0). SUMO stops a vehicle
        ``STOPLINE_GAP_M`` short of the stop line."""
        upcoming = libsumo.vehicle.getNextTLS(vid)
        if not upcoming:
            return None, 0.0
        tls_id, link_index, distance_m, state = upcoming[0]
        if state not in "ru":
            return None, 0.0
        lights = libsumo.trafficlight
        phase_left_s = max(0.0, lights.getNextSwitch(tls_id) - self._sumo_time_s)
        phases = self._phases(tls_id)
        red_s = red_for_s(phases, lights.getPhase(tls_id), phase_left_s, link_index)
        return max(0.0, float(distance_m) - STOPLINE_GAP_M), red_s

    def _phases(self, tls_id: str) -> tuple[tuple[float, str], ...]:
        """(duration, state string) of each phase of the light's running program (cached;
        an actuated program's durations are its nominal ones)."""
        program = libsumo.trafficlight.getProgram(tls_id)
        key = (tls_id, program)
        if key not in self._programs:
            logics = libsumo.trafficlight.getAllProgramLogics(tls_id)
            logic = next((lg for lg in logics if lg.programID == program), None)
            self._programs[key] = (
                () if logic is None else tuple((p.duration, p.state) for p in logic.phases)
            )
        return self._programs[key]

    def signalled_crossings(self) -> tuple[str, ...]:
        return tuple(sorted(self._signal_links))

    def crossing_ahead(self) -> tuple[str, float] | None:
        """(crossing edge id, distance [m]) of the crossing under or ahead of the agent."""
        assert self._index is not None
        found = self._index.crossing_ahead(self._pose, self.config.signal_lookahead_m)
        return None if found is None else (self._index.geometry.crossing_ids[found[0]], found[1])

    def sumo_agent_position(self) -> tuple[float, float]:
        """Where SUMO has the person now (checked against the integrated pose)."""
        self._require_open()
        x, y = libsumo.person.getPosition(AGENT_PERSON_ID)
        return float(x), float(y)

    def sumo_agent_lane(self) -> str:
        """The lane SUMO has mapped the person onto (the home lane off the road)."""
        self._require_open()
        return libsumo.person.getLaneID(AGENT_PERSON_ID)

    def all_vehicles(self) -> list[MovingObstacle]:
        """Every vehicle in the simulation, read one by one (slow: for checks only).

        Those near the agent get their rear from the trail kept for them (as in
        :meth:`nearby_obstacles`); the others lie along SUMO's angle.
        """
        self._require_open()
        self._subscribed_obstacles()  # brings the trails up to this step
        vehicle = libsumo.vehicle
        obstacles = []
        for vid in vehicle.getIDList():
            front, length_m = vehicle.getPosition(vid), vehicle.getLength(vid)
            obstacles.append(
                vehicle_obstacle(
                    vid, front, vehicle.getAngle(vid), vehicle.getSpeed(vid), length_m,
                    vehicle.getWidth(vid), self._trails.rear(vid, front, length_m),
                )
            )
        return obstacles

    def safety_report(self, near_miss_margin_m: float = 1.0) -> SafetyReport:
        """The agent's disc (``agent_radius_m``) against every vehicle in subscription range.

        SUMO's own person collisions are unreliable; this is the check to record each step.
        """
        config = SafetyConfig(self.config.agent_radius_m, near_miss_margin_m)
        obstacles = self.nearby_obstacles(self.config.subscription_range_m)
        return check_safety(self._pose.x_m, self._pose.y_m, obstacles, config)

    def vehicle_count(self) -> int:
        self._require_open()
        return libsumo.vehicle.getIDCount()

    # -- internals -----------------------------------------------------------------------

    def _keep_route_for(self, pose: Pose) -> int:
        assert self._index is not None
        if self._index.crossing_at(pose.x_m, pose.y_m) is not None:
            return KEEP_ROUTE_SNAP
        if self._index.on_road(pose.x_m, pose.y_m):
            return KEEP_ROUTE_FREE_ANY_LANE
        return KEEP_ROUTE_FREE_HOME

    def _place(self, pose: Pose) -> None:
        keep_route = self._keep_route_for(pose)
        try:
            # From the home route: any change of mode away from keepRoute 6 or 0, every
            # move while SUMO has the person on a walking area (or, under keepRoute 6, on a
            # crossing), and a keepRoute 6 move onto another road edge than SUMO's (from the
            # old edge's route, cars on the new road did not brake for it). Without,
            # libsumo segfaulted in its next step on downtown: switching 6 <-> 0 directly (a
            # walk along a crosswalk into the road, as full relaxation does), and a keepRoute
            # 0 move from the route the previous one made (walking area, crossing, walking
            # area) as the person stepped off the crossing onto the walking area. Not on a
            # crossing: from a fresh home route every step, vehicles drove through a person
            # standing on it (in its middle, and within 1.5 m of its ends, where every move
            # was from home until the crossing's lane was named in each move: downtown full
            # episode 1 on the known map, a car following the agent onto the crosswalk).
            lane = self._lane_hint(pose, keep_route)
            if self._keep_route != KEEP_ROUTE_FREE_HOME and (
                keep_route != self._keep_route
                or self._on_pedestrian_junction_edge()
                or self._changes_road_edge(keep_route, lane)
            ):
                self._return_home()
            libsumo.person.moveToXY(
                AGENT_PERSON_ID, lane, pose.x_m, pose.y_m, sumo_angle_deg(pose.yaw_rad),
                keep_route,
            )
        except libsumo.TraCIException as error:
            raise SimulationError(
                f"SUMO could not place the agent at ({pose.x_m:.2f}, {pose.y_m:.2f}) with "
                f"keepRoute {keep_route}: {error}"
            ) from error
        self._keep_route = keep_route
        self._road_lane = lane if keep_route == KEEP_ROUTE_FREE_ANY_LANE else ""
        self.keep_route_counts[keep_route] = self.keep_route_counts.get(keep_route, 0) + 1

    def _hold_lane_changes(self, pose: Pose) -> None:
        """Keep the vehicles beside and behind the agent on its road edge in their lanes.

        SUMO's lane changing does not look at persons (eclipse-sumo/sumo#3242, #7026): on
        village (full, episode 2) a car overtook in the next lane and changed back into the
        agent's lane 4.6 m behind it at 17 m/s. A driver who sees a person in the lane does
        not do that. So while the agent is on a road lane, the vehicles on the other lanes
        of its edge within ``lane_change_hold_m`` that have not yet passed it change no
        lanes (SUMO's laneChangeMode 0); each gets its own mode back once it has passed,
        is out of range, or the agent has left the road.
        """
        held = self._held_lane_change_modes
        on_road = bool(self._road_lane) and self.config.lane_change_hold_m > 0
        hold = self._vehicles_to_hold(pose) if on_road else set()
        for vehicle_id in sorted(set(held) - hold):
            mode = held.pop(vehicle_id)
            try:
                libsumo.vehicle.setLaneChangeMode(vehicle_id, mode)
            except libsumo.TraCIException:
                pass  # it has left the simulation
        for vehicle_id in sorted(hold - set(held)):
            held[vehicle_id] = libsumo.vehicle.getLaneChangeMode(vehicle_id)
            libsumo.vehicle.setLaneChangeMode(vehicle_id, NO_LANE_CHANGES)

    def _vehicles_to_hold(self, pose: Pose) -> set[str]:
        """The vehicles on the other lanes of the agent's edge, in range, not yet past it."""
        range_m = self.config.lane_change_hold_m
        edge = _edge_of_lane(self._road_lane)
        hold = set()
        for vehicle in self._subscribed_obstacles():
            if math.hypot(vehicle.x_m - pose.x_m, vehicle.y_m - pose.y_m) > range_m:
                continue
            lane = libsumo.vehicle.getLaneID(vehicle.obstacle_id)
            if lane == self._road_lane or _edge_of_lane(lane) != edge:
                continue
            # how far the agent is ahead of the vehicle's rear, along the vehicle
            ahead_of_rear_m = (
                (pose.x_m - vehicle.x_m) * math.cos(vehicle.heading_rad)
                + (pose.y_m - vehicle.y_m) * math.sin(vehicle.heading_rad)
                + vehicle.length_m / 2
            )
            if ahead_of_rear_m > -(self.config.agent_radius_m + PASSED_AGENT_M):
                hold.add(vehicle.obstacle_id)
        return hold

    def _changes_road_edge(self, keep_route: int, lane: str) -> bool:
        """Whether a keepRoute 6 move goes onto another edge than the one SUMO has the person
        on (a junction's internal lane and the road beyond it are two).

        Walked on from a junction's internal lane with the route SUMO had extended, the
        person was on the next road lane for SUMO, but the cars on that lane drove into it
        without braking (downtown full episode 3: from 19 m behind, at 12 m/s). From the
        home route, they stop behind it.
        """
        if keep_route != KEEP_ROUTE_FREE_ANY_LANE or self._keep_route != keep_route:
            return False
        return lane.rsplit("_", 1)[0] != libsumo.person.getRoadID(AGENT_PERSON_ID)

    def _lane_hint(self, pose: Pose, keep_route: int) -> str:
        """The lane for SUMO to put the person on ("": SUMO chooses): the crossing's for a
        keepRoute 0 move onto it, the road lane under the person for keepRoute 6.

        Unnamed, SUMO maps a point by distance and by the person's heading against each
        lane's; a named lane gets a bonus and wins wherever the point is on it. Both known
        crashes of that choice are gone: walking a crossing against its lane's direction,
        the walking area at its end won up to about 2 m in, with a route (walking area,
        walking area) of SUMO's making, and libsumo segfaulted in the next step (downtown
        reactive episode 37); and keepRoute 6 on a road put the person on a bicycle path
        beside it, and SUMO stopped: "could not find sidewalk on edge" (downtown full
        episode 71). On a crossing the person now stays on it, where vehicles yield to it.
        """
        if keep_route == KEEP_ROUTE_FREE_ANY_LANE:
            return self._threatened_lane(pose, self._index.road_lanes_at(pose.x_m, pose.y_m))
        if keep_route != KEEP_ROUTE_SNAP:
            return ""
        index = self._index.crossing_at(pose.x_m, pose.y_m)
        return "" if index is None else self._index.geometry.crossing_lane_ids[index]

    def _threatened_lane(self, pose: Pose, lanes: list[str]) -> str:
        """Of the road lanes under the agent ("" for none), the one the nearest vehicle coming
        at it will drive on: SUMO puts a person on one lane, and only vehicles whose way
        runs over that lane see it. In a junction the internal lanes overlap; on the deepest
        one, a car on another that had stopped for the agent drove on into it once the
        agent's point moved to a third (downtown episode 1, known map). Without a vehicle
        coming, the lane the agent is deepest inside."""
        if len(lanes) <= 1:
            return lanes[0] if lanes else ""
        candidates, best, best_m = set(lanes), lanes[0], math.inf
        for vehicle in self._within(self._subscribed_obstacles(), LANE_THREAT_RANGE_M):
            distance_m = math.hypot(vehicle.x_m - pose.x_m, vehicle.y_m - pose.y_m)
            if distance_m >= best_m or _has_passed(vehicle, pose):
                continue
            try:
                lane = libsumo.vehicle.getLaneID(vehicle.obstacle_id)
                ahead = [lane, *self._lanes_ahead(vehicle.obstacle_id, lane)[:LANES_AHEAD]]
            except libsumo.TraCIException:
                continue
            hit = next((name for name in ahead if name in candidates), None)
            if hit is not None:
                best, best_m = hit, distance_m
        return best

    def _on_pedestrian_junction_edge(self) -> bool:
        """Whether SUMO has the person on a walking area (``:<junction>_w<n>``), or on a
        crossing (``:<junction>_c<n>``) while it is free to take any lane (keepRoute 6).

        keepRoute 6 can map a point of a road lane that overlaps a junction's corner onto
        the walking area there, with a route (road, crossing) of its own making; on
        town10hd the person sat there 67 steps, then libsumo segfaulted. It can also map a
        road point beside a crossing onto the crossing, with a route (walking area, walking
        area) of its own: on downtown, the next keepRoute 6 move segfaulted. From the home
        route each time, neither did. (keepRoute 0 on a crossing keeps its route: reset
        there every step, vehicles drove through a person standing on it.)
        """
        road = libsumo.person.getRoadID(AGENT_PERSON_ID)
        if not road.startswith(":"):
            return False
        if _WALKING_AREA_SUFFIX.search(road) is not None:
            return True
        return self._keep_route == KEEP_ROUTE_FREE_ANY_LANE and (
            _CROSSING_SUFFIX.search(road) is not None
        )

    def _return_home(self) -> None:
        """Make the home edge the route again (keepRoute 0/6 replaced it by a town lane)."""
        person = libsumo.person
        person.appendWalkingStage(AGENT_PERSON_ID, [HOME_EDGE_ID], HOME_EDGE_LENGTH_M / 2)
        person.appendWaitingStage(AGENT_PERSON_ID, WAITING_S)
        person.removeStage(AGENT_PERSON_ID, 0)

    def _simulation_step(self) -> None:
        try:
            libsumo.simulationStep()
        except libsumo.TraCIException as error:
            raise SimulationError(f"SUMO step failed at t={self.time_s:.1f} s: {error}") from error
        self._sumo_time_s = libsumo.simulation.getTime()

    def _check_placement(self) -> None:
        try:
            x, y = libsumo.person.getPosition(AGENT_PERSON_ID)
        except libsumo.TraCIException as error:
            raise SimulationError(f"the agent vanished from SUMO: {error}") from error
        error_m = math.hypot(x - self._pose.x_m, y - self._pose.y_m)
        self.max_placement_error_m = max(self.max_placement_error_m, error_m)
        if error_m > self.config.placement_tolerance_m:
            self.placement_misses += 1

    def _subscribed_obstacles(self) -> list[MovingObstacle]:
        # The navigator, the safety check and the recorder each ask every step: convert
        # SUMO's subscription results once per SUMO step.
        if self._obstacles_at_s != self._sumo_time_s:
            results = libsumo.person.getContextSubscriptionResults(AGENT_PERSON_ID)
            position, angle, speed, length, width = _VEHICLE_VARIABLES
            trails = self._trails
            trails.update(
                {vid: v[position] for vid, v in results.items()},
                {vid: v[length] for vid, v in results.items()},
            )
            self._obstacles = [
                vehicle_obstacle(
                    vid, v[position], v[angle], v[speed], v[length], v[width],
                    trails.rear(vid, v[position], v[length]),
                )
                for vid, v in sorted(results.items())
            ]
            self._obstacles_at_s = self._sumo_time_s
        return self._obstacles

    def _within(self, obstacles: Sequence[MovingObstacle], range_m: float) -> list[MovingObstacle]:
        # a plain loop: a handful of vehicles is cheaper than numpy's call overhead
        x, y = self._pose.x_m, self._pose.y_m
        return [o for o in obstacles if math.hypot(o.x_m - x, o.y_m - y) <= range_m]

    def _read_signal_links(self) -> dict[str, list[tuple[str, int]]]:
        """crossing edge id -> [(traffic light id, link index)] of its pedestrian signals."""
        assert self._index is not None
        crossings = set(self._index.geometry.crossing_ids)
        links: dict[str, list[tuple[str, int]]] = {}
        for tls_id in libsumo.trafficlight.getIDList():
            for index, link_group in enumerate(libsumo.trafficlight.getControlledLinks(tls_id)):
                for in_lane, out_lane, _via in link_group:
                    for lane in (in_lane, out_lane):
                        crossing = lane.rsplit("_", 1)[0]  # lane ":J_c0_0" of edge ":J_c0"
                        if crossing in crossings and (tls_id, index) not in links.get(crossing, []):
                            links.setdefault(crossing, []).append((tls_id, index))
        return links


def _phases_keeping(
    phases: Sequence[tuple[float, str]], index: int, link_index: int, state: str, direction: int
) -> list[int]:
    """The phases right after (``direction`` +1) or before (-1) phase ``index`` that keep
    showing ``state`` on the link, nearest first, going round the cycle at most once."""
    kept = []
    for step in range(1, len(phases)):
        candidate = (index + direction * step) % len(phases)
        states = phases[candidate][1]
        if link_index >= len(states) or _signal_name(states[link_index]) != state:
            break
        kept.append(candidate)
    return kept


def _same_state_s(
    phases: Sequence[tuple[float, str]], index: int, link_index: int, state: str, direction: int
) -> float:
    """How long the phases after (+1) or before (-1) phase ``index`` keep showing ``state``."""
    return sum(phases[i][0] for i in _phases_keeping(phases, index, link_index, state, direction))


def _clearance_after_green_s(
    phases: Sequence[tuple[float, str]], index: int, link_index: int, walkers: set[int]
) -> float:
    """Seconds from the end of the green run phase ``index`` is in (for ``link_index``) to
    the first phase that gives green to a vehicle link held red at that green's end."""
    count = len(phases)
    last = ([index] + _phases_keeping(phases, index, link_index, "green", +1))[-1]
    end_states = phases[last][1]
    held = [i for i, c in enumerate(end_states) if c in "rs" and i not in walkers]
    total_s = 0.0
    for step in range(1, count):
        duration_s, states = phases[(last + step) % count]
        if any(states[i] in "Gg" for i in held if i < len(states)):
            break
        total_s += duration_s
    return total_s


def _signal_name(state: str) -> str:
    if state in "Gg":
        return "green"
    if state in "yY":
        return "yellow"
    if state in "oO":
        return "off"
    return "red"  # r, s (stop), u (red-yellow)


# --------------------------------------------------------------------------- baseline


@dataclass(frozen=True)
class TrafficOnlyRun:
    """SUMO stepping the same traffic without the agent: the bridge's reference cost."""

    steps: int
    wall_s: float  # the stepping loop only
    cpu_s: float  # the same loop's CPU time (less disturbed by other processes)
    start_s: float  # libsumo.start + warm-up
    mean_vehicles: float
    max_vehicles: int


def run_traffic_only(
    net_path: str | Path,
    traffic: TrafficFiles,
    duration_s: float,
    config: SumoConfig = SumoConfig(),
    cache_dir: str | Path | None = None,
) -> TrafficOnlyRun:
    """Step ``traffic`` on the derived net for ``duration_s`` after the warm-up, no agent.

    Same net, options and warm-up as :class:`SumoWorld`, so the difference in wall time is
    what moving and reading the agent costs. One simulation per process applies here too.
    """
    if _OPEN_SIMULATION is not None:
        raise SimulationError("a SUMO simulation is already open in this process")
    net_path = Path(net_path)
    net = home_net(net_path, cache_root(cache_dir))
    started = time.perf_counter()
    libsumo.start(sumo_command(net.path, traffic, config))
    try:
        warmup_steps = int(round(config.warmup_s / config.step_length_s))
        for _ in range(warmup_steps + 2):  # the bridge's two steps to add the agent
            libsumo.simulationStep()
        start_s = time.perf_counter() - started
        steps = int(round(duration_s / config.step_length_s))
        counts = []
        started, started_cpu = time.perf_counter(), time.process_time()
        for step in range(steps):
            libsumo.simulationStep()
            if step % 10 == 0:
                counts.append(libsumo.vehicle.getIDCount())
        wall_s = time.perf_counter() - started
        cpu_s = time.process_time() - started_cpu
    finally:
        libsumo.close()
    return TrafficOnlyRun(
        steps, wall_s, cpu_s, start_s, float(np.mean(counts)), int(max(counts))
    )
