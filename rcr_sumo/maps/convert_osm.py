"""OpenStreetMap input: any OSM file (XML, gzipped XML, PBF) to plain OSM XML, clipped to a box.

netconvert and polyconvert read only OSM XML, so every OSM input passes through pyosmium once;
that also checks the file is really OSM (osmium refuses anything else) and counts its ways.

The box is ``--bbox`` if given, else the extract's own bounds (its header's ``<bounds>`` or
PBF bbox): an extract keeps whole every way with a node inside its bounds, and a road that
runs on to a node 20 km away would stretch the town by as much. Within the box:

- *network ways* (streets, footways, railways: the tags netconvert imports) are clipped to
  the box, cut at its border with a new node there (:mod:`rcr_sumo.maps.convert_clip`); a
  way leaving and re-entering becomes several ways;
- every other way (buildings, parks, relation members) with a node inside is kept whole
  (like ``osmium extract -s complete_ways``), so outlines crossing the border stay closed;
  polyconvert's ``--prune.in-net`` drops what lies outside the net;
- relations are kept when one of their members is.

A file without a box is copied whole, as before.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import osmium

from rcr_sumo.errors import InputError
from rcr_sumo.maps.convert_clip import LonLatBox, clip_line

# Keys of the ways netconvert's OSM typemaps turn into edges (osmNetconvert*.typ.xml ids
# are KEY.VALUE); only these are clipped at the box's border.
NETWORK_KEYS = frozenset(
    {"highway", "railway", "route", "aeroway", "aerialway", "cycleway", "waterway", "busway"}
)


@dataclass(frozen=True)
class OsmCounts:
    nodes: int
    ways: int
    relations: int


def osmium_file(path: Path, kind: str) -> osmium.io.File:
    """An osmium file handle with an explicit format (names like ``x.osm.xml`` confuse osmium)."""
    return osmium.io.File(str(path), kind)


def header_box(source_path: Path, kind: str) -> LonLatBox | None:
    """The extract's own bounds (``<bounds>`` of OSM XML, the bbox of a PBF), if it has any."""
    only_header = osmium.osm.osm_entity_bits.NOTHING
    try:
        reader = osmium.io.Reader(osmium_file(source_path, kind), only_header)
        try:
            box = reader.header().box()
        finally:
            reader.close()
    except RuntimeError as error:  # osmium reports parse errors as RuntimeError
        raise _unreadable(source_path, error) from error
    if not box.valid():
        return None
    (west, south), (east, north) = (
        (box.bottom_left.lon, box.bottom_left.lat),
        (box.top_right.lon, box.top_right.lat),
    )
    if not (west < east and south < north):  # a single point: nothing to clip to
        return None
    return LonLatBox(west, south, east, north)


@dataclass
class _Crop:
    """What the clipped copy keeps: found by the first pass, written by the second."""

    box: LonLatBox
    nodes: set[int] = field(default_factory=set)  # original nodes to write
    border: dict[tuple[float, float], int] = field(default_factory=dict)  # new nodes by place
    whole_ways: set[int] = field(default_factory=set)
    pieces: dict[int, list[list[int]]] = field(default_factory=dict)  # clipped network ways
    relations: set[int] = field(default_factory=set)
    max_node_id: int = 0
    max_way_id: int = 0

    def border_node(self, lon: float, lat: float) -> int:
        """The id of the new node at a border point; one per place, numbered after the file's."""
        place = (round(lon, 7), round(lat, 7))  # OSM's precision: two ways meet at one node
        if place not in self.border:
            self.border[place] = self.max_node_id + 1 + len(self.border)
        return self.border[place]


def _plan_crop(source: osmium.io.File, box: LonLatBox) -> _Crop:
    """First pass (with node locations): which nodes, ways and relations survive, and how."""
    crop = _Crop(box)
    seen_way = False
    for obj in osmium.FileProcessor(source).with_locations():
        if obj.is_node():
            if seen_way:  # new node ids would collide with ids still to come
                raise InputError(
                    "the OSM file is not sorted (a node after a way); sort it with "
                    "'osmium sort' and convert again"
                )
            crop.max_node_id = max(crop.max_node_id, obj.id)
            if obj.location.valid() and box.contains(obj.location.lon, obj.location.lat):
                crop.nodes.add(obj.id)
        elif obj.is_way():
            seen_way = True
            crop.max_way_id = max(crop.max_way_id, obj.id)
            _plan_way(crop, obj)
        elif obj.is_relation():
            if any(_member_kept(member, crop) for member in obj.members):
                crop.relations.add(obj.id)
    return crop


