"""Rasterise a SUMO net and its polygons into a :class:`SemanticMap`.

What each piece of the net becomes (the reading the agreement tests check):

- a lane that lets pedestrians walk and carries no motor traffic (sidewalks, footways,
  pedestrian streets) is **sidewalk**; so is every walking area;
- except where such a lane lies on a road lane (an OpenStreetMap footway drawn over the
  street it runs beside, or across it where no crossing was mapped): that ground is
  **road**, since the vehicles on that lane drive through it and SUMO puts a person
  standing there on the road lane (:func:`roads_over_footways`);
- a crossing (SUMO's ``function="crossing"`` edges) is **crosswalk**;
- any other lane (cars, buses, trams, bicycles) is **road**, and so is the area of a
  junction that road lanes enter;
- polygons of type ``grass`` and ``building`` (see ``rcr_sumo/data`` and nets/README.md)
  are **grass** and **building**.

Lanes are their centre lines buffered by half their width with flat caps. Where pieces
overlap, the later one in :data:`PAINT_ORDER` wins: a crossing lies inside its junction's
area, a walking area covers the junction's corners, a sidewalk may run over a lawn.

Each cell also records its element in ``segments``: road and sidewalk lanes by street
(the unordered pair of junctions an edge joins, so both directions of one street are one
piece), junction areas by junction, crossings and walking areas by their own edge,
polygons by their own id.

Filling is vectorised: each polygon is filled over its bounding box by a winding-number
scanline (signed edge crossings accumulated per cell, then a running sum along each row),
so no Python loop visits cells; the loop is over map elements only.
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString, MultiPolygon, Polygon

from rcr_sumo.caches import cache_root
from rcr_sumo.errors import MapError
from rcr_sumo.maps.nets import NetFiles
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.maps.vehicle_classes import ROAD_VEHICLE_CLASSES

# Lower labels are painted first; a later label overwrites an earlier one where they overlap.
PAINT_ORDER = (Label.GRASS, Label.BUILDING, Label.ROAD, Label.SIDEWALK, Label.CROSSWALK)

POLYGON_LABELS = {"grass": Label.GRASS, "building": Label.BUILDING}

DEFAULT_MARGIN_M = 5.0
# How this module reads a net; part of every cache key derived from the raster (the
# source digest), so a change of reading never serves a raster of the old one.
# 2: footway ground over a road lane is road (roads_over_footways).
READING_VERSION = 2
MIN_SIDEWALK_WIDTH_M = 0.5


@dataclass(frozen=True)
class MapElement:
    """One piece of the town: its label, the segment key it belongs to, its area."""

    label: Label
    segment_key: str
    geometry: Polygon | MultiPolygon


# --- reading the net and polygons into elements -----------------------------------------


def lane_label(permissions: Iterable[str]) -> Label:
    """Sidewalk for pedestrian lanes no road vehicle may use, road for every other lane."""
    permissions = set(permissions)
    if "pedestrian" in permissions and not permissions & ROAD_VEHICLE_CLASSES:
        return Label.SIDEWALK
    return Label.ROAD


def lane_polygon(shape: list[tuple[float, float]], width_m: float) -> Polygon | None:
    """A lane's area: its centre line buffered by half its width, flat ends."""
    points = [(float(x), float(y)) for x, y, *_ in shape]
    if len(points) < 2 or width_m <= 0:
        return None
    area = LineString(points).buffer(
        width_m / 2.0, cap_style="flat", join_style="mitre", mitre_limit=3.0
    )
    return area if not area.is_empty else None


def street_key(edge) -> str:
    """Both directions of a street share a key: the unordered pair of its junctions."""
    ends = sorted((edge.getFromNode().getID(), edge.getToNode().getID()))
    return f"street:{ends[0]}|{ends[1]}"


def read_net(net_path: Path):
    """Read a SUMO net with its internal edges (crossings and walking areas)."""
    import sumolib  # imported here: sumolib is slow to import and only this stage reads nets

    if not Path(net_path).is_file():
        raise MapError(f"net file {net_path} does not exist")
    try:
        return sumolib.net.readNet(str(net_path), withInternal=True)
    except Exception as error:  # sumolib raises whatever its XML parser raises
        # sumolib reads attributes as dict look-ups: a KeyError is an attribute it missed
        detail = str(error) or type(error).__name__
        if isinstance(error, KeyError):
            detail = f"missing XML attribute {error}"
        raise MapError(f"cannot read SUMO net {net_path}: {detail}") from None


def net_elements(net) -> list[MapElement]:
    """Lanes, crossings, walking areas and road junction areas of a sumolib net."""
    pieces = list(_net_pieces(net))
    vehicle_lanes = [element.geometry for element, admits_vehicles in pieces if admits_vehicles]
    return roads_over_footways([element for element, _ in pieces], vehicle_lanes)


