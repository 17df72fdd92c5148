"""The global path: a cost map of the plan's regions, grid Dijkstra, line-of-sight smoothing.

The robot's centre may use only the cells of the regions it is given (the *corridor*: the
task plan's regions, and the neighbours the task lets it enter, see
:func:`rcr_sumo.planning.task_plan.corridor_regions`); every other cell (other classes,
buildings, void, regions the plan does not touch) is an obstacle. Cells closer to an
obstacle than the robot's radius cost more (inflation), so the path keeps the robot's body
inside its regions where they are wide enough, and still exists where they are not (a
narrow sidewalk is walked, not declared impassable).

The grid graph is 8-connected without corner cutting, built with numpy on the corridor's
bounding window only, and searched with ``scipy.sparse.csgraph.dijkstra`` (C). A plan that
must visit several regions in turn (``F(a & F b)``) becomes one Dijkstra leg per waypoint.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from rcr_sumo.errors import (
    PlanningError,
    require,
    require_finite,
    require_non_negative,
    require_positive,
)
from rcr_sumo.maps.semantic_map import Label
from rcr_sumo.regions.growing import RegionMap
from rcr_sumo.regions.transition_system import TransitionSystem

_FORWARD_OFFSETS_8 = ((0, 1), (1, -1), (1, 0), (1, 1))  # by target index, see _grid_graph


@dataclass(frozen=True)
class CostMapConfig:
    """Inflation of the corridor's edges by the robot's size."""

    robot_radius_m: float = 0.3
    inflation_cost: float = 4.0  # extra cost factor of a cell whose clearance is zero
    start_snap_m: float = 2.0  # a start just outside the corridor is moved onto it
    # A metre of ground the agent has not seen costs this many metres of seen ground: 1 is
    # the paper's optimism (unseen ground is as good as a sidewalk); more makes plans keep
    # to what is known, and the trigger's d_robot count the unseen metres at this price.
    # 2 with [relaxation] relax_out_of_sight (no road relaxed for the unseen alone): on
    # downtown's unknown map, 15 pairs, success 60 -> 93% and time-outs 6 -> 1, road metres
    # 5.9 -> 7.5 an episode (README "Exploring an unknown town")
    unseen_cost: float = 2.0
    # A metre of grid path on road costs this many metres, where the task forbids roads
    # (the navigator leaves it at 1 for a task that allows them: full relaxation): the
    # path crosses a relaxed road the short way and runs along it only where that saves
    # as much. The walk's length (d_robot, the trials) is still counted in plain metres.
    # At 1 (the paper: a relaxed region is as good as a sidewalk) paths ran 20-43 m along
    # relaxed roads on town10hd, lines the crossing guard never saw clear of cars (kerb
    # time-outs of the known-map reactive pairs 48, 56 and 84 at 377e37f).
    relaxed_road_cost: float = 3.0

    def __post_init__(self) -> None:
        require_positive(self, "robot_radius_m")
        require_non_negative(self, "inflation_cost", "start_snap_m")
        require_finite(self, "unseen_cost", "relaxed_road_cost")
        require(self, "unseen_cost", self.unseen_cost >= 1, "a number >= 1")
        require(self, "relaxed_road_cost", self.relaxed_road_cost >= 1, "a number >= 1")


@dataclass(frozen=True)
class Corridor:
    """The cells the robot's centre may use, as a dense window of the map grid."""

    row0: int  # the window's first map row and column
    col0: int
    allowed: np.ndarray  # bool (h, w)
    cost: np.ndarray  # float (h, w): 1 in the open, more near obstacles, inf where blocked
    resolution_m: float
    origin_xy_m: tuple[float, float]
    # cells of regions the agent has not seen (None: none), and what a metre there costs
    unseen: np.ndarray | None = None
    unseen_cost: float = 1.0
    # what a metre costs over 1 in the cells of priced regions (the transition system's
    # region_prices; None: no region is priced)
    surcharge: np.ndarray | None = None
    # the road cells, where a metre costs relaxed_road_cost (None: roads are not priced)
    priced_road: np.ndarray | None = None

    def window_cells(self, x_m, y_m):
        """(row, col) window indices of points, and whether they are inside the window."""
        x0, y0 = self.origin_xy_m
        row = np.floor((np.asarray(y_m) - y0) / self.resolution_m).astype(np.int64)
        col = np.floor((np.asarray(x_m) - x0) / self.resolution_m).astype(np.int64)
        row -= self.row0
        col -= self.col0
        h, w = self.allowed.shape
        inside = (row >= 0) & (row < h) & (col >= 0) & (col < w)
        return np.where(inside, row, 0), np.where(inside, col, 0), inside

    def blocked_at(self, x_m, y_m) -> np.ndarray:
        """True where a point (arrays fine) is outside the corridor."""
        row, col, inside = self.window_cells(x_m, y_m)
        return ~(inside & self.allowed[row, col])

    def cost_at(self, x_m, y_m) -> np.ndarray:
        row, col, inside = self.window_cells(x_m, y_m)
        return np.where(inside, self.cost[row, col], np.inf)

    def unseen_at(self, x_m, y_m) -> np.ndarray:
        """True where a point (arrays fine) lies on ground the agent has not seen."""
        if self.unseen is None:
            return np.zeros(np.shape(x_m), bool)
        row, col, inside = self.window_cells(x_m, y_m)
        return inside & self.unseen[row, col]

    def road_at(self, x_m, y_m) -> np.ndarray:
        """True where a point (arrays fine) lies on a priced road cell."""
        if self.priced_road is None:
            return np.zeros(np.shape(x_m), bool)
        row, col, inside = self.window_cells(x_m, y_m)
        return inside & self.priced_road[row, col]

    def surcharge_at(self, x_m, y_m) -> np.ndarray:
        """What a metre at points (arrays fine) costs over 1 for their regions' prices."""
        if self.surcharge is None:
            return np.zeros(np.shape(x_m))
        row, col, inside = self.window_cells(x_m, y_m)
        return np.where(inside, self.surcharge[row, col], 0.0)


