"""What an episode shows in sumo-gui (``rcr-sumo run --gui``): the agent every step, its
planned path when it replans, and every :data:`REGIONS_EVERY_STEPS` steps (or when it
relaxes) the regions of the agent's map that its task forbids, in their class's colour,
and the ones it relaxed, in green.

The agent's marker is one traci command a step; the regions are redrawn only when their
cells changed (a region's outline is worked out once per cell count), since a town has
hundreds of them and the GUI's polygons cost a command each.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Polygon, box

from rcr_sumo.regions.growing import RegionMap
from rcr_sumo.sim.sumo.gui_overlay import Color, GuiOverlay

REGIONS_EVERY_STEPS = 20  # 2 s at the usual 0.1 s step
VIEW_CHECK_EVERY_STEPS = 10  # is the agent still well inside the view? (a traci round trip)
# the task's forbidden classes, translucent over the net; relaxed regions opaque green
CLASS_COLORS: dict[str, Color] = {
    "road": (220, 30, 30, 70),
    "crosswalk": (255, 150, 0, 120),
    "grass": (200, 200, 0, 60),
    "sidewalk": (120, 120, 255, 100),
}
OTHER_CLASS_COLOR: Color = (200, 0, 200, 90)
RELAXED_COLOR: Color = (0, 200, 80, 170)


class GuiView:
    """Keeps an episode's :class:`GuiOverlay` up to date with its navigator."""

    def __init__(self, overlay: GuiOverlay, constrained: tuple[str, ...]):
        self._overlay = overlay
        self._constrained = frozenset(constrained)
        self._outlines: dict[tuple[str, int], list[list[tuple[float, float]]]] = {}
        self._path_drawn = None
        self._relaxed_drawn: tuple[str, ...] | None = None

    def update(self, step: int, time_s: float, navigator, relaxed: tuple[str, ...], pose) -> None:
        """Draw the state after ``step`` (at episode time ``time_s``); ``relaxed`` the region
        names relaxed so far. A screenshot asked for at this time is taken at the next step."""
        overlay = self._overlay
        overlay.collect_screenshot()  # asked for before the step that has just been made
        overlay.agent(pose, keep_in_view=step % VIEW_CHECK_EVERY_STEPS == 0)
        path = navigator.global_path
        if path is not self._path_drawn:
            overlay.path(path.smoothed_xy_m if path is not None and path.found else ())
            self._path_drawn = path
        region_map = navigator.region_map
        if region_map is not None and (
            step % REGIONS_EVERY_STEPS == 0 or relaxed != self._relaxed_drawn
        ):
            overlay.regions(self._region_shapes(region_map, set(relaxed)))
            self._relaxed_drawn = relaxed
        if overlay.screenshot_due(time_s):
            overlay.ask_screenshot(pose)

    def _region_shapes(self, region_map: RegionMap, relaxed: set[str]) -> dict:
        shapes = {}
        for index, region in enumerate(region_map.regions):
            label = region.label.key
            if region.instance_name in relaxed:
                color = RELAXED_COLOR
            elif label in self._constrained:
                color = CLASS_COLORS.get(label, OTHER_CLASS_COLOR)
            else:
                continue
            for part, outline in enumerate(self._outline(region_map, index)):
                shapes[f"rcr_{region.name}_{part}"] = (color, outline)
        return shapes

    def _outline(self, region_map: RegionMap, index: int) -> list[list[tuple[float, float]]]:
        region = region_map.regions[index]
        key = (region.name, region.cell_count)
        if key not in self._outlines:
            self._outlines[key] = cell_outlines(region_map, index)
        return self._outlines[key]


def cell_outlines(region_map: RegionMap, index: int) -> list[list[tuple[float, float]]]:
    """The outer boundary of each connected piece of a region's cells [m] (sumo-gui's
    polygons have no holes; a hole is drawn filled)."""
    smap = region_map.semantic_map
    rows, cols = np.unravel_index(region_map.cells_of(index), smap.shape)
    if rows.size == 0:
        return []
    half = smap.resolution_m / 2
    # one rectangle per run of cells along a row: far fewer shapes to merge than cells
    order = np.lexsort((cols, rows))
    rows, cols = rows[order], cols[order]
    breaks = np.flatnonzero((np.diff(rows) != 0) | (np.diff(cols) != 1)) + 1
    boxes = []
    for run_rows, run_cols in zip(np.split(rows, breaks), np.split(cols, breaks), strict=True):
        xs, ys = smap.cell_centre(run_rows[[0, -1]], run_cols[[0, -1]])
        boxes.append(box(min(xs) - half, min(ys) - half, max(xs) + half, max(ys) + half))
    merged = shapely.union_all(boxes).simplify(half / 2)
    pieces = merged.geoms if isinstance(merged, MultiPolygon) else [merged]
    return [
        [(round(x, 2), round(y, 2)) for x, y in piece.exterior.coords]
        for piece in pieces
        if isinstance(piece, Polygon) and not piece.is_empty
    ]