def _net_pieces(net) -> Iterator[tuple[MapElement, bool]]:
    """Each map element of the net, and whether it is a normal lane that admits a vehicle a
    pedestrian must keep clear of (those take ground from footways: roads_over_footways)."""
    road_nodes: set[str] = set()
    for edge in net.getEdges(withInternal=True):
        function = edge.getFunction()
        if function == "internal":
            continue  # junction interiors are covered by the junction's own shape below
        for lane in edge.getLanes():
            if function == "walkingarea":
                polygon = _valid_polygon(lane.getShape())
                if polygon is not None:
                    yield MapElement(Label.SIDEWALK, f"walkingarea:{edge.getID()}", polygon), False
                continue
            if function == "crossing":
                polygon = lane_polygon(lane.getShape(), lane.getWidth())
                if polygon is not None:
                    yield MapElement(Label.CROSSWALK, f"crossing:{edge.getID()}", polygon), False
                continue
            label = lane_label(lane.getPermissions())
            width_m = lane.getWidth()
            if label is Label.SIDEWALK:
                width_m = max(width_m, MIN_SIDEWALK_WIDTH_M)
            else:
                road_nodes.add(edge.getFromNode().getID())
                road_nodes.add(edge.getToNode().getID())
            polygon = lane_polygon(lane.getShape(), width_m)
            if polygon is not None:
                admits_vehicles = bool(lane.getPermissions() & ROAD_VEHICLE_CLASSES)
                yield MapElement(label, street_key(edge), polygon), admits_vehicles
    for node in net.getNodes():
        if node.getID() in road_nodes:
            polygon = _valid_polygon(node.getShape())
            if polygon is not None:
                yield MapElement(Label.ROAD, f"junction:{node.getID()}", polygon), False


def roads_over_footways(
    elements: list[MapElement], vehicle_lanes: list[Polygon]
) -> list[MapElement]:
    """Sidewalk lanes less the ground they share with ``vehicle_lanes``.

    Painted sidewalk-over-road, a footway mapped on top of a carriageway would read as
    sidewalk where cars drive (village: 43 footway lanes over motor lanes, about 1100 m2;
    a car passed a robot standing on one in the measured runs). Only lanes of vehicles a
    pedestrian must keep clear of (:data:`ROAD_VEHICLE_CLASSES`) take ground from a
    footway: a cycleway drawn beside or over one is a pedestrian's neighbour, as in the
    SUMO bridge. Junction areas are left alone: walking areas and sidewalks meet them at
    the kerb by design and cover their corners.
    """
    if not vehicle_lanes:
        return elements
    tree = shapely.STRtree(vehicle_lanes)
    result = []
    for element in elements:
        if element.label is Label.SIDEWALK and element.segment_key.startswith("street:"):
            overlapping = tree.query(element.geometry, predicate="intersects")
            if len(overlapping):
                shared = shapely.union_all([vehicle_lanes[i] for i in overlapping])
                rest = _polygonal(element.geometry.difference(shared))
                if rest is None:
                    continue  # the whole footway lies on the road
                element = MapElement(element.label, element.segment_key, rest)
        result.append(element)
    return result


def _polygonal(geometry) -> Polygon | MultiPolygon | None:
    """The areal part of a shapely result (differences may leave lines and points)."""
    parts = [
        g
        for g in getattr(geometry, "geoms", [geometry])
        if g.geom_type in ("Polygon", "MultiPolygon")
    ]
    if not parts:
        return None
    polygon = shapely.union_all(parts)
    return None if polygon.is_empty or polygon.area <= 0 else polygon


def polygon_elements(poly_path: Path | None) -> Iterator[MapElement]:
    """Grass and building polygons of a SUMO polygon file; other types are ignored."""
    if poly_path is None:
        return
    import sumolib

    if not Path(poly_path).is_file():
        raise MapError(f"polygon file {poly_path} does not exist")
    try:
        polygons = sumolib.shapes.polygon.read(str(poly_path), includeTaz=False)
    except Exception as error:
        raise MapError(f"cannot read polygon file {poly_path}: {error}") from None
    for poly in polygons:
        label = POLYGON_LABELS.get(poly.type)
        if label is None:
            continue
        polygon = _valid_polygon(poly.shape)
        if polygon is not None:
            yield MapElement(label, f"poly:{poly.id}", polygon)


def _valid_polygon(shape) -> Polygon | MultiPolygon | None:
    points = [(float(x), float(y)) for x, y, *_ in shape]
    if len(points) < 3:
        return None
    polygon = Polygon(points)
    if polygon.is_valid:
        return None if polygon.is_empty or polygon.area <= 0 else polygon
    return _polygonal(shapely.make_valid(polygon))