@dataclass(frozen=True)
class GlobalPath:
    """A grid path in metres; ``found`` False with ``reason`` when there is none."""

    found: bool
    reason: str = ""
    raw_xy_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # cell centres
    smoothed_xy_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # shortcut
    cost: float = float("inf")  # inflated length of the raw path
    corridor: Corridor | None = None

    @property
    def length_m(self) -> float:
        if len(self.smoothed_xy_m) < 2:
            return 0.0
        return float(np.sum(np.hypot(*np.diff(self.smoothed_xy_m, axis=0).T)))

    @property
    def unseen_m(self) -> float:
        """How much of the path runs over ground the agent has not seen."""
        if self.corridor is None or self.corridor.unseen is None or len(self.smoothed_xy_m) < 2:
            return 0.0
        points, pieces_m = _midpoints(self.smoothed_xy_m, self.corridor.resolution_m / 2)
        return float(pieces_m[self.corridor.unseen_at(points[:, 0], points[:, 1])].sum())

    @property
    def road_m(self) -> float:
        """How much of the path runs on priced road (0 where roads are not priced)."""
        corridor = self.corridor
        if corridor is None or corridor.priced_road is None or len(self.smoothed_xy_m) < 2:
            return 0.0
        points, pieces_m = _midpoints(self.smoothed_xy_m, corridor.resolution_m / 2)
        return float(pieces_m[corridor.road_at(points[:, 0], points[:, 1])].sum())

    @property
    def priced_length_m(self) -> float:
        """The length with each unseen metre at the corridor's ``unseen_cost`` and each metre
        in a priced region at its price: what the trigger compares (equal to ``length_m``
        at the paper's ``unseen_cost = 1`` with no region priced)."""
        corridor = self.corridor
        if corridor is None:
            return self.length_m
        length_m = self.length_m
        if corridor.unseen_cost != 1.0:
            length_m += (corridor.unseen_cost - 1.0) * self.unseen_m
        if corridor.surcharge is not None and len(self.smoothed_xy_m) >= 2:
            points, pieces_m = _midpoints(self.smoothed_xy_m, corridor.resolution_m / 2)
            length_m += float(np.sum(pieces_m * corridor.surcharge_at(points[:, 0], points[:, 1])))
        return length_m


