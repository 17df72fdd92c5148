"""Polygon files of a net folder: only ``grass`` and ``building`` polygons, gzipped XML.

The rasteriser reads a polygon's ``type`` as a semantic label key, so the files written here
hold exactly those two types; everything else polyconvert knows (water, parking, POIs...) is
dropped. Files are written byte-for-byte reproducibly (sorted ids, fixed gzip mtime) so a
rebuilt net can be compared with the shipped one.
"""

from __future__ import annotations

import gzip
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from rcr_sumo.errors import ConversionError

POLYGON_TYPES = ("grass", "building")

# Colours only matter for sumo-gui; the rasteriser uses ``type``.
_COLOURS = {"grass": "0.55,0.77,0.42", "building": "0.80,0.70,0.70"}
# Buildings are drawn above grass when both are shown in sumo-gui.
_LAYERS = {"grass": "-2", "building": "-1"}


@dataclass(frozen=True)
class Polygon:
    """One closed polygon in the net's x/y frame [m]; ``shape`` lists its corners."""

    id: str
    type: str
    shape: tuple[tuple[float, float], ...]


def _shape_text(shape: Iterable[tuple[float, float]]) -> str:
    return " ".join(f"{x:.2f},{y:.2f}" for x, y in shape)


def write_polygons(path: Path, polygons: Iterable[Polygon]) -> int:
    """Write ``polygons`` as a SUMO additional file (gzipped if ``path`` ends in .gz).

    Returns the number written. Types other than ``grass``/``building`` are a bug here.
    """
    root = ET.Element("additional")
    count = 0
    for polygon in sorted(polygons, key=lambda p: p.id):
        if polygon.type not in POLYGON_TYPES:
            raise ValueError(f"polygon type {polygon.type!r} is not a label key")
        ET.SubElement(
            root,
            "poly",
            {
                "id": polygon.id,
                "type": polygon.type,
                "color": _COLOURS[polygon.type],
                "fill": "1",
                "layer": _LAYERS[polygon.type],
                "shape": _shape_text(polygon.shape),
            },
        )
        count += 1
    ET.indent(root, space="    ")
    data = b'<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, encoding="utf-8") + b"\n"
    if path.name.endswith(".gz"):
        # mtime=0 and no file name in the header: the same polygons give the same bytes.
        with open(path, "wb") as raw:
            with gzip.GzipFile(filename="", mode="wb", fileobj=raw, mtime=0) as compressed:
                compressed.write(data)
    else:
        path.write_bytes(data)
    return count


def _parse_shape(text: str) -> tuple[tuple[float, float], ...]:
    points = []
    for pair in text.split():
        x, y = pair.split(",")[:2]
        points.append((float(x), float(y)))
    return tuple(points)


def read_label_polygons(path: Path) -> list[Polygon]:
    """The ``grass``/``building`` polygons of a SUMO polygon file; other types are skipped."""
    try:
        opener = gzip.open if path.name.endswith(".gz") else open
        with opener(path, "rb") as stream:
            tree = ET.parse(stream)
    except (OSError, ET.ParseError) as error:
        raise ConversionError(f"cannot read polygon file {path}: {error}") from error
    polygons = []
    for element in tree.getroot().iter("poly"):
        kind = element.get("type", "")
        if kind not in POLYGON_TYPES:
            continue
        shape = _parse_shape(element.get("shape", ""))
        # Fewer than 3 corners is a line (an unclosed OSM way), not an area.
        if len(shape) >= 3:
            polygons.append(Polygon(element.get("id", ""), kind, shape))
    return polygons