# --- the grid ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Grid:
    """Cell geometry of the raster: origin (lower-left corner) [m], resolution [m], shape."""

    origin_x_m: float
    origin_y_m: float
    resolution_m: float
    rows: int
    cols: int

    @staticmethod
    def covering(bounds_m: tuple[float, float, float, float], resolution_m: float) -> Grid:
        xmin, ymin, xmax, ymax = bounds_m
        if not resolution_m > 0:
            raise MapError(f"resolution_m must be positive, got {resolution_m}")
        # Snap the origin to whole cells so that the same net always gives the same grid.
        x0 = np.floor(xmin / resolution_m) * resolution_m
        y0 = np.floor(ymin / resolution_m) * resolution_m
        cols = int(np.ceil((xmax - x0) / resolution_m))
        rows = int(np.ceil((ymax - y0) / resolution_m))
        if rows * cols > 400_000_000:
            raise MapError(
                f"a {cols} x {rows} grid at {resolution_m} m is too large; use a coarser resolution"
            )
        return Grid(float(x0), float(y0), float(resolution_m), max(rows, 1), max(cols, 1))


def polygon_cells(
    geometry: Polygon | MultiPolygon, grid: Grid
) -> tuple[int, int, np.ndarray] | None:
    """Cells whose centres lie inside ``geometry``: (row0, col0, mask over its bounding box).

    Winding-number scanline: every ring edge adds +1 or -1 (by direction) to the first cell
    right of where it crosses a row's centre line; a running sum along the row then gives
    each centre's winding number, non-zero inside. Holes and overlapping parts come out
    right without a special case.
    """
    xmin, ymin, xmax, ymax = geometry.bounds
    r = grid.resolution_m
    row0 = max(int(np.floor((ymin - grid.origin_y_m) / r - 0.5)) + 1, 0)
    row1 = min(int(np.floor((ymax - grid.origin_y_m) / r - 0.5)), grid.rows - 1)
    col0 = max(int(np.ceil((xmin - grid.origin_x_m) / r - 0.5)), 0)
    col1 = min(int(np.floor((xmax - grid.origin_x_m) / r - 0.5)), grid.cols - 1)
    if row1 < row0 or col1 < col0:
        return None
    height, width = row1 - row0 + 1, col1 - col0 + 1

    edges = _ring_edges(geometry)
    x_a, y_a, x_b, y_b = edges.T
    # Cell-centre rows crossed by each edge: centres y_c with min(y) <= y_c < max(y).
    low = np.minimum(y_a, y_b)
    high = np.maximum(y_a, y_b)
    first = np.ceil((low - grid.origin_y_m) / r - 0.5).astype(np.int64)
    last = np.ceil((high - grid.origin_y_m) / r - 0.5).astype(np.int64) - 1
    first = np.maximum(first, row0)
    last = np.minimum(last, row1)
    counts = np.maximum(last - first + 1, 0)
    total = int(counts.sum())
    if total == 0:
        return None
    edge_index = np.repeat(np.arange(len(edges)), counts)
    offsets = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
    rows = first[edge_index] + offsets
    y_centre = grid.origin_y_m + (rows + 0.5) * r
    xa, ya, xb, yb = x_a[edge_index], y_a[edge_index], x_b[edge_index], y_b[edge_index]
    x_cross = xa + (y_centre - ya) * (xb - xa) / (yb - ya)
    direction = np.where(yb > ya, 1, -1)
    # The first cell whose centre is right of the crossing starts counting this edge.
    cols = np.ceil((x_cross - grid.origin_x_m) / r - 0.5).astype(np.int64)
    cols = np.clip(cols, col0, col1 + 1) - col0
    flat = (rows - row0) * (width + 1) + cols
    winding = np.bincount(flat, weights=direction, minlength=height * (width + 1))
    winding = np.cumsum(winding.reshape(height, width + 1)[:, :width], axis=1)
    return row0, col0, winding != 0


def _ring_edges(geometry: Polygon | MultiPolygon) -> np.ndarray:
    """All ring edges (x_a, y_a, x_b, y_b) with exteriors and holes oppositely oriented."""
    parts = geometry.geoms if isinstance(geometry, MultiPolygon) else [geometry]
    chunks = []
    for part in parts:
        part = shapely.geometry.polygon.orient(part, sign=1.0)
        for ring in (part.exterior, *part.interiors):
            coords = np.asarray(ring.coords, dtype=float)[:, :2]
            chunks.append(np.hstack([coords[:-1], coords[1:]]))
    edges = np.vstack(chunks)
    return edges[edges[:, 1] != edges[:, 3]]  # horizontal edges cross no row centre


# --- putting it together ------------------------------------------------------------------