def _plan_way(crop: _Crop, way) -> None:
    refs = [node.ref for node in way.nodes]
    if any(tag.k in NETWORK_KEYS for tag in way.tags):
        points = [
            (node.location.lon, node.location.lat) if node.location.valid() else None
            for node in way.nodes
        ]
        pieces = clip_line(refs, points, crop.box, crop.border_node)
        if pieces:
            crop.pieces[way.id] = pieces
            crop.nodes.update(ref for piece in pieces for ref in piece if ref <= crop.max_node_id)
    elif any(ref in crop.nodes for ref in refs):
        crop.whole_ways.add(way.id)
        crop.nodes.update(refs)


def _member_kept(member, crop: _Crop) -> bool:
    if member.type == "n":
        return member.ref in crop.nodes
    if member.type == "w":
        return member.ref in crop.whole_ways or member.ref in crop.pieces
    return False


def _unreadable(source_path: Path, error: Exception) -> InputError:
    return InputError(
        f"{source_path} is not a readable OpenStreetMap file ({error}); give an .osm, "
        ".osm.gz or .osm.pbf export"
    )


def write_osm_xml(source_path: Path, kind: str, target: Path, box: LonLatBox | None) -> OsmCounts:
    """Copy ``source_path`` into OSM XML ``target``, clipped to ``box`` if given; count it.

    Raise :class:`InputError` when osmium cannot read the file (not OSM, truncated...).
    """
    source = osmium_file(source_path, kind)
    try:
        crop = _plan_crop(source, box) if box is not None else None
        return _copy_objects(source, target, crop)
    except RuntimeError as error:  # osmium reports parse errors as RuntimeError
        raise _unreadable(source_path, error) from error


class _SortedWriter:
    """Writes nodes, then ways, then relations, with each section's new objects at its end."""

    def __init__(self, target: Path, crop: _Crop | None) -> None:
        self.writer = osmium.SimpleWriter(osmium.io.File(str(target), "osm"), overwrite=True)
        self.crop = crop
        self.counts = {"n": 0, "w": 0, "r": 0}
        self.section = "n"
        self.extra_ways: list[osmium.osm.mutable.Way] = []

    def add(self, obj, kind: str) -> None:
        while self.section != kind and self.section != "r":
            self._end_section()
        self.writer.add(obj)
        self.counts[kind] += 1

    def _end_section(self) -> None:
        """Append the section's new objects (ids above every original one) and move on."""
        if self.crop is not None and self.section == "n":
            for (lon, lat), node_id in self.crop.border.items():
                self.writer.add(osmium.osm.mutable.Node(id=node_id, location=(lon, lat)))
                self.counts["n"] += 1
        elif self.section == "w":
            for way in self.extra_ways:
                self.writer.add(way)
                self.counts["w"] += 1
        self.section = "w" if self.section == "n" else "r"

    def close(self) -> OsmCounts:
        while self.section != "r":
            self._end_section()
        self.writer.close()
        return OsmCounts(nodes=self.counts["n"], ways=self.counts["w"], relations=self.counts["r"])


def _copy_objects(source: osmium.io.File, target: Path, crop: _Crop | None) -> OsmCounts:
    out = _SortedWriter(target, crop)
    try:
        for obj in osmium.FileProcessor(source):
            kind = obj.type_str()
            if crop is None:
                out.add(obj, kind)
            elif kind == "n" and obj.id in crop.nodes:
                out.add(obj, kind)
            elif kind == "w":
                _copy_way(obj, crop, out)
            elif kind == "r" and obj.id in crop.relations:
                out.add(obj, kind)
    finally:
        counts = out.close()
    return counts


def _copy_way(way, crop: _Crop, out: _SortedWriter) -> None:
    if way.id in crop.whole_ways:
        out.add(way, "w")
        return
    pieces = crop.pieces.get(way.id)
    if not pieces:
        return
    out.add(way.replace(nodes=pieces[0]), "w")  # the first piece keeps the way's id
    tags = {tag.k: tag.v for tag in way.tags}  # the way object is only valid in this loop
    for piece in pieces[1:]:
        new_id = crop.max_way_id + 1 + len(out.extra_ways)
        out.extra_ways.append(osmium.osm.mutable.Way(id=new_id, nodes=piece, tags=tags))
