"""The synthetic ``grid`` town: a netgenerate grid with lawns (and two buildings) in its blocks.

netgenerate makes streets with sidewalks, crossings, walking areas and traffic lights but no
polygons; a town without grass would never exercise the grass label. Each block's interior
(what the sidewalks enclose) becomes a ``grass`` polygon; a few blocks get a ``building`` in
their middle so that every label occurs in the fixture.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import shapely
from shapely.geometry import Polygon as ShapelyPolygon
from shapely.geometry import box

from rcr_sumo.errors import ConversionError
from rcr_sumo.maps.convert_polygons import Polygon
from rcr_sumo.sumo_tools import run_program

# Interior faces smaller than this are slivers between lane buffers, not blocks.
_MIN_BLOCK_AREA_M2 = 50.0
# A building covers this fraction of its block's width and height (centred).
_BUILDING_FRACTION = 0.4
# Blocks (in south-to-north, west-to-east order) whose middle holds a building.
_BUILDING_EVERY_NTH_BLOCK = 4
_BUILDING_FIRST_BLOCK = 1


@dataclass(frozen=True)
class GridSpec:
    """Shape of the synthetic town: junctions per side, block length, lanes per direction."""

    junctions: int = 4
    block_length_m: float = 100.0
    lanes_per_direction: int = 1


def netgenerate_args(spec: GridSpec, net_name: str) -> list[str]:
    """netgenerate's argument list for ``spec``, writing ``net_name`` in the working dir."""
    return [
        "netgenerate",
        "--grid",
        "--grid.number", str(spec.junctions),
        "--grid.length", f"{spec.block_length_m:g}",
        "--default.lanenumber", str(spec.lanes_per_direction),
        "--sidewalks.guess",
        "--crossings.guess",
        "--walkingareas",
        "--tls.guess",
        # One lane each way at 13.9 m/s sums to 55.6 m/s at a 4-way junction, below
        # netgenerate's default threshold (69): without this the grid gets no lights.
        "--tls.guess.threshold", "40",
        "--seed", "1",  # nothing random is used, but fix it so runs never differ
        "--output-file", net_name,
    ]  # fmt: skip


def generate_grid_net(spec: GridSpec, folder: Path, net_name: str) -> Path:
    """Run netgenerate inside ``folder`` (relative names keep temp paths out of the header)."""
    if spec.junctions < 2 or spec.block_length_m <= 20:
        raise ConversionError(
            f"a grid needs at least 2 junctions per side and blocks longer than 20 m, "
            f"got {spec.junctions} and {spec.block_length_m:g} m"
        )
    run_program(
        netgenerate_args(spec, net_name),
        error_type=ConversionError,
        what="building the grid net",
        cwd=folder,
    )
    return folder / net_name


def _paved_area(net) -> shapely.Geometry:
    """Union of all that is not lawn: lanes (roads, sidewalks), junctions, walking areas."""
    pieces = []
    for edge in net.getEdges(withInternal=True):
        for lane in edge.getLanes():
            line = shapely.LineString(lane.getShape())
            pieces.append(line.buffer(lane.getWidth() / 2.0, cap_style="flat"))
        if edge.getFunction() == "walkingarea":
            pieces.append(ShapelyPolygon(edge.getShape()).buffer(0))
    for node in net.getNodes():
        shape = node.getShape()
        if len(shape) >= 3:
            pieces.append(ShapelyPolygon(shape).buffer(0))
    return shapely.union_all(pieces)


def block_interiors(net) -> list[ShapelyPolygon]:
    """Faces fully enclosed by the paved area, ordered south-to-north, then west-to-east."""
    paved = _paved_area(net)
    west, south, east, north = paved.bounds
    frame = box(west - 1.0, south - 1.0, east + 1.0, north + 1.0)
    # What is left of the frame is the outside (touching the frame) plus the enclosed blocks.
    rest = frame.difference(paved)
    parts = list(rest.geoms) if hasattr(rest, "geoms") else [rest]
    outside = frame.exterior
    blocks = [
        part for part in parts
        if part.area >= _MIN_BLOCK_AREA_M2 and not part.intersects(outside)
    ]  # fmt: skip
    return sorted(blocks, key=lambda p: (round(p.centroid.y, 1), round(p.centroid.x, 1)))


def _building_in(block: ShapelyPolygon) -> ShapelyPolygon:
    west, south, east, north = block.bounds
    cx, cy = (west + east) / 2.0, (south + north) / 2.0
    half_w = (east - west) * _BUILDING_FRACTION / 2.0
    half_h = (north - south) * _BUILDING_FRACTION / 2.0
    return box(cx - half_w, cy - half_h, cx + half_w, cy + half_h)


def _rings_of(geometry: ShapelyPolygon) -> tuple[tuple[float, float], ...]:
    return tuple((float(x), float(y)) for x, y in geometry.exterior.coords)


def grid_polygons(net) -> list[Polygon]:
    """Grass polygons for every block, and buildings in every few blocks.

    A block with a building is split into grass pieces around it, so polygons never overlap
    and a SUMO polygon (which has no holes) can describe them.
    """
    polygons: list[Polygon] = []
    for index, block in enumerate(block_interiors(net)):
        has_building = index % _BUILDING_EVERY_NTH_BLOCK == _BUILDING_FIRST_BLOCK
        if not has_building:
            polygons.append(Polygon(f"grass_{index}", "grass", _rings_of(block)))
            continue
        building = _building_in(block)
        polygons.append(Polygon(f"building_{index}", "building", _rings_of(building)))
        # Cut the ring of lawn around the building into two holeless halves (west, east).
        cx = building.centroid.x
        west, south, east, north = block.bounds
        for side, half in (("w", box(west, south, cx, north)), ("e", box(cx, south, east, north))):
            lawn = block.intersection(half).difference(building)
            lawn_parts = list(lawn.geoms) if hasattr(lawn, "geoms") else [lawn]
            for part_index, part in enumerate(p for p in lawn_parts if p.area >= 1.0):
                polygons.append(
                    Polygon(f"grass_{index}{side}{part_index}", "grass", _rings_of(part))
                )
    return polygons
