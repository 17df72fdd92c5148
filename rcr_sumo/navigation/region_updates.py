"""The agent's regions, regrown only in the part of its map the sensor changed."""

from __future__ import annotations

import numpy as np

from rcr_sumo.regions.growing import RegionConfig, RegionGrower, RegionMap
from rcr_sumo.sim.perception import AgentMap


class RegionUpdates:
    """Collects the window the sensor changed since the last regrow, and regrows it.

    Only the tiles holding a cell that became known since the last regrow are regrown: the
    agent's map changes a cell's label or segment only when it first sees it, so a tile
    whose cells were all known or all unknown as before has the same regions as before.
    """

    def __init__(self, agent_map: AgentMap, config: RegionConfig):
        self._agent_map = agent_map
        self._grower = RegionGrower(config)
        self._dirty: list[int] | None = None  # [r0, r1, c0, c1] seen since the last regrow
        self.region_map: RegionMap | None = None  # None until the first regrow
        self._map_version = -1
        self._known_then: np.ndarray | None = None  # the known mask at the last regrow

    def note_seen(self, window: tuple[slice, slice]) -> None:
        rows, cols = window
        box = [rows.start, rows.stop, cols.start, cols.stop]
        if self._dirty is None:
            self._dirty = box
        else:
            d = self._dirty
            self._dirty = [
                min(d[0], box[0]),
                max(d[1], box[1]),
                min(d[2], box[2]),
                max(d[3], box[3]),
            ]

    def regrow(self) -> RegionMap:
        """The regions of the agent's map now (regrown where it changed since the last call)."""
        agent_map = self._agent_map
        if self.region_map is None or self._map_version != agent_map.version:
            known = agent_map.known
            changed = changed_cells = None
            if self.region_map is not None and self._dirty is not None:
                r0, r1, c0, c1 = self._dirty
                changed = (slice(r0, r1), slice(c0, c1))
                changed_cells = known[changed] != self._known_then[changed]
            self.region_map = self._grower.grow(
                agent_map.semantic_map, known, changed, changed_cells
            )
            if changed is None:
                self._known_then = known.copy()
            else:
                self._known_then[changed] = known[changed]
            self._map_version = agent_map.version
            self._dirty = None
        return self.region_map