def _midpoints(path_xy_m: np.ndarray, step_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The polyline cut into pieces of at most ``step_m``: their midpoints and lengths."""
    points, lengths = [], []
    for a, b in zip(path_xy_m[:-1], path_xy_m[1:], strict=True):
        length = float(np.hypot(*(b - a)))
        count = max(1, math.ceil(length / step_m))
        fractions = (np.arange(count) + 0.5) / count
        points.append(a + fractions[:, None] * (b - a))
        lengths.append(np.full(count, length / count))
    return np.concatenate(points), np.concatenate(lengths)


def build_corridor(
    region_map: RegionMap,
    region_indices,
    config: CostMapConfig,
    blocked_discs: Sequence[tuple[float, float, float]] = (),
    region_prices: Mapping[str, float] | None = None,
) -> Corridor:
    """The corridor of the given regions: their cells, with inflated costs near the edges.

    ``blocked_discs`` are (x, y, radius) [m] of standing obstacles; cells whose centre is
    within radius + the robot's radius of one are taken out of the corridor.
    ``region_prices`` (region name -> factor >= 1) multiply the cost of their cells.
    """
    smap = region_map.semantic_map
    rows, cols = smap.shape
    parts = [region_map.cells_of(i) for i in region_indices]
    cells = np.concatenate(parts) if parts else np.zeros(0, np.int64)
    if cells.size == 0:
        raise PlanningError("a corridor needs at least one region with cells")
    cell_rows, cell_cols = np.divmod(cells, cols)
    row0, col0 = int(cell_rows.min()), int(cell_cols.min())
    h, w = int(cell_rows.max()) - row0 + 1, int(cell_cols.max()) - col0 + 1
    allowed = np.zeros((h, w), bool)
    allowed[cell_rows - row0, cell_cols - col0] = True
    x0, y0 = smap.origin_xy_m
    for x_m, y_m, radius_m in blocked_discs:
        _block_disc(
            allowed,
            row0,
            col0,
            smap.resolution_m,
            (x0, y0),
            x_m,
            y_m,
            radius_m + config.robot_radius_m,
        )
    cost = _inflated_cost(allowed, smap.resolution_m, config)
    road = None
    if config.relaxed_road_cost != 1.0:
        road = allowed & (smap.labels[row0 : row0 + h, col0 : col0 + w] == Label.ROAD)
        cost = np.where(road, cost * config.relaxed_road_cost, cost)
    unseen = _unseen_cells(region_map, region_indices, row0, col0, (h, w))
    if unseen is not None and config.unseen_cost != 1.0:
        cost = np.where(unseen, cost * config.unseen_cost, cost)
    surcharge = _surcharge(region_map, region_indices, region_prices or {}, row0, col0, (h, w))
    if surcharge is not None:
        cost = cost * (1.0 + surcharge)
    return Corridor(
        row0,
        col0,
        allowed,
        cost,
        smap.resolution_m,
        smap.origin_xy_m,
        unseen,
        config.unseen_cost,
        surcharge,
        road if road is not None and road.any() else None,
    )


def _surcharge(region_map: RegionMap, region_indices, region_prices, row0, col0, shape):
    """The window's price over 1 in the cells of priced regions, or None if none is priced."""
    names = [region_map.regions[i].name for i in region_indices]
    priced = [
        (i, region_prices[name])
        for i, name in zip(region_indices, names, strict=True)
        if region_prices.get(name, 1.0) != 1.0
    ]
    if not priced:
        return None
    cols = region_map.semantic_map.shape[1]
    surcharge = np.zeros(shape)
    for index, price in priced:
        rows, cells_cols = np.divmod(region_map.cells_of(index), cols)
        surcharge[rows - row0, cells_cols - col0] = price - 1.0
    return surcharge


def _unseen_cells(region_map: RegionMap, region_indices, row0: int, col0: int, shape):
    """The window's cells that belong to unseen (``unknown``) regions, or None if none do."""
    indices = [i for i in region_indices if region_map.regions[i].label == Label.UNKNOWN]
    if not indices:
        return None
    cols = region_map.semantic_map.shape[1]
    rows, cells_cols = np.divmod(np.concatenate([region_map.cells_of(i) for i in indices]), cols)
    unseen = np.zeros(shape, bool)
    unseen[rows - row0, cells_cols - col0] = True
    return unseen


def _block_disc(allowed, row0, col0, res, origin, x_m, y_m, radius_m) -> None:
    """Clear the cells of ``allowed`` (a window at row0, col0) whose centre is in the disc."""
    h, w = allowed.shape
    c_lo = max(0, int(math.floor((x_m - radius_m - origin[0]) / res)) - col0)
    c_hi = min(w, int(math.ceil((x_m + radius_m - origin[0]) / res)) - col0 + 1)
    r_lo = max(0, int(math.floor((y_m - radius_m - origin[1]) / res)) - row0)
    r_hi = min(h, int(math.ceil((y_m + radius_m - origin[1]) / res)) - row0 + 1)
    if r_lo >= r_hi or c_lo >= c_hi:
        return
    xs = origin[0] + (np.arange(c_lo, c_hi) + col0 + 0.5) * res
    ys = origin[1] + (np.arange(r_lo, r_hi) + row0 + 0.5) * res
    inside = (xs[None, :] - x_m) ** 2 + (ys[:, None] - y_m) ** 2 < radius_m**2
    allowed[r_lo:r_hi, c_lo:c_hi] &= ~inside


def _inflated_cost(allowed: np.ndarray, resolution_m: float, config: CostMapConfig) -> np.ndarray:
    """1 + inflation_cost * (1 - clearance / radius) within the robot radius of a blocked cell.

    Clearance is from a cell's centre to the nearest blocked cell's edge; the window's
    outside counts as blocked. Only the few offsets within the radius are scanned.
    """
    radius = config.robot_radius_m
    reach_cells = int(math.ceil((radius + resolution_m / 2) / resolution_m))
    pad = reach_cells
    padded = np.zeros((allowed.shape[0] + 2 * pad, allowed.shape[1] + 2 * pad), bool)
    padded[pad:-pad, pad:-pad] = allowed
    clearance = np.full(allowed.shape, np.inf)
    h, w = allowed.shape
    for dr in range(-reach_cells, reach_cells + 1):
        for dc in range(-reach_cells, reach_cells + 1):
            if dr == 0 and dc == 0:
                continue
            edge_m = max(0.0, math.hypot(dr, dc) * resolution_m - resolution_m / 2)
            if edge_m >= radius:
                continue
            blocked = ~padded[pad + dr : pad + dr + h, pad + dc : pad + dc + w]
            clearance = np.where(blocked, np.minimum(clearance, edge_m), clearance)
    penalty = config.inflation_cost * np.clip(1.0 - clearance / radius, 0.0, 1.0)
    return np.where(allowed, 1.0 + penalty, np.inf)


def plan_global_path(
    ts: TransitionSystem,
    waypoints: tuple[str, ...],
    corridor_regions,
    start_xy_m: tuple[float, float],
    goal_xy_m: tuple[float, float] | None,
    config: CostMapConfig = CostMapConfig(),
    blocked_discs: Sequence[tuple[float, float, float]] = (),
) -> GlobalPath:
    """A path from ``start_xy_m`` through the ``waypoints`` regions in turn, in the corridor.

    ``corridor_regions`` are region names (the plan's regions). The last leg ends at
    ``goal_xy_m`` when that point lies in the last waypoint region, else at the cell of that
    region nearest its centre; every other leg ends at the cheapest cell of its region.
    """
    region_map = ts.region_map
    index_of = region_map.index_of_name
    indices = [index_of[name] for name in corridor_regions]
    corridor = build_corridor(region_map, indices, config, blocked_discs, ts.region_prices)
    graph, local_of_window, window_of_local = _grid_graph(corridor)
    source = _snap_into_corridor(corridor, local_of_window, start_xy_m, config.start_snap_m)
    if source is None:
        return GlobalPath(
            False, f"start {start_xy_m} is not within the plan's regions", corridor=corridor
        )
    cols = region_map.semantic_map.shape[1]
    legs, total_cost = [], 0.0
    for position, name in enumerate(waypoints):
        is_last = position == len(waypoints) - 1
        targets = _leg_targets(region_map, corridor, local_of_window, index_of[name], cols)
        if is_last:
            targets = _final_targets(
                corridor,
                local_of_window,
                window_of_local,
                index_of[name],
                goal_xy_m,
                targets,
                region_map,
            )
        distance, predecessors = dijkstra(
            graph, directed=False, indices=source, return_predecessors=True
        )
        reachable = targets[np.isfinite(distance[targets])]
        if reachable.size == 0:
            return GlobalPath(
                False, f"region {name} cannot be reached on the grid", corridor=corridor
            )
        target = int(reachable[np.argmin(distance[reachable])])
        total_cost += float(distance[target])
        legs.append(_unwind_local(predecessors, source, target))
        source = target
    local_path = (
        np.concatenate([legs[0]] + [leg[1:] for leg in legs[1:]]) if legs else np.array([source])
    )
    window_rc = window_of_local[local_path]
    raw_xy = _window_to_xy(corridor, window_rc)
    smoothed = _shortcut(corridor, raw_xy, window_rc)
    return GlobalPath(
        True, raw_xy_m=raw_xy, smoothed_xy_m=smoothed, cost=total_cost, corridor=corridor
    )


def _grid_graph(corridor: Corridor):
    """The 8-connected graph of the corridor's cells as a CSR matrix (local cell indices).

    A diagonal step is allowed only if both cells beside it are in the corridor too: a
    robot cannot slip between two blocked cells through their shared corner.
    """
    allowed = corridor.allowed
    h, w = allowed.shape
    flat = np.flatnonzero(allowed)  # row-major: the local indices' order
    n = flat.size
    window_rc = np.stack(np.divmod(flat, w), axis=1)
    local_of_window = np.full(allowed.shape, -1, np.int64)
    local_of_window.ravel()[flat] = np.arange(n)
    res = corridor.resolution_m
    # Up to four forward edges per cell, in the order their targets' local indices come
    # (right, then the next row's left, middle, right): read row by row, the table is the
    # CSR matrix with sorted indices, as scipy's own conversion would have made it.
    targets = np.full((n, len(_FORWARD_OFFSETS_8)), -1, np.int32)  # scipy keeps int32 indices
    weights = np.zeros((n, len(_FORWARD_OFFSETS_8)))
    for k, (dr, dc) in enumerate(_FORWARD_OFFSETS_8):
        c_lo, c_hi = max(0, -dc), w - max(0, dc)
        here = (slice(0, h - dr), slice(c_lo, c_hi))
        there = (slice(dr, h), slice(c_lo + dc, c_hi + dc))
        edge = allowed[here] & allowed[there]
        if dr and dc:  # diagonal: both side cells must be free (no corner cutting)
            edge &= allowed[dr:h, c_lo:c_hi] & allowed[0 : h - dr, c_lo + dc : c_hi + dc]
        source = local_of_window[here][edge]
        targets[source, k] = local_of_window[there][edge]
        step_m = res * math.hypot(dr, dc)
        weights[source, k] = step_m * (corridor.cost[here][edge] + corridor.cost[there][edge]) / 2
    present = targets >= 0
    # edges per cell summed column by column: a row-wise sum over 4 columns is slower
    counts = present[:, 0].astype(np.int64)
    for k in range(1, len(_FORWARD_OFFSETS_8)):
        counts += present[:, k]
    indptr = np.concatenate([[0], np.cumsum(counts)])
    graph = csr_matrix((weights[present], targets[present], indptr), shape=(n, n))
    return graph, local_of_window, window_rc


def _snap_into_corridor(corridor, local_of_window, xy_m, snap_m) -> int | None:
    row, col, inside = corridor.window_cells(xy_m[0], xy_m[1])
    if bool(inside) and local_of_window[row, col] >= 0:
        return int(local_of_window[row, col])
    window_rc = np.argwhere(local_of_window >= 0)
    x, y = _window_to_xy(corridor, window_rc).T
    distance_sq = (x - xy_m[0]) ** 2 + (y - xy_m[1]) ** 2
    best = int(np.argmin(distance_sq))
    if distance_sq[best] > snap_m**2:
        return None
    return int(local_of_window[window_rc[best, 0], window_rc[best, 1]])


def _leg_targets(region_map, corridor, local_of_window, region_index, cols) -> np.ndarray:
    cell_rows, cell_cols = np.divmod(region_map.cells_of(region_index), cols)
    return local_of_window[cell_rows - corridor.row0, cell_cols - corridor.col0]


def _final_targets(
    corridor, local_of_window, window_of_local, region_index, goal_xy_m, targets, region_map
):
    """The goal cell if the goal is in the final region, else its cell nearest the goal/centre."""
    if goal_xy_m is not None:
        row, col, inside = corridor.window_cells(goal_xy_m[0], goal_xy_m[1])
        cell = int(local_of_window[row, col]) if bool(inside) else -1
        if cell >= 0 and np.any(targets == cell):
            return np.array([cell])
        anchor = goal_xy_m
    else:
        anchor = region_map.regions[region_index].centre_xy_m
    x, y = _window_to_xy(corridor, window_of_local[targets]).T
    return np.array([targets[int(np.argmin((x - anchor[0]) ** 2 + (y - anchor[1]) ** 2))]])


def _unwind_local(predecessors: np.ndarray, source: int, target: int) -> np.ndarray:
    path = [target]
    while path[-1] != source:
        path.append(int(predecessors[path[-1]]))
    return np.array(path[::-1], np.int64)


def _window_to_xy(corridor: Corridor, window_rc: np.ndarray) -> np.ndarray:
    x0, y0 = corridor.origin_xy_m
    res = corridor.resolution_m
    x = x0 + (window_rc[:, 1] + corridor.col0 + 0.5) * res
    y = y0 + (window_rc[:, 0] + corridor.row0 + 0.5) * res
    return np.stack([x, y], axis=1)


def _corners(xy: np.ndarray) -> np.ndarray:
    """Indices of the raw path's turning points (and ends)."""
    if len(xy) <= 2:
        return np.arange(len(xy))
    step = np.diff(xy, axis=0)
    turn = np.any(np.abs(step[1:] - step[:-1]) > 1e-9, axis=1)
    return np.concatenate([[0], np.flatnonzero(turn) + 1, [len(xy) - 1]])


def _shortcut(corridor: Corridor, raw_xy: np.ndarray, window_rc: np.ndarray) -> np.ndarray:
    """Greedy line-of-sight shortcutting over the raw path's corners (cells ``window_rc``).

    From each kept point, jump to the farthest of the next ``_SHORTCUT_WINDOW`` corners it
    can see. A shortcut counts as seen only if every cell it crosses is in the corridor and
    no costlier than the costliest raw cell it replaces, so it never cuts closer to an
    obstacle than the raw path did, and, where roads are priced, if it runs no further on
    road than the raw path it replaces (else it would cut back across the road the raw
    path crossed the short way). All candidates of one jump are tested in one numpy pass.
    """
    raw_cost = corridor.cost[window_rc[:, 0], window_rc[:, 1]]
    road_m = None
    if corridor.priced_road is not None:
        on_road = corridor.priced_road[window_rc[:, 0], window_rc[:, 1]]
        steps_m = np.hypot(*np.diff(raw_xy, axis=0).T)
        # a step counts as on road where it ends on road: cumulative road metres per cell
        road_m = np.concatenate([[0.0], np.cumsum(steps_m * on_road[1:])])
    corners = _corners(raw_xy)
    kept = [0]
    i = 0
    while i < len(corners) - 1:
        candidates = np.arange(i + 1, min(len(corners), i + 1 + _SHORTCUT_WINDOW))
        visible = _visible_from(corridor, raw_xy, raw_cost, corners, i, candidates, road_m)
        i = int(candidates[np.flatnonzero(visible)[-1]]) if visible.any() else i + 1
        kept.append(i)
    return raw_xy[corners[kept]]


_SHORTCUT_WINDOW = 48


def _visible_from(corridor, raw_xy, raw_cost, corners, i, candidates, road_m=None) -> np.ndarray:
    """Which candidate corners the straight line from corner ``i`` reaches acceptably
    (``road_m``: the raw path's cumulative metres on priced road, or None)."""
    a = raw_xy[corners[i]]
    ends = raw_xy[corners[candidates]]
    lengths = np.hypot(ends[:, 0] - a[0], ends[:, 1] - a[1])
    counts = np.maximum(2, np.ceil(lengths / (corridor.resolution_m / 3)).astype(np.int64) + 1)
    owner = np.repeat(np.arange(len(candidates)), counts)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    t = (np.arange(owner.size) - starts[owner]) / (counts[owner] - 1)
    x = a[0] + t * (ends[owner, 0] - a[0])
    y = a[1] + t * (ends[owner, 1] - a[1])
    worst = np.maximum.reduceat(corridor.cost_at(x, y), starts)
    # The costliest raw cell between corner i and each candidate.
    stretch = np.maximum.accumulate(raw_cost[corners[i] : corners[candidates[-1]] + 1])
    allowed = stretch[corners[candidates] - corners[i]]
    visible = worst <= allowed + 1e-9
    if road_m is not None:
        piece_m = lengths / (counts - 1)
        on_road_m = np.add.reduceat(corridor.road_at(x, y).astype(float), starts) * piece_m
        raw_road_m = road_m[corners[candidates]] - road_m[corners[i]]
        visible &= on_road_m <= raw_road_m + corridor.resolution_m
    return visible
