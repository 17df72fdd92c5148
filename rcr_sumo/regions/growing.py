"""Region growing: cells of one label clustered into named, local regions (paper Fig. 3).

A region is a 4-connected component of cells that share one *region key*:

    (label, segment, tile)

- ``label`` is the cell's :class:`~rcr_sumo.maps.semantic_map.Label`;
- ``segment`` is the map element the cell belongs to (``-1`` where there is none). On a
  rasterised town it should be an *instance* id (see :func:`split_instances`): one sidewalk,
  one carriageway, one crossing, one park, as an instance-segmenting sensor reports them. It
  keeps regions local: a town's road area is one connected blob, but each street stretch and
  each junction is a region of its own;
- ``tile`` is the cell's square in a fixed tiling of the map (``tile_size_m``, anchored at the
  map's origin). It bounds every region's extent (a big park, a long street, a map without a
  segment layer) and, being fixed, never moves a region's name.

Names are ``<label>_<number>`` (``road_12``, ``crosswalk_3``), valid LTL propositions, with

    number = (segment + 1) * n_tiles + tile

(``n_tiles`` is fixed by the grid's geometry, which an agent's map shares with its world's).
Should one key's cells fall apart into several pieces, the pieces after the first (ordered
by their first cell, row-major) are named ``<label>_<number>_<piece>``; with instance ids
that needs one instance to leave a tile and come back into it. So a name does not depend on
the order regions were discovered in: an agent that has seen part of the town names what it
has seen as the full map does, and a region keeps its name while sensing grows it (what a
relaxed region such as ``crosswalk_3`` needs).

Cells without a region: buildings, and UNKNOWN cells the agent *knows* to be void (seen,
nothing walkable there). UNKNOWN cells not yet seen form ``unknown_<n>`` regions; they carry
no class proposition, so constraints such as ``G(!road)`` hold in them: the planner is
optimistic about what it has not seen.

Because no region crosses a tile border, :class:`RegionGrower` recomputes only the tiles a
sensor update touched (and the adjacencies along their borders): partial sensing stays cheap
on a whole town.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from itertools import chain

import numpy as np
from scipy import ndimage

from rcr_sumo.errors import MapError, require_positive
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.regions.instances import split_instances as split_instances  # re-exported

NO_REGION = -1
_LOCAL_BITS = 14  # a tile has at most 2**14 components (checked)
_LOCAL_MASK = (1 << _LOCAL_BITS) - 1
# Regions touch when two of their cells share a side. (Cells meeting only at a corner do not
# make a transition: the grid path does not cut corners, so it could not take it.)
_FORWARD_OFFSETS_4 = ((0, 1), (1, 0))
_N_LABELS = len(Label)
_CROSS = ndimage.generate_binary_structure(2, 1)  # 4-connectivity


@dataclass(frozen=True)
class RegionConfig:
    """How cells are grouped into regions."""

    tile_size_m: float = 50.0  # bound on a region's extent; no region spans two tiles
    use_segments: bool = True  # split by the map's segment layer where it has one

    def __post_init__(self) -> None:
        require_positive(self, "tile_size_m")


@dataclass(frozen=True)
class Region:
    """One region: a connected set of cells with one label, segment and tile."""

    name: str  # stable LTL proposition, e.g. "road_12"
    number: int  # (segment + 1) * n_tiles + tile
    piece: int  # 0, or the rank of this piece among the pieces of one key
    label: Label
    segment: int  # map element (instance) id, -1 for none
    tile: int
    cell_count: int
    area_m2: float
    centre_xy_m: tuple[float, float]

    @property
    def class_name(self) -> str:
        """The region's class proposition (``road``, ``sidewalk``, ``unknown``...)."""
        return self.label.key

    @property
    def instance_name(self) -> str:
        """The proposition shared by all pieces of this region's key, e.g. ``road_12`` for
        both ``road_12`` and ``road_12_1``: what a relaxation names. Pieces are an artefact of
        the raster (two parts of one street touching at a corner) and of sensing (a street
        seen in parts); a piece's rank can change when cells are sensed, its key cannot."""
        return f"{self.label.key}_{self.number}"


@dataclass(frozen=True)
class Adjacency:
    """Two regions that touch (cells sharing a side), with their shared boundary."""

    first: int  # region index, first < second
    second: int
    boundary_cells: int  # number of touching cell pairs
    boundary_xy_m: tuple[float, float]  # mean midpoint of the touching cell pairs


