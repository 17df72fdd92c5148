"""A town's ground, rasterised where it is needed: whole if the town is small, else by area.

:class:`TownMap` answers an episode's questions about its net without ever rasterising a
big town whole: the map of the area around a start and goal (:mod:`rcr_sumo.maps.area`),
cached per area and keyed by the net's content, and the map of any window (for sampling
endpoints). The net's elements (lanes, crossings, walking areas, polygons) are read once
and cached as WKB beside the maps, so a second episode reads no net at all.

An area's map is the whole map's grid cut to the area: the grid origin is snapped to whole
cells as the whole map's is, so every cell of the area is the same cell, painted by the
same elements in the same order (``tests/maps/test_town.py`` checks it).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import shapely

from rcr_sumo.errors import MapError
from rcr_sumo.files import atomic_write
from rcr_sumo.maps.area import (
    AreaConfig,
    Bounds,
    area_km2,
    area_text,
    clip,
    contains,
    episode_area,
    net_box,
)
from rcr_sumo.maps.nets import NetFiles
from rcr_sumo.maps.rasterise import (
    DEFAULT_MARGIN_M,
    MapElement,
    cache_path,
    cached_semantic_map,
    load_elements,
    network_bounds,
    rasterise_elements,
    source_digest,
)
from rcr_sumo.maps.semantic_map import Label, SemanticMap

ELEMENTS_FORMAT = 1
# An episode's area (or a sampling window) of more cells than this is refused: 40 million
# cells (10 km2 at 0.5 m) is some 200 MB of labels and segments before its instances and
# regions, far beyond any pair's neighbourhood (a 400 m pair's area is about 1.3 km2).
MAX_AREA_CELLS = 40_000_000


class TownMap:
    """One net's ground at one resolution, for episodes (see the module's docstring)."""

    def __init__(
        self,
        net_files: NetFiles,
        resolution_m: float,
        config: AreaConfig = AreaConfig(),  # noqa: B008 (frozen: one shared default is safe)
        cache_dir: str | Path | None = None,
    ):
        self.net_files, self.resolution_m, self.config = net_files, resolution_m, config
        self._cache_dir = cache_dir
        self.digest = source_digest(net_files)
        try:
            box_m = net_box(net_files.net_path)
        except MapError:
            box_m = None  # no net's header: reading it whole says what is wrong with it
        # a small town is mapped whole, as it always was (its episodes stay the same)
        self.whole = box_m is None or area_km2(box_m) <= config.whole_town_max_km2
        self._elements: list[MapElement] | None = None
        self._element_bounds: np.ndarray | None = None
        self._town_bounds: Bounds | None = None

    # --- maps -----------------------------------------------------------------------------
    def whole_map(self) -> SemanticMap:
        return cached_semantic_map(self.net_files, self.resolution_m, self._cache_dir)

    def episode_map(
        self, start_xy_m: tuple[float, float], goal_xy_m: tuple[float, float]
    ) -> SemanticMap:
        """The map an episode from ``start_xy_m`` to ``goal_xy_m`` runs on: the whole town's
        if it is small or the area would cover it, else its area's (cached)."""
        if self.whole:
            return self.whole_map()
        area = episode_area(start_xy_m, goal_xy_m, self.config)
        town = self.town_bounds()
        if contains(area, town) and self._cells(town) <= MAX_AREA_CELLS:
            return self.whole_map()  # (a town too big for that refuses the area below)
        return self.area_map(area)

    def area_map(self, area: Bounds) -> SemanticMap:
        """The map of ``area`` (cut to the town), cached by net content, resolution and area."""
        tag = "_".join(f"{v:.0f}" for v in area)
        path = self._cache_file(f"semantic-{self.resolution_m:g}m-area-{tag}.npz")
        if path.is_file():
            try:
                cached = SemanticMap.load(path)
                if cached.metadata.get("source_digest") == self.digest:
                    return cached
            except MapError:
                pass  # unreadable: rasterise again
        semantic = self.map_of(area)
        semantic.save(path)
        return semantic

    def map_of(self, bounds: Bounds) -> SemanticMap:
        """The ground within ``bounds`` (cut to the town's map), rasterised now."""
        bounds = clip(bounds, self.town_bounds())
        cells = self._cells(bounds)
        if cells > MAX_AREA_CELLS:
            raise MapError(
                f"the area to map ({area_text(bounds)}, {area_km2(bounds):.1f} km2) is "
                f"{cells / 1e6:.0f} million cells at {self.resolution_m:g} m, more than the "
                f"{MAX_AREA_CELLS / 1e6:.0f} million an episode maps: place start and goal "
                "nearer each other, or lower [area] margin_factor"
            )
        elements = self.elements()
        lo_x, lo_y, hi_x, hi_y = self._element_bounds.T  # (per element, read once)
        near = (hi_x >= bounds[0]) & (lo_x <= bounds[2]) & (hi_y >= bounds[1]) & (lo_y <= bounds[3])
        chosen = [elements[i] for i in np.flatnonzero(near)]  # net order kept
        metadata = {
            "net": self.net_files.name,
            "net_file": self.net_files.net_path.name,
            "poly_file": self.net_files.poly_path.name if self.net_files.poly_path else None,
            "source_digest": self.digest,
            "area_m": list(bounds),
            "town_m": list(self.town_bounds()),
        }
        if not chosen:
            raise MapError(f"{self.net_files.name}: nothing is mapped within {bounds}")
        return rasterise_elements(chosen, self.resolution_m, bounds_m=bounds, metadata=metadata)

    def _cells(self, bounds: Bounds) -> float:
        return area_km2(bounds) * 1e6 / self.resolution_m**2

    def town_bounds(self) -> Bounds:
        """The whole map's bounds (what :func:`rasterise_net` would cover)."""
        if self._town_bounds is None:
            self._town_bounds = network_bounds(self.elements(), DEFAULT_MARGIN_M)
        return self._town_bounds

    # --- the net's elements, cached ----------------------------------------------------------
    def elements(self) -> list[MapElement]:
        if self._elements is None:
            self._elements = self._cached_elements()
            self._element_bounds = np.array([e.geometry.bounds for e in self._elements])
        return self._elements

    def sidewalk_elements(self) -> list[MapElement]:
        return [e for e in self.elements() if e.label is Label.SIDEWALK]

    def _cache_file(self, kind: str) -> Path:
        return cache_path(self.net_files, kind, self._cache_dir, self.digest)

    def _cached_elements(self) -> list[MapElement]:
        path = self._cache_file("elements.npz")
        if path.is_file():
            try:
                return _read_elements(path)
            except (OSError, ValueError, KeyError):
                pass  # unreadable: read the net again
        elements = load_elements(self.net_files)
        _write_elements(path, elements)
        return elements


def _write_elements(path: Path, elements: list[MapElement]) -> None:
    blobs = shapely.to_wkb([e.geometry for e in elements])
    sizes = np.array([len(b) for b in blobs], np.int64)
    header = {
        "format": ELEMENTS_FORMAT,
        "labels": [int(e.label) for e in elements],
        "keys": [e.segment_key for e in elements],
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path) as out:
        np.savez_compressed(
            out,
            wkb=np.frombuffer(b"".join(blobs), np.uint8),
            sizes=sizes,
            header=np.array(json.dumps(header)),
        )


def _read_elements(path: Path) -> list[MapElement]:
    with np.load(path, allow_pickle=False) as data:
        header = json.loads(str(data["header"]))
        if header.get("format") != ELEMENTS_FORMAT:
            raise ValueError("another format")
        raw, sizes = data["wkb"].tobytes(), data["sizes"]
    ends = np.cumsum(sizes)
    blobs = [raw[end - size : end] for end, size in zip(ends, sizes, strict=True)]
    geometries = shapely.from_wkb(blobs)
    return [
        MapElement(Label(label), key, geometry)
        for label, key, geometry in zip(header["labels"], header["keys"], geometries, strict=True)
    ]
