"""Semantic maps of big towns within a memory budget: a coarser overview, or a part of it.

A town of 9 x 8 km at 0.5 m is 300 million cells; its raster alone (a label byte and a
segment id per cell) needs 1.5 GB. ``rcr-sumo map`` therefore

- chooses the resolution to fit a budget: the requested one if the raster fits, else the
  finest coarser one from the ladder 1, 2, 4, 5, 10, 20, 40, 50... times the requested one
  (whole multiples keep the coarse cells aligned with the fine ones);
- draws a part (``--bbox`` in the net's x/y metres) at the requested resolution: the same
  cells, with the same labels, as that part of the whole map at that resolution.

The estimate (:func:`raster_bytes`) counts what :func:`rcr_sumo.maps.rasterise.rasterise_elements`
allocates: the label and segment grids, and the largest transient of filling one element.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rcr_sumo.errors import InputError, MapError
from rcr_sumo.maps.nets import NetFiles
from rcr_sumo.maps.rasterise import (
    DEFAULT_MARGIN_M,
    MapElement,
    cache_path,
    network_bounds,  # the whole map's extent, by the rasteriser's own rule
    rasterise_elements,
    source_digest,
)
from rcr_sumo.maps.semantic_map import SemanticMap

# rasterise_elements: a uint8 label and an int32 segment id per cell of the grid.
GRID_BYTES_PER_CELL = 5
# polygon_cells over one element's bounding box: float64 winding counts, their float64
# running sums and the boolean mask.
FILL_BYTES_PER_CELL = 17
# Resolution steps, as multiples of the requested resolution (then times 10, 100, ...).
LADDER = (1, 2, 4, 5)
LADDER_DECADES = 4  # up to 5000 times the requested resolution


@dataclass(frozen=True)
class XYBox:
    """An area in a net's x/y metres."""

    xmin: float
    ymin: float
    xmax: float
    ymax: float

    @staticmethod
    def parse(text: str, option: str = "--bbox") -> XYBox:
        """``XMIN,YMIN,XMAX,YMAX`` (metres); raise :class:`InputError` if malformed."""
        parts = text.split(",")
        try:
            values = [float(part) for part in parts]
        except ValueError:
            values = []
        if len(values) != 4 or not all(math.isfinite(v) for v in values):
            raise InputError(
                f"{option} {text!r} must be four comma-separated numbers XMIN,YMIN,XMAX,YMAX "
                "(metres in the net's x/y frame)"
            )
        box = XYBox(*values)
        if not (box.xmin < box.xmax and box.ymin < box.ymax):
            raise InputError(f"{option} {text!r} needs XMIN < XMAX and YMIN < YMAX")
        return box

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        return self.xmin, self.ymin, self.xmax, self.ymax

    def intersection(self, other: XYBox) -> XYBox | None:
        box = XYBox(
            max(self.xmin, other.xmin),
            max(self.ymin, other.ymin),
            min(self.xmax, other.xmax),
            min(self.ymax, other.ymax),
        )
        return box if box.xmin < box.xmax and box.ymin < box.ymax else None


def town_area(elements: list[MapElement], margin_m: float = DEFAULT_MARGIN_M) -> XYBox:
    """The area the whole map covers (the net plus its margin; polygons do not stretch it)."""
    if not elements:
        raise MapError("nothing to rasterise: the net has no lanes, crossings or walking areas")
    return XYBox(*network_bounds(elements, margin_m))


def part_of_town(town: XYBox, bbox: XYBox, text: str) -> XYBox:
    """``bbox`` cut to the town's area; :class:`InputError` if it lies wholly outside."""
    part = bbox.intersection(town)
    if part is None:
        raise InputError(
            f"--bbox {text!r} lies outside the net, whose map covers x {town.xmin:.0f} to "
            f"{town.xmax:.0f} m and y {town.ymin:.0f} to {town.ymax:.0f} m"
        )
    return part


def elements_in(elements: list[MapElement], area: XYBox) -> list[MapElement]:
    """The elements whose bounding boxes meet ``area`` (the others paint no cell of it)."""
    return [e for e in elements if _boxes_meet(e.geometry.bounds, area)]


def _boxes_meet(bounds: tuple[float, float, float, float], area: XYBox) -> bool:
    xmin, ymin, xmax, ymax = bounds
    return xmin <= area.xmax and xmax >= area.xmin and ymin <= area.ymax and ymax >= area.ymin


