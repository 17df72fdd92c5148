"""The agent's regions, regrown only in the part of its map the sensor changed."""

from __future__ import annotations

from rcr_sumo.regions.growing import RegionConfig, RegionGrower, RegionMap
from rcr_sumo.sim.perception import AgentMap


class RegionUpdates:
    """Collects the window the sensor changed since the last regrow, and regrows it."""

    def __init__(self, agent_map: AgentMap, config: RegionConfig):
        self._agent_map = agent_map
        self._grower = RegionGrower(config)
        self._dirty: list[int] | None = None  # [r0, r1, c0, c1] seen since the last regrow
        self.region_map: RegionMap | None = None  # None until the first regrow
        self._map_version = -1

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
            changed = None
            if self.region_map is not None and self._dirty is not None:
                r0, r1, c0, c1 = self._dirty
                changed = (slice(r0, r1), slice(c0, c1))
            self.region_map = self._grower.grow(agent_map.semantic_map, agent_map.known, changed)
            self._map_version = agent_map.version
            self._dirty = None
        return self.region_map
