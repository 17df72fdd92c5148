"""Crossings that do not clear: the regions of a kerb the agent waited at for long are priced.

The crossing guard holds the agent at a kerb until the crossing is safe. At a street that
has jammed, or a light that gives walkers 5 s of every 90, that can be the rest of the
episode, and the planner knows nothing of it: it keeps planning over the crossing it waits
at. So the time the guard holds the agent is summed for each road and crosswalk region of
the line across, and once a region's sum reaches ``CrossingConfig.reroute_after_s`` the
region is priced for the planner: its metres cost a factor that makes the line across
cost its length plus ``waiting_price_m_per_s`` metres for each second waited there, as if
the wait were a walk. It is priced again each time the sum grows by another
``reroute_after_s``.

A priced crossing is not forbidden: where it is the only way, the plan keeps it and the
agent waits on. Elsewhere a plan over another crossing competes with it, and the plan's
length as the trigger counts it (``GlobalPath.priced_length_m``, Eq. 2's ``d_robot``)
includes the price, so Eq. 2 may fire and relax another crossing. A price stays for the
episode: what the agent learned about a crossing stays learned.
"""

from __future__ import annotations

import numpy as np

from rcr_sumo.maps.semantic_map import Label
from rcr_sumo.planning.crossing import CrossingConfig, CrossingDecision
from rcr_sumo.regions.growing import NO_REGION, RegionMap

_CROSSING_LABELS = (Label.ROAD, Label.CROSSWALK)


def crossing_regions(region_map: RegionMap, line_xy_m: np.ndarray) -> list[str]:
    """The road and crosswalk regions a line across runs through, in the order met."""
    line = np.asarray(line_xy_m, float).reshape(-1, 2)
    if len(line) == 0:
        return []
    rows, cols = region_map.semantic_map.cell_of(line[:, 0], line[:, 1])
    indices = region_map.index_at_cells(rows, cols)
    names: list[str] = []
    for index in indices[indices != NO_REGION]:
        region = region_map.regions[int(index)]
        if region.label in _CROSSING_LABELS and region.name not in names:
            names.append(region.name)
    return names


def line_length_m(line_xy_m: np.ndarray) -> float:
    line = np.asarray(line_xy_m, float).reshape(-1, 2)
    return float(np.sum(np.hypot(*np.diff(line, axis=0).T))) if len(line) > 1 else 0.0


class KerbWaits:
    """The waits of one episode's agent and the prices they set (see the module docstring)."""

    def __init__(self, config: CrossingConfig):
        self.config = config
        self.prices: dict[str, float] = {}  # region name -> price factor, for the planner
        self.waited_s: dict[str, float] = {}  # region name -> time held at its kerb
        self._priced_at_s: dict[str, float] = {}  # region name -> its wait when last priced
        self._last_time_s: float | None = None

    def note(self, time_s: float, decision: CrossingDecision, region_map: RegionMap | None) -> bool:
        """One step's guard decision at ``time_s``; True when a price changed (then the plan
        is to be made again). A step's wait counts from the step before it."""
        step_s = 0.0 if self._last_time_s is None else max(0.0, time_s - self._last_time_s)
        self._last_time_s = time_s
        after_s = self.config.reroute_after_s
        if after_s == 0 or not decision.wait or decision.stretch is None or region_map is None:
            return False
        line = decision.stretch.line_xy_m
        changed = False
        for name in crossing_regions(region_map, line):
            waited_s = self.waited_s.get(name, 0.0) + step_s
            self.waited_s[name] = waited_s
            if waited_s >= self._priced_at_s.get(name, 0.0) + after_s:
                self._priced_at_s[name] = waited_s
                self.prices[name] = self._price(waited_s, line, region_map)
                changed = True
        return changed

    def _price(self, waited_s: float, line_xy_m: np.ndarray, region_map: RegionMap) -> float:
        """The factor that makes the line across cost its length plus the wait's metres."""
        length_m = max(line_length_m(line_xy_m), region_map.semantic_map.resolution_m)
        return 1.0 + self.config.waiting_price_m_per_s * waited_s / length_m