@dataclass(frozen=True)
class AdjacencyArrays:
    """All adjacencies as parallel arrays (see :class:`Adjacency` for the meaning)."""

    first: np.ndarray
    second: np.ndarray
    boundary_cells: np.ndarray
    boundary_x_m: np.ndarray
    boundary_y_m: np.ndarray


@dataclass(frozen=True)
class RegionMap:
    """The regions of one semantic map, with a cell -> region lookup.

    Region *indices* (positions in ``regions``) are only valid for this RegionMap; names
    are stable across recomputation.
    """

    semantic_map: SemanticMap
    regions: tuple[Region, ...]
    adjacency: AdjacencyArrays
    # Cells and codes (tile << _LOCAL_BITS | local id, -1 none) are kept tile by tile: a
    # regrow makes new arrays for the tiles it touched and shares the others' (read-only)
    # with the previous map, so it copies no whole-map array.
    _tiles: Mapping[int, _TileRegions]
    _tiling: _Tiling
    _tile_offsets: np.ndarray  # index of the first region of each tile

    @cached_property
    def index_of_name(self) -> dict[str, int]:
        return {region.name: i for i, region in enumerate(self.regions)}

    @cached_property
    def indices_of_instance(self) -> dict[str, tuple[int, ...]]:
        """Region indices by :attr:`Region.instance_name` (all pieces of one key)."""
        out: dict[str, list[int]] = {}
        for i, region in enumerate(self.regions):
            out.setdefault(region.instance_name, []).append(i)
        return {name: tuple(indices) for name, indices in out.items()}

    @cached_property
    def region_of_cell(self) -> np.ndarray:
        """int32 (rows, cols): region index of every cell, -1 none (built on first use)."""
        rows, cols = self.semantic_map.shape
        out = self._index_of_codes(self._codes_in(0, rows, 0, cols))
        out.setflags(write=False)
        return out

    @property
    def adjacencies(self) -> tuple[Adjacency, ...]:
        a = self.adjacency
        return tuple(
            Adjacency(int(f), int(s), int(c), (float(x), float(y)))
            for f, s, c, x, y in zip(
                a.first, a.second, a.boundary_cells, a.boundary_x_m, a.boundary_y_m, strict=True
            )
        )

    def region(self, name: str) -> Region:
        try:
            return self.regions[self.index_of_name[name]]
        except KeyError:
            raise MapError(f"no region named {name!r}") from None

    def cells_of(self, index: int) -> np.ndarray:
        """Flat cell indices (``row * cols + col``) of region ``index``, row-major."""
        # the last tile whose first region is at or before ``index`` (empty tiles skipped)
        tile = int(np.searchsorted(self._tile_offsets, index, side="right")) - 1
        part = self._tiles[tile]
        local = index - int(self._tile_offsets[tile])
        return part.cells[part.offsets[local] : part.offsets[local + 1]]

    def index_at_cells(self, row, col) -> np.ndarray:
        """Region indices of cells (arrays; -1 off the map or no region)."""
        smap = self.semantic_map
        row, col = np.asarray(row), np.asarray(col)
        inside = smap.contains_cell(row, col)
        codes = np.where(
            inside, self._codes_at(np.where(inside, row, 0), np.where(inside, col, 0)), -1
        )
        return self._index_of_codes(codes)

    def region_at(self, x_m: float, y_m: float) -> Region | None:
        """The region holding point (x, y), or None (off the map, building, void)."""
        index = int(self.index_at_cells(*self.semantic_map.cell_of(x_m, y_m)))
        return None if index == NO_REGION else self.regions[index]

    def nearest_region(self, x_m: float, y_m: float, max_distance_m: float) -> Region | None:
        """The region at (x, y), else the one with the nearest cell within ``max_distance_m``."""
        found = self.region_at(x_m, y_m)
        if found is not None:
            return found
        smap = self.semantic_map
        row, col = (int(v) for v in smap.cell_of(x_m, y_m))
        reach = int(np.ceil(max_distance_m / smap.resolution_m))
        rows, cols = smap.shape
        r0, r1 = max(0, row - reach), min(rows, row + reach + 1)
        c0, c1 = max(0, col - reach), min(cols, col + reach + 1)
        if r0 >= r1 or c0 >= c1:
            return None
        window = self._codes_in(r0, r1, c0, c1)
        wr, wc = np.nonzero(window >= 0)
        if wr.size == 0:
            return None
        distance_sq = (wr + r0 - row) ** 2 + (wc + c0 - col) ** 2
        best = int(np.argmin(distance_sq))
        if distance_sq[best] * smap.resolution_m**2 > max_distance_m**2:
            return None
        return self.regions[int(self._index_of_codes(window[wr[best], wc[best]]))]

    def _codes_at(self, row: np.ndarray, col: np.ndarray) -> np.ndarray:
        """The codes of cells on the map (arrays), read from their tiles."""
        t, n_x = self._tiling.tile_cells, self._tiling.n_x
        tile = (row // t) * n_x + col // t
        out = np.empty(np.shape(row), np.int32)
        for one in np.unique(tile):
            here = tile == one
            out[here] = self._tiles[int(one)].codes[row[here] % t, col[here] % t]
        return out

    def _codes_in(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        """The codes of a window of the map (a new array), put together from its tiles."""
        tiling = self._tiling
        out = np.empty((r1 - r0, c1 - c0), np.int32)
        for tile in tiling.tiles_touching((slice(r0, r1), slice(c0, c1))):
            rows, cols = tiling.window(tile)
            ra, rb = max(r0, rows.start), min(r1, rows.stop)
            ca, cb = max(c0, cols.start), min(c1, cols.stop)
            codes = self._tiles[tile].codes
            out[ra - r0 : rb - r0, ca - c0 : cb - c0] = codes[
                ra - rows.start : rb - rows.start, ca - cols.start : cb - cols.start
            ]
        return out

    def _index_of_codes(self, codes) -> np.ndarray:
        codes = np.asarray(codes)
        valid = codes >= 0
        safe = np.where(valid, codes, 0)
        index = self._tile_offsets[safe >> _LOCAL_BITS] + (safe & _LOCAL_MASK)
        return np.where(valid, index, NO_REGION).astype(np.int32)


def grow_regions(
    semantic_map: SemanticMap,
    config: RegionConfig = RegionConfig(),
    known: np.ndarray | None = None,
) -> RegionMap:
    """Cluster the map's cells into regions (see the module docstring for keys and names).

    ``known`` marks the cells the agent has seen (None: all of them, the ``full`` mode).
    """
    return RegionGrower(config).grow(semantic_map, known)


@dataclass(frozen=True)
class _TileRegions:
    """The regions of one tile, in their tile-local order."""

    regions: tuple[Region, ...]
    cells: np.ndarray  # global flat cell indices grouped by local region
    offsets: np.ndarray  # local region i owns cells[offsets[i]:offsets[i+1]]
    codes: np.ndarray  # int32, the tile's window: tile << _LOCAL_BITS | local id, -1 none


@dataclass(frozen=True)
class _TileAdjacency:
    """Touching code pairs whose first cell lies in this tile."""

    first: np.ndarray  # codes, first < second
    second: np.ndarray
    count: np.ndarray
    sum_x: np.ndarray
    sum_y: np.ndarray


class RegionGrower:
    """Grows regions tile by tile and keeps them, so later maps recompute only changed tiles.

    ``grow(map, known, changed)`` with ``changed`` = the (row slice, col slice) window where
    labels, segments or ``known`` differ from the previous call; None recomputes everything.
    ``changed_cells`` (bool, the window's shape) narrows it to the cells that differ: a tile
    the window touches but none of them lies in keeps its regions as they are.
    The grower assumes one grid geometry; a map of another shape starts afresh.
    """

    def __init__(self, config: RegionConfig = RegionConfig()):
        self.config = config
        self._geometry = None
        self._tiles: dict[int, _TileRegions] = {}
        self._tile_adjacency: dict[int, _TileAdjacency] = {}
        self._codes: np.ndarray | None = None

    def grow(
        self,
        semantic_map: SemanticMap,
        known: np.ndarray | None = None,
        changed: tuple[slice, slice] | None = None,
        changed_cells: np.ndarray | None = None,
    ) -> RegionMap:
        if known is not None and np.shape(known) != semantic_map.shape:
            raise MapError(
                f"known mask shape {np.shape(known)} differs from map {semantic_map.shape}"
            )
        geometry = (semantic_map.shape, semantic_map.resolution_m, semantic_map.origin_xy_m)
        if geometry != self._geometry or self._codes is None:
            self._reset(semantic_map, geometry)
            changed = None
        tiling = self._tiling
        if changed is None:
            dirty = tiling.all_tiles()
        else:
            dirty = tiling.tiles_touching(changed, changed_cells)
        for tile in dirty:
            self._grow_tile(semantic_map, known, tile)
        for tile in tiling.with_backward_neighbours(dirty):
            self._tile_adjacency[tile] = self._adjacency_of_tile(semantic_map, tile)
        return self._assemble(semantic_map)

    # --- per tile ----------------------------------------------------------------------
    def _reset(self, semantic_map: SemanticMap, geometry) -> None:
        self._geometry = geometry
        self._tiling = _Tiling(semantic_map, self.config.tile_size_m)
        self._tiles = {}
        self._tile_adjacency = {}
        self._codes = np.full(semantic_map.shape, -1, np.int32)

    def _grow_tile(self, semantic_map: SemanticMap, known, tile: int) -> None:
        window = self._tiling.window(tile)
        labels = semantic_map.labels[window]
        if self.config.use_segments and semantic_map.segments is not None:
            segments = semantic_map.segments[window].astype(np.int64)
        else:
            segments = np.full(labels.shape, -1, np.int64)
        seen = np.ones(labels.shape, bool) if known is None else np.asarray(known[window], bool)
        has_region = (labels != Label.BUILDING) & ~((labels == Label.UNKNOWN) & seen)
        n_tiles = self._tiling.n_tiles
        key = ((segments + 1) * n_tiles + tile) * _N_LABELS + labels
        key = np.where(has_region, key, -1)
        local, comp_key, comp_rank = _components_by_key(key)
        if len(comp_key) > _LOCAL_MASK:
            raise MapError("a tile holds too many regions; use a smaller tile_size_m")
        codes = np.where(local >= 0, (tile << _LOCAL_BITS) | local, -1).astype(np.int32)
        codes.setflags(write=False)
        self._codes[window] = codes
        self._tiles[tile] = _tile_regions(
            semantic_map, window, local, comp_key, comp_rank, n_tiles, codes
        )

    def _adjacency_of_tile(self, semantic_map: SemanticMap, tile: int) -> _TileAdjacency:
        rows, cols = semantic_map.shape
        r_slice, c_slice = self._tiling.window(tile)
        codes = self._codes
        firsts, seconds, xs, ys = [], [], [], []
        for dr, dc in _FORWARD_OFFSETS_4:
            ra0, ra1 = r_slice.start, min(r_slice.stop, rows - dr)
            ca0, ca1 = max(c_slice.start, -dc), min(c_slice.stop, cols - dc)
            if ra0 >= ra1 or ca0 >= ca1:
                continue
            a = codes[ra0:ra1, ca0:ca1]
            b = codes[ra0 + dr : ra1 + dr, ca0 + dc : ca1 + dc]
            touching = (a != b) & (a >= 0) & (b >= 0)
            tr, tc = np.nonzero(touching)
            if tr.size == 0:
                continue
            av, bv = a[tr, tc], b[tr, tc]
            firsts.append(np.minimum(av, bv))
            seconds.append(np.maximum(av, bv))
            x, y = semantic_map.cell_centre(tr + ra0 + dr / 2, tc + ca0 + dc / 2)
            xs.append(x)
            ys.append(y)
        if not firsts:
            empty = np.zeros(0, np.int64)
            return _TileAdjacency(empty, empty, empty, empty.astype(float), empty.astype(float))
        first = np.concatenate(firsts).astype(np.int64)
        second = np.concatenate(seconds).astype(np.int64)
        pair, inverse = np.unique((first << 32) | second, return_inverse=True)
        return _TileAdjacency(
            pair >> 32,
            pair & 0xFFFFFFFF,
            np.bincount(inverse),
            np.bincount(inverse, weights=np.concatenate(xs)),
            np.bincount(inverse, weights=np.concatenate(ys)),
        )

    # --- the whole map -----------------------------------------------------------------
    def _assemble(self, semantic_map: SemanticMap) -> RegionMap:
        tiling = self._tiling
        counts = np.zeros(tiling.n_tiles, np.int64)
        for tile, found in self._tiles.items():
            counts[tile] = len(found.regions)
        tile_offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
        tiles = dict(sorted(self._tiles.items()))
        regions = tuple(chain.from_iterable(t.regions for t in tiles.values()))
        adjacency = self._merged_adjacency(tile_offsets)
        return RegionMap(semantic_map, regions, adjacency, tiles, tiling, tile_offsets)

    def _merged_adjacency(self, tile_offsets: np.ndarray) -> AdjacencyArrays:
        parts = [a for a in self._tile_adjacency.values() if a.first.size]
        if not parts:
            empty = np.zeros(0, np.int64)
            return AdjacencyArrays(empty, empty, empty, empty.astype(float), empty.astype(float))
        first = np.concatenate([p.first for p in parts])
        second = np.concatenate([p.second for p in parts])
        # A pair can touch in two tiles (along a border); sum its parts.
        pair, inverse = np.unique((first << 32) | second, return_inverse=True)
        count = np.bincount(inverse, weights=np.concatenate([p.count for p in parts]))
        sum_x = np.bincount(inverse, weights=np.concatenate([p.sum_x for p in parts]))
        sum_y = np.bincount(inverse, weights=np.concatenate([p.sum_y for p in parts]))

        def index(code):
            return tile_offsets[code >> _LOCAL_BITS] + (code & _LOCAL_MASK)

        a, b = index(pair >> 32), index(pair & 0xFFFFFFFF)
        return AdjacencyArrays(
            np.minimum(a, b), np.maximum(a, b), count.astype(np.int64), sum_x / count, sum_y / count
        )


@dataclass(frozen=True)
class _Tiling:
    """The fixed square tiling of one grid geometry."""

    rows: int
    cols: int
    tile_cells: int
    n_x: int
    n_y: int

    def __init__(self, semantic_map: SemanticMap, tile_size_m: float):
        rows, cols = semantic_map.shape
        tile_cells = max(1, int(round(tile_size_m / semantic_map.resolution_m)))
        object.__setattr__(self, "rows", rows)
        object.__setattr__(self, "cols", cols)
        object.__setattr__(self, "tile_cells", tile_cells)
        object.__setattr__(self, "n_x", -(-cols // tile_cells))
        object.__setattr__(self, "n_y", -(-rows // tile_cells))

    @property
    def n_tiles(self) -> int:
        return self.n_x * self.n_y

    def all_tiles(self) -> list[int]:
        return list(range(self.n_tiles))

    def window(self, tile: int) -> tuple[slice, slice]:
        ty, tx = divmod(tile, self.n_x)
        t = self.tile_cells
        return slice(ty * t, min(self.rows, (ty + 1) * t)), slice(
            tx * t, min(self.cols, (tx + 1) * t)
        )

    def tiles_touching(
        self, window: tuple[slice, slice], cells: np.ndarray | None = None
    ) -> list[int]:
        """The tiles the window overlaps; with ``cells`` (bool, the window's shape), only
        those holding one of its True cells."""
        r_slice, c_slice = window
        wr0, wc0 = r_slice.start or 0, c_slice.start or 0
        r0, r1 = max(0, wr0), min(self.rows, r_slice.stop or self.rows)
        c0, c1 = max(0, wc0), min(self.cols, c_slice.stop or self.cols)
        if r0 >= r1 or c0 >= c1:
            return []
        t = self.tile_cells
        tiles = []
        for ty in range(r0 // t, (r1 - 1) // t + 1):
            for tx in range(c0 // t, (c1 - 1) // t + 1):
                if cells is not None:
                    rows = slice(max(r0, ty * t) - wr0, min(r1, (ty + 1) * t) - wr0)
                    cols = slice(max(c0, tx * t) - wc0, min(c1, (tx + 1) * t) - wc0)
                    if not cells[rows, cols].any():
                        continue
                tiles.append(ty * self.n_x + tx)
        return tiles

    def with_backward_neighbours(self, tiles) -> list[int]:
        """The tiles plus those whose forward cell pairs reach into them.

        Forward pairs go one column right or one row on (``_FORWARD_OFFSETS_4``), so only
        the tile to the left and the one a row back hold pairs ending in a tile; any other
        tile's pairs, recomputed, would come out as they were.
        """
        out = set()
        for tile in tiles:
            ty, tx = divmod(tile, self.n_x)
            for dy, dx in ((0, 0), (0, -1), (-1, 0)):
                y, x = ty + dy, tx + dx
                if 0 <= y < self.n_y and 0 <= x < self.n_x:
                    out.add(y * self.n_x + x)
        return sorted(out)


def _components_by_key(key: np.ndarray) -> tuple[np.ndarray, list[int], list[int]]:
    """4-connected components of equal key >= 0 in a tile, numbered key by key.

    Returns the local component grid (-1 none) and each component's key and rank among the
    components of its key (ndimage numbers components in raster order of their first cell).
    """
    local = np.full(key.shape, -1, np.int64)
    comp_key: list[int] = []
    comp_rank: list[int] = []
    lowest, highest = int(key.min()), int(key.max())
    if lowest == highest:  # one key (an unseen or uniform tile): no sorting needed
        if lowest < 0:
            return local, comp_key, comp_rank
        labelled, count = ndimage.label(np.ones(key.shape, bool), structure=_CROSS)
        return labelled.astype(np.int64) - 1, [lowest] * count, list(range(count))
    # One labelling for all keys: on a grid of twice the resolution, a cell sits at (2r, 2c)
    # and the point between two side neighbours is set only when they share a key, so
    # 4-connected pieces there are the pieces of equal key here. A piece's first point in
    # raster order is one of its cells, so ndimage numbers pieces in the raster order of
    # their first cell, as it would key by key.
    h, w = key.shape
    has = key >= 0
    fine = np.zeros((2 * h - 1, 2 * w - 1), bool)
    fine[::2, ::2] = has
    fine[::2, 1::2] = has[:, :-1] & (key[:, :-1] == key[:, 1:])
    fine[1::2, ::2] = has[:-1, :] & (key[:-1, :] == key[1:, :])
    labelled, count = ndimage.label(fine, structure=_CROSS)
    piece = labelled[::2, ::2].astype(np.int64) - 1  # -1 where no key
    piece_key = np.empty(count, np.int64)
    piece_key[piece[has]] = key[has]  # all cells of a piece share its key
    # numbered key by key (ascending), in raster order within a key
    order = np.argsort(piece_key, kind="stable")
    number = np.empty(count, np.int64)
    number[order] = np.arange(count)
    local[has] = number[piece[has]]
    sorted_keys = piece_key[order]
    first_of_key = np.flatnonzero(np.concatenate([[True], sorted_keys[1:] != sorted_keys[:-1]]))
    sizes = np.diff(np.concatenate([first_of_key, [count]]))
    comp_rank = (np.arange(count) - np.repeat(first_of_key, sizes)).tolist()
    return local, sorted_keys.tolist(), comp_rank


def _tile_regions(semantic_map, window, local, comp_key, comp_rank, n_tiles, codes) -> _TileRegions:
    n = len(comp_key)
    if n == 0:
        return _TileRegions((), np.zeros(0, np.int64), np.zeros(1, np.int64), codes)
    cols = semantic_map.shape[1]
    r_slice, c_slice = window
    lr, lc = np.nonzero(local >= 0)
    comp = local[lr, lc]
    order = np.argsort(comp, kind="stable")  # row-major inside each region
    rows_g, cols_g = lr[order] + r_slice.start, lc[order] + c_slice.start
    cells = rows_g * cols + cols_g
    counts = np.bincount(comp, minlength=n)
    offsets = np.concatenate([[0], np.cumsum(counts)])
    xs, ys = semantic_map.cell_centre(rows_g, cols_g)
    centre_x = np.add.reduceat(xs, offsets[:-1]) / counts
    centre_y = np.add.reduceat(ys, offsets[:-1]) / counts
    cell_m2 = semantic_map.resolution_m**2
    regions = []
    for i in range(n):
        key, rank = comp_key[i], comp_rank[i]
        label = Label(key % _N_LABELS)
        number = key // _N_LABELS  # == (segment + 1) * n_tiles + tile
        regions.append(
            Region(
                name=f"{label.key}_{number}" if rank == 0 else f"{label.key}_{number}_{rank}",
                number=number,
                piece=rank,
                label=label,
                segment=number // n_tiles - 1,
                tile=number % n_tiles,
                cell_count=int(counts[i]),
                area_m2=float(counts[i]) * cell_m2,
                centre_xy_m=(float(centre_x[i]), float(centre_y[i])),
            )
        )
    return _TileRegions(tuple(regions), cells, offsets, codes)
