"""Crossings that do not clear: the regions of a kerb the agent waited at for long are priced.

The crossing guard holds the agent at a kerb until the crossing is safe. At a street that
has jammed, or a light whose greens the agent cannot use (turning cars take the far lanes
through each short green), that can be the rest of the episode, and the planner knows
nothing of it: it keeps planning over the crossing it waits at. So the time the guard
holds the agent for a vehicle or for a green about to end is summed for each road and
crosswalk region within ``CrossingConfig.priced_within_m`` of the line across (the street
there, not only the crosswalk: a jam holds the road beside it as well, and a road region
relaxed beside the priced crosswalk would only lead back into the same queue), from the
last time the agent set foot on a street. A red light counts only once a green has passed
there unused (the agent held for a vehicle or for a green about to end): a red alone ends
within a cycle, and counted from the start, a long red at a junction whose green was coming
sent the agent off to another leg (downtown-known pair 14); but a light whose greens the
agent cannot use holds it mostly through reds (downtown pairs 17 and 31 of the 100 at
``5a40653``: 413 and 420 s of red at one kerb). Once a region's sum
reaches ``reroute_after_s`` the region is priced for the planner: its metres cost a
factor that makes the line across cost its length plus ``waiting_price_m_per_s`` metres
for each second waited there, as if the wait were a walk. It is priced again each time
the sum grows by another ``reroute_after_s``.

A priced crossing is not forbidden: where it is the only way, the plan keeps it and the
agent waits on. Elsewhere a plan over another crossing competes with it, and the plan's
length as the trigger counts it (``GlobalPath.priced_length_m``, Eq. 2's ``d_robot``)
includes the price, so Eq. 2 may fire and relax another crossing. A price stays for the
episode: what the agent learned about a crossing stays learned.
"""

from __future__ import annotations

import numpy as np

from rcr_sumo.maps.semantic_map import Label
from rcr_sumo.planning.crossing import RED_SIGNAL, CrossingConfig, CrossingDecision
from rcr_sumo.planning.dwa import distance_to_polyline
from rcr_sumo.regions.growing import NO_REGION, RegionMap

_CROSSING_LABELS = (Label.ROAD, Label.CROSSWALK)


def crossing_regions(region_map: RegionMap, line_xy_m: np.ndarray, within_m: float) -> list[str]:
    """The road and crosswalk regions with a cell centre within ``within_m`` of a line
    across (its points), by name."""
    line = np.asarray(line_xy_m, float).reshape(-1, 2)
    if len(line) == 0:
        return []
    smap = region_map.semantic_map
    low, high = line.min(0) - within_m, line.max(0) + within_m
    (r0, c0), (r1, c1) = (np.asarray(smap.cell_of(x, y), int) for x, y in (low, high))
    rows, cols = np.meshgrid(np.arange(r0, r1 + 1), np.arange(c0, c1 + 1), indexing="ij")
    rows, cols = rows.ravel(), cols.ravel()
    indices = region_map.index_at_cells(rows, cols)
    keep = indices != NO_REGION
    rows, cols, indices = rows[keep], cols[keep], indices[keep]
    xs, ys = smap.cell_centre(rows, cols)
    near = distance_to_polyline(np.stack([xs, ys], axis=1), line) <= within_m
    regions = [region_map.regions[int(i)] for i in np.unique(indices[near])]
    return sorted(region.name for region in regions if region.label in _CROSSING_LABELS)


class KerbWaits:
    """The waits of one episode's agent and the prices they set (see the module docstring)."""

    def __init__(self, config: CrossingConfig):
        self.config = config
        self.prices: dict[str, float] = {}  # region name -> price factor, for the planner
        # region name -> time held at its kerb since the agent was last on a street
        self.waited_s: dict[str, float] = {}
        self._priced_at_s: dict[str, float] = {}  # region name -> its wait when last priced
        self._last_time_s: float | None = None
        self._green_missed = False  # held for something else than a red since on a street
        # the regions of the last line waited at: a waiting agent's line barely changes
        self._near_line: tuple[RegionMap | None, list[float], list[str]] = (None, [], [])

    def note(self, time_s: float, decision: CrossingDecision, region_map: RegionMap | None) -> bool:
        """One step's guard decision at ``time_s``; True when a price changed (then the plan
        is to be made again). A step's wait counts from the step before it."""
        step_s = 0.0 if self._last_time_s is None else max(0.0, time_s - self._last_time_s)
        self._last_time_s = time_s
        after_s = self.config.reroute_after_s
        stretch = decision.stretch
        if stretch is not None and stretch.on_crossing:  # on the street: the waits are over
            self.waited_s.clear()
            self._priced_at_s.clear()
            self._green_missed = False
        if after_s == 0 or not decision.wait or stretch is None or region_map is None:
            return False
        self._green_missed |= decision.reason != RED_SIGNAL
        if not self._green_missed:
            return False
        line = stretch.line_xy_m
        changed = False
        for name in self._regions_near(line, region_map):
            waited_s = self.waited_s.get(name, 0.0) + step_s
            self.waited_s[name] = waited_s
            if waited_s >= self._priced_at_s.get(name, 0.0) + after_s:
                self._priced_at_s[name] = waited_s
                price = self._price(waited_s, stretch.length_m, region_map)
                changed |= price > self.prices.get(name, 1.0)
                self.prices[name] = max(price, self.prices.get(name, 1.0))  # learned: kept
        return changed

    def _regions_near(self, line_xy_m: np.ndarray, region_map: RegionMap) -> list[str]:
        """:func:`crossing_regions` of the line, kept while its ends stay within a metre."""
        ends = np.rint(np.asarray(line_xy_m, float)[[0, -1]]).ravel().tolist()
        kept_map, kept_ends, names = self._near_line
        if kept_map is not region_map or kept_ends != ends:
            names = crossing_regions(region_map, line_xy_m, self.config.priced_within_m)
            self._near_line = (region_map, ends, names)
        return names

    def _price(self, waited_s: float, line_m: float, region_map: RegionMap) -> float:
        """The factor that makes the line across (``line_m`` long) cost its length plus the
        wait's metres."""
        length_m = max(line_m, region_map.semantic_map.resolution_m)
        return 1.0 + self.config.waiting_price_m_per_s * waited_s / length_m