def rasterise_elements(
    elements: list[MapElement],
    resolution_m: float,
    bounds_m: tuple[float, float, float, float] | None = None,
    margin_m: float = DEFAULT_MARGIN_M,
    metadata: dict | None = None,
) -> SemanticMap:
    """Paint elements into a label grid (and segment grid) covering ``bounds_m``.

    Without ``bounds_m`` the grid covers the elements other than polygons plus ``margin_m``
    (a park polygon reaching far out of town does not stretch the map).
    """
    if not elements:
        raise MapError("nothing to rasterise: the net has no lanes, crossings or walking areas")
    if bounds_m is None:
        bounds_m = network_bounds(elements, margin_m)
    grid = Grid.covering(bounds_m, resolution_m)
    labels = np.full((grid.rows, grid.cols), Label.UNKNOWN, dtype=np.uint8)
    segments = np.full((grid.rows, grid.cols), -1, dtype=np.int32)
    segment_ids: dict[str, int] = {}
    rank = {label: i for i, label in enumerate(PAINT_ORDER)}
    for element in sorted(elements, key=lambda e: rank[e.label]):  # stable: net order kept
        filled = polygon_cells(element.geometry, grid)
        if filled is None:
            continue
        row0, col0, mask = filled
        segment = segment_ids.setdefault(element.segment_key, len(segment_ids))
        window = (slice(row0, row0 + mask.shape[0]), slice(col0, col0 + mask.shape[1]))
        labels[window][mask] = element.label
        segments[window][mask] = segment
    meta = dict(metadata or {})
    meta["segment_ids"] = list(segment_ids)
    return SemanticMap(
        labels, grid.resolution_m, (grid.origin_x_m, grid.origin_y_m), meta, segments
    )


def network_bounds(
    elements: list[MapElement], margin_m: float
) -> tuple[float, float, float, float]:
    network = [e for e in elements if not e.segment_key.startswith("poly:")] or elements
    bounds = np.array([e.geometry.bounds for e in network])
    return (
        float(bounds[:, 0].min() - margin_m),
        float(bounds[:, 1].min() - margin_m),
        float(bounds[:, 2].max() + margin_m),
        float(bounds[:, 3].max() + margin_m),
    )


def load_elements(net_files: NetFiles) -> list[MapElement]:
    """Every map element of a net folder: net lanes, junctions, crossings, polygons."""
    net = read_net(net_files.net_path)
    elements = list(net_elements(net))
    elements.extend(polygon_elements(net_files.poly_path))
    return elements


def rasterise_net(
    net_files: NetFiles,
    resolution_m: float = 0.5,
    margin_m: float = DEFAULT_MARGIN_M,
) -> SemanticMap:
    """The semantic map of a net folder at ``resolution_m``."""
    elements = load_elements(net_files)
    metadata = {
        "net": net_files.name,
        "net_file": net_files.net_path.name,
        "poly_file": net_files.poly_path.name if net_files.poly_path else None,
        "source_digest": source_digest(net_files),
    }
    return rasterise_elements(elements, resolution_m, margin_m=margin_m, metadata=metadata)


def source_digest(net_files: NetFiles) -> str:
    """A digest of the net and polygon files and of how they are read (READING_VERSION):
    a cached raster is valid while it matches."""
    digest = hashlib.sha256(f"reading {READING_VERSION}\n".encode())
    for path in (net_files.net_path, net_files.poly_path):
        if path is not None and Path(path).is_file():
            digest.update(Path(path).read_bytes())
    return digest.hexdigest()[:16]


def cache_path(
    net_files: NetFiles, kind: str, cache_dir: str | Path | None, digest: str | None = None
) -> Path:
    """``<cache root>/<net name>-<source digest>.<kind>``: nets of one name in different
    folders, or one net before and after an edit, never share a cache file."""
    digest = digest if digest is not None else source_digest(net_files)
    return cache_root(cache_dir) / f"{net_files.name}-{digest}.{kind}"


def cached_semantic_map(
    net_files: NetFiles,
    resolution_m: float = 0.5,
    cache_dir: str | Path | None = None,
) -> SemanticMap:
    """Load the net's semantic map from the cache, rasterising (and caching) if stale.

    The cache file is ``<cache root>/<name>-<digest>.semantic-<res>m.npz``, the digest of
    the net and polygon files (:func:`source_digest`), which the map records too; the root
    is ``cache_dir`` or else :func:`rcr_sumo.caches.cache_root`'s choice.
    """
    digest = source_digest(net_files)
    path = cache_path(net_files, f"semantic-{resolution_m:g}m.npz", cache_dir, digest)
    if path.is_file():
        try:
            cached = SemanticMap.load(path)
        except MapError:
            cached = None  # unreadable or of an older format: rasterise again
        if cached is not None and cached.metadata.get("source_digest") == digest:
            if cached.resolution_m == resolution_m:
                return cached
    semantic = rasterise_net(net_files, resolution_m)
    semantic.save(path)
    return semantic