def _grid_shape(area: XYBox, resolution_m: float) -> tuple[int, int]:
    """Rows and columns of the grid covering ``area`` (origin snapped as Grid.covering does)."""
    x0 = math.floor(area.xmin / resolution_m) * resolution_m
    y0 = math.floor(area.ymin / resolution_m) * resolution_m
    cols = max(math.ceil((area.xmax - x0) / resolution_m), 1)
    rows = max(math.ceil((area.ymax - y0) / resolution_m), 1)
    return rows, cols


def raster_bytes(elements: list[MapElement], area: XYBox, resolution_m: float) -> int:
    """Bytes rasterising ``elements`` over ``area`` at ``resolution_m`` needs at its peak."""
    rows, cols = _grid_shape(area, resolution_m)
    if not elements:
        return rows * cols * GRID_BYTES_PER_CELL
    bounds = np.array([e.geometry.bounds for e in elements])
    # An element fills at most its bounding box cut to the grid (plus a column, and a row).
    widths = np.minimum(bounds[:, 2], area.xmax) - np.maximum(bounds[:, 0], area.xmin)
    heights = np.minimum(bounds[:, 3], area.ymax) - np.maximum(bounds[:, 1], area.ymin)
    box_cells = (np.maximum(widths, 0) / resolution_m + 2) * (
        np.maximum(heights, 0) / resolution_m + 2
    )
    largest = min(float(box_cells.max()), float((rows + 2) * (cols + 2)))
    return int(rows * cols * GRID_BYTES_PER_CELL + largest * FILL_BYTES_PER_CELL)


def resolution_ladder(requested_m: float) -> list[float]:
    """The requested resolution and its coarser multiples, finest first."""
    return [requested_m * step * 10**decade for decade in range(LADDER_DECADES) for step in LADDER]


def fitting_resolution(
    elements: list[MapElement], area: XYBox, requested_m: float, available_bytes: float
) -> float | None:
    """The finest resolution of the ladder whose raster fits ``available_bytes``, or None."""
    for resolution_m in resolution_ladder(requested_m):
        if raster_bytes(elements, area, resolution_m) <= available_bytes:
            return resolution_m
    return None


def net_metadata(net_files: NetFiles, digest: str) -> dict:
    """The metadata :func:`rcr_sumo.maps.rasterise.rasterise_net` gives a whole net's map."""
    return {
        "net": net_files.name,
        "net_file": net_files.net_path.name,
        "poly_file": net_files.poly_path.name if net_files.poly_path else None,
        "source_digest": digest,
    }


def whole_town_map(
    net_files: NetFiles,
    elements: list[MapElement],
    resolution_m: float,
    cache_dir: str | Path | None,
) -> SemanticMap:
    """The whole net's map (as ``rasterise_net`` makes it), from the cache when it is valid.

    ``cache_dir`` None skips the cache. A cached map is the file ``cached_semantic_map``
    reads and writes, so episodes reuse a map drawn here and the other way round.
    """
    digest = source_digest(net_files)
    path = None
    if cache_dir is not None:
        path = cache_path(net_files, f"semantic-{resolution_m:g}m.npz", cache_dir, digest)
        cached = _valid_cached(path, digest, resolution_m)
        if cached is not None:
            return cached
    semantic = rasterise_elements(elements, resolution_m, metadata=net_metadata(net_files, digest))
    if path is not None:
        semantic.save(path)
    return semantic


def _valid_cached(path: Path, digest: str, resolution_m: float) -> SemanticMap | None:
    if not path.is_file():
        return None
    try:
        cached = SemanticMap.load(path)
    except MapError:
        return None  # unreadable or of an older format: rasterise again
    if cached.metadata.get("source_digest") != digest or cached.resolution_m != resolution_m:
        return None
    return cached


def part_map(
    net_files: NetFiles, elements: list[MapElement], part: XYBox, resolution_m: float
) -> SemanticMap:
    """The map of ``part`` (net x/y metres): the whole map's cells there, nothing else."""
    inside = elements_in(elements, part)
    if not inside:
        raise InputError(
            f"--bbox: x {part.xmin:.0f}..{part.xmax:.0f} m, y {part.ymin:.0f}..{part.ymax:.0f} m "
            "of the net's map hold no lane, crossing, walking area or polygon; choose an area "
            "with streets"
        )
    metadata = net_metadata(net_files, source_digest(net_files))
    metadata["bbox_m"] = list(part.bounds)
    return rasterise_elements(inside, resolution_m, bounds_m=part.bounds, metadata=metadata)
