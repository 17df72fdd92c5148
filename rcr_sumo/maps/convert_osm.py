"""OpenStreetMap input: any OSM file (XML, gzipped XML, PBF) to plain OSM XML, optionally cropped.

netconvert and polyconvert read only OSM XML, so every OSM input passes through pyosmium once;
that also checks the file is really OSM (osmium refuses anything else) and counts its ways.

Cropping keeps *complete ways*: every way with at least one node inside the box is kept with
all its nodes (like ``osmium extract -s complete_ways``), so streets and building outlines
crossing the border are not cut into pieces with missing nodes. Relations (multipolygon parks)
are kept when one of their members is.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import osmium

from rcr_sumo.errors import InputError


@dataclass(frozen=True)
class LonLatBox:
    """A crop box in WGS84 degrees."""

    west: float
    south: float
    east: float
    north: float

    @staticmethod
    def parse(text: str) -> LonLatBox:
        """Parse ``WEST,SOUTH,EAST,NORTH`` (degrees); raise :class:`InputError` if malformed."""
        values = _four_numbers(text, "--bbox")
        box = LonLatBox(*values)
        if not (-180 <= box.west < box.east <= 180 and -90 <= box.south < box.north <= 90):
            raise InputError(
                f"--bbox {text!r} is not WEST,SOUTH,EAST,NORTH in degrees with WEST < EAST and "
                "SOUTH < NORTH (e.g. 14.24,51.43,14.26,51.44)"
            )
        return box

    def as_option(self) -> str:
        """The box as netconvert's ``--keep-edges.in-geo-boundary`` value."""
        return f"{self.west!r},{self.south!r},{self.east!r},{self.north!r}"

    def contains(self, lon: float, lat: float) -> bool:
        return self.west <= lon <= self.east and self.south <= lat <= self.north


def _four_numbers(text: str, option: str) -> tuple[float, float, float, float]:
    parts = text.split(",")
    try:
        values = tuple(float(part) for part in parts)
    except ValueError:
        values = ()
    if len(values) != 4:
        raise InputError(
            f"{option} {text!r} must be four comma-separated numbers WEST,SOUTH,EAST,NORTH"
        )
    return values  # type: ignore[return-value]


@dataclass(frozen=True)
class OsmCounts:
    nodes: int
    ways: int
    relations: int


def osmium_file(path: Path, kind: str) -> osmium.io.File:
    """An osmium file handle with an explicit format (names like ``x.osm.xml`` confuse osmium)."""
    return osmium.io.File(str(path), kind)


def _objects_to_keep(source: osmium.io.File, box: LonLatBox) -> tuple[set[int], set[int], set[int]]:
    """Node, way and relation ids of a complete-ways crop (one pass: OSM files are sorted)."""
    inside_nodes: set[int] = set()
    nodes: set[int] = set()
    ways: set[int] = set()
    relations: set[int] = set()
    for obj in osmium.FileProcessor(source):
        if obj.is_node():
            if obj.location.valid() and box.contains(obj.location.lon, obj.location.lat):
                inside_nodes.add(obj.id)
        elif obj.is_way():
            refs = [ref.ref for ref in obj.nodes]
            if any(ref in inside_nodes for ref in refs):
                ways.add(obj.id)
                nodes.update(refs)
        elif obj.is_relation():
            if any(_member_kept(member, inside_nodes, ways) for member in obj.members):
                relations.add(obj.id)
    return nodes | inside_nodes, ways, relations


def _member_kept(member, nodes: set[int], ways: set[int]) -> bool:
    if member.type == "n":
        return member.ref in nodes
    if member.type == "w":
        return member.ref in ways
    return False


def write_osm_xml(source_path: Path, kind: str, target: Path, box: LonLatBox | None) -> OsmCounts:
    """Copy (and crop to ``box``) ``source_path`` into OSM XML ``target``; count what was written.

    Raise :class:`InputError` when osmium cannot read the file (not OSM, truncated...).
    """
    source = osmium_file(source_path, kind)
    try:
        keep = _objects_to_keep(source, box) if box is not None else None
        return _copy_objects(source, target, keep)
    except RuntimeError as error:  # osmium reports parse errors as RuntimeError
        raise InputError(
            f"{source_path} is not a readable OpenStreetMap file ({error}); give an .osm, "
            ".osm.gz or .osm.pbf export"
        ) from error


def _copy_objects(
    source: osmium.io.File, target: Path, keep: tuple[set[int], set[int], set[int]] | None
) -> OsmCounts:
    counts = {"n": 0, "w": 0, "r": 0}
    writer = osmium.SimpleWriter(osmium.io.File(str(target), "osm"), overwrite=True)
    try:
        for obj in osmium.FileProcessor(source):
            kind = obj.type_str()
            if keep is not None and obj.id not in keep["nwr".index(kind)]:
                continue
            writer.add(obj)
            counts[kind] += 1
    finally:
        writer.close()
    return OsmCounts(nodes=counts["n"], ways=counts["w"], relations=counts["r"])
