"""The transition system of Definition 1: regions, their propositions and transitions.

``TS = (S, s0, A, delta, Pi, L)``: the states are regions (named by their stable names), a
transition joins two regions that touch, and every region has a self-loop (the robot may
stay where it is). ``L(s)`` (:meth:`TransitionSystem.props`) holds

- the region's class (``road``, ``sidewalk``, ``crosswalk``, ``grass``, ``unknown``);
- its own name (``road_12``, or ``road_12_1`` for a second piece of the same key) and its
  instance name (``road_12`` for every piece), so a task can speak of (and a relaxation
  free) one region whichever pieces the raster or the sensor cut it into;
- ``goal`` in the region holding the goal point, plus any extra propositions the caller
  attaches to regions (``extra_props``).

Transition costs are boundary-aware: from the centre of ``s`` to the mean midpoint of the
boundary it shares with ``s'`` and on to the centre of ``s'`` (never less than the straight
line between the centres), each half at its region's price: 1, ``unseen_cost`` in an
unseen region, or the price the caller sets for a region (``region_prices``: a crossing
the agent waited at for minutes). The initial state ``s0`` is not stored: the planner is
told where the robot is each time it plans.

The graph is held as compressed adjacency lists (built with scipy, so a town of thousands
of regions costs milliseconds); :attr:`TransitionSystem.graph` gives it as a networkx graph
(built on first use) with ``props`` on the nodes and ``weight_m`` on the edges.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property

import networkx as nx
import numpy as np
from scipy.sparse import coo_matrix

from rcr_sumo.errors import PlanningError
from rcr_sumo.maps.semantic_map import Label
from rcr_sumo.regions.growing import RegionMap

GOAL_PROP = "goal"


@dataclass(frozen=True)
class TransitionSystem:
    """Regions with labels L(s) and weighted transitions (self-loops included)."""

    region_map: RegionMap
    goal_region: str | None = None
    extra_props: Mapping[str, frozenset[str]] = field(default_factory=dict)
    # region name -> the factor its metres are priced at (>= 1); the grid path prices the
    # cells of these regions the same way (see build_transition_system)
    region_prices: Mapping[str, float] = field(default_factory=dict)
    _indptr: list = field(default_factory=list, repr=False)
    _neighbours: list = field(default_factory=list, repr=False)
    _weights_m: list = field(default_factory=list, repr=False)
    _symbol_cache: dict = field(default_factory=dict, repr=False, compare=False)
    # classes mentioned -> each region's class symbol (see _class_symbols)
    _class_symbol_cache: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def regions(self) -> tuple[str, ...]:
        return tuple(r.name for r in self.region_map.regions)

    def __contains__(self, region: str) -> bool:
        return region in self.region_map.index_of_name

    def props(self, region: str) -> frozenset[str]:
        """L(region): the propositions true in ``region``."""
        base = self.region_map.region(region)
        props = {base.class_name, base.name, base.instance_name}
        if region == self.goal_region:
            props.add(GOAL_PROP)
        props |= self.extra_props.get(region, frozenset())
        return frozenset(props)

    def symbols(self, mentioned: frozenset[str] | None) -> list[frozenset[str]]:
        """L(s) of every region (by index), keeping only ``mentioned`` propositions.

        Built for all regions at once and cached: most regions share one of a few symbols
        (their class), so a search can cache guard evaluations by symbol.
        """
        cached = self._symbol_cache.get(mentioned)
        if cached is not None:
            return cached
        regions = self.region_map.regions
        if mentioned is None:
            symbols = [self.props(r.name) for r in regions]
        else:
            symbols = list(self._class_symbols(mentioned & self._class_names))
            index_of, pieces = self.region_map.index_of_name, self.region_map.indices_of_instance
            special = {index_of[name] for name in mentioned if name in index_of}
            special.update(i for name in mentioned for i in pieces.get(name, ()))
            special.update(
                index_of[name] for name in self.extra_props if self.extra_props[name] & mentioned
            )
            if self.goal_region is not None and GOAL_PROP in mentioned:
                special.add(index_of[self.goal_region])
            for i in special:
                symbols[i] = self.props(regions[i].name) & mentioned
        self._symbol_cache[mentioned] = symbols
        return symbols

    @cached_property
    def _class_names(self) -> frozenset[str]:
        return frozenset(region.class_name for region in self.region_map.regions)

    def _class_symbols(self, classes: frozenset[str]) -> list[frozenset[str]]:
        """Each region's class if it is one of ``classes``, else nothing (by index): the
        part of :meth:`symbols` every task mentioning those classes shares (a trigger
        check's trials differ only in the region names they mention)."""
        cached = self._class_symbol_cache.get(classes)
        if cached is None:
            by_class = {name: frozenset({name}) & classes for name in self._class_names}
            cached = [by_class[region.class_name] for region in self.region_map.regions]
            self._class_symbol_cache[classes] = cached
        return cached

    def successors(self, region: str) -> list[tuple[str, float]]:
        """(region, cost_m) pairs reachable in one transition, ``region`` itself included."""
        names = self.region_map.regions
        i = self.region_map.index_of_name[region]
        lo, hi = self._indptr[i], self._indptr[i + 1]
        return [
            (names[j].name, w)
            for j, w in zip(self._neighbours[lo:hi], self._weights_m[lo:hi], strict=True)
        ]

    def successor_indices(self, index: int) -> tuple[list[int], list[float]]:
        """Like :meth:`successors` with region indices (for search loops)."""
        lo, hi = self._indptr[index], self._indptr[index + 1]
        return self._neighbours[lo:hi], self._weights_m[lo:hi]

    def region_at(self, x_m: float, y_m: float, max_distance_m: float = 1.0) -> str:
        """The name of the region holding (or nearest to) a point; PlanningError if none."""
        region = self.region_map.nearest_region(x_m, y_m, max_distance_m)
        if region is None:
            raise PlanningError(
                f"point ({x_m:.1f}, {y_m:.1f}) m is in no walkable region (off the map, "
                f"in a building, or on void ground)"
            )
        return region.name

    @cached_property
    def graph(self) -> nx.Graph:
        """The TS as a networkx graph: nodes by name with ``props``, edges with ``weight_m``."""
        graph = nx.Graph()
        regions = self.region_map.regions
        graph.add_nodes_from(
            (r.name, {"props": self.props(r.name), "label": r.label, "centre_xy_m": r.centre_xy_m})
            for r in regions
        )
        for i, region in enumerate(regions):
            neighbours, weights = self.successor_indices(i)
            graph.add_edges_from(
                (region.name, regions[j].name, {"weight_m": w})
                for j, w in zip(neighbours, weights, strict=True)
                if j >= i
            )
        return graph


def build_transition_system(
    region_map: RegionMap,
    goal_xy_m: tuple[float, float] | None = None,
    extra_props: Mapping[str, frozenset[str] | set[str]] | None = None,
    goal_snap_m: float = 2.0,
    unseen_cost: float = 1.0,
    region_prices: Mapping[str, float] | None = None,
) -> TransitionSystem:
    """The TS of ``region_map``, with ``goal`` true in the region holding ``goal_xy_m``.

    ``extra_props`` maps region names to further propositions. A goal point in no region is
    snapped to the nearest region within ``goal_snap_m``; farther, it is a PlanningError.
    ``unseen_cost``: a metre inside an unseen (``unknown``) region weighs this many.
    ``region_prices``: region name -> the factor (>= 1) a metre inside it weighs; names not
    in ``region_map`` are left out (a price learned earlier in an episode outlives a map
    in which its region is not there yet).
    """
    goal_region = None
    if goal_xy_m is not None:
        region = region_map.nearest_region(goal_xy_m[0], goal_xy_m[1], goal_snap_m)
        if region is None:
            raise PlanningError(
                f"goal ({goal_xy_m[0]:.1f}, {goal_xy_m[1]:.1f}) m is in no walkable region"
            )
        goal_region = region.name
    extra = {}
    for name, props in (extra_props or {}).items():
        if name not in region_map.index_of_name:
            raise PlanningError(f"extra propositions for unknown region {name!r}")
        extra[name] = frozenset(props)
    prices = _known_prices(region_map, region_prices or {})
    indptr, neighbours, weights = _adjacency_lists(region_map, unseen_cost, prices)
    return TransitionSystem(region_map, goal_region, extra, prices, indptr, neighbours, weights)


def _known_prices(region_map: RegionMap, region_prices: Mapping[str, float]) -> dict[str, float]:
    """The prices of the regions ``region_map`` has, checked (a price is a factor >= 1)."""
    for name, price in region_prices.items():
        if not price >= 1.0 or price == float("inf"):
            raise PlanningError(f"the price of region {name!r} must be a number >= 1, not {price}")
    index_of = region_map.index_of_name
    return {name: float(p) for name, p in region_prices.items() if name in index_of}


def _adjacency_lists(
    region_map: RegionMap, unseen_cost: float, region_prices: Mapping[str, float]
) -> tuple[list, list, list]:
    """CSR adjacency (both directions plus self-loops) with boundary-aware costs [m]: from
    one centre to the shared boundary and on to the other, each half at its region's price
    (``unseen_cost`` in an unseen region, ``region_prices`` where set, else 1)."""
    n = len(region_map.regions)
    adjacency = region_map.adjacency
    centres = np.array([r.centre_xy_m for r in region_map.regions], float).reshape(n, 2)
    price = np.array([unseen_cost if r.label == Label.UNKNOWN else 1.0 for r in region_map.regions])
    index_of = region_map.index_of_name
    for name, region_price in region_prices.items():
        price[index_of[name]] = region_price
    first, second = adjacency.first, adjacency.second
    boundary = np.stack([adjacency.boundary_x_m, adjacency.boundary_y_m], axis=1)
    cost = price[first] * np.hypot(*(boundary - centres[first]).T) + price[second] * np.hypot(
        *(centres[second] - boundary).T
    )
    loops = np.arange(n)
    rows = np.concatenate([first, second, loops])
    cols = np.concatenate([second, first, loops])
    # Self-loops cost 0, but a sparse matrix drops explicit zeros: store them as a tiny
    # positive number and read them back as 0.
    data = np.concatenate([cost, cost, np.full(n, 1e-300)])
    matrix = coo_matrix((data, (rows, cols)), shape=(n, n)).tocsr()
    matrix.sort_indices()
    weights = np.where(matrix.data <= 1e-300, 0.0, matrix.data)
    return matrix.indptr.tolist(), matrix.indices.tolist(), weights.tolist()
