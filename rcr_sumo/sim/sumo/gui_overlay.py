"""What an episode draws over the town in sumo-gui: the agent, its planned path, the regions
its task forbids and the ones it relaxed, as sumo-gui's polygons and POIs (traci).

The drawing is plain data (points in the net's metres); what to draw is the episode's
business (:mod:`rcr_sumo.evaluation.gui_view`). Shapes are only drawn: SUMO's vehicles and
persons take no notice of polygons or POIs, so the episode stays the same step for step.
"""

from __future__ import annotations

import os
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import ModuleType

from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.sumo.gui import GuiError, GuiSettings

Color = tuple[int, int, int, int]
Points = Sequence[tuple[float, float]]

AGENT_POI_ID = "rcr_agent_marker"
PATH_POLYGON_ID = "rcr_planned_path"
AGENT_COLOR: Color = (255, 0, 255, 255)  # magenta: no other colour of the GUI's default scheme
AGENT_SIZE_M = 2.0  # drawn larger than the 0.6 m robot, to be seen from a town's view
PATH_COLOR: Color = (0, 90, 255, 255)
PATH_WIDTH_M = 0.4
# layers above the net (lanes are drawn at 0): regions, then the path, then the agent
REGION_LAYER, PATH_LAYER, AGENT_LAYER = 100, 110, 120
# the view at the start and in the screenshot: this far around the agent [m]
VIEW_HALF_WIDTH_M = 40.0
# the view moves to the agent once it is within this fraction of the view's size of an edge
EDGE_FRACTION = 0.15
SCREENSHOT_WAIT_S = 10.0  # sumo-gui writes the picture at its next redraw


class GuiOverlay:
    """The episode's shapes in sumo-gui's main view, added once and then moved or reshaped."""

    def __init__(self, api: ModuleType, settings: GuiSettings):
        self._api = api
        self._settings = settings
        self._view = ""
        self._agent_drawn = False
        self._path_drawn = False
        self._regions: dict[str, tuple[Color, tuple]] = {}  # drawn polygon -> (colour, shape)
        self._pending: tuple[Path, Path] | None = None  # (partial file, path) asked for
        self._taken = False

    def follow(self, start: Pose) -> None:
        """Centre the main view on the agent's start (:meth:`agent` keeps it in view).

        Not sumo-gui's own tracking of the agent's person: off the roads the person stays on
        its far-away home edge as far as the GUI's drawing goes, and the view went there."""
        self._view = self._api.gui.DEFAULT_VIEW
        self._show_around(start)
        self.agent(start)

    def agent(self, pose: Pose, keep_in_view: bool = False) -> None:
        """The agent's marker at ``pose``; ``keep_in_view``: if it is near the view's edge,
        the view moves to centre it (the user's zoom stays)."""
        if keep_in_view and self._view:
            gui = self._api.gui
            (x0, y0), (x1, y1) = gui.getBoundary(self._view)
            margin_x, margin_y = (x1 - x0) * EDGE_FRACTION, (y1 - y0) * EDGE_FRACTION
            if not (x0 + margin_x < pose.x_m < x1 - margin_x
                    and y0 + margin_y < pose.y_m < y1 - margin_y):
                gui.setOffset(self._view, pose.x_m, pose.y_m)
        poi = self._api.poi
        if not self._agent_drawn:
            poi.add(AGENT_POI_ID, pose.x_m, pose.y_m, AGENT_COLOR, poiType="rcr agent",
                    layer=AGENT_LAYER, width=AGENT_SIZE_M, height=AGENT_SIZE_M)
            self._agent_drawn = True
        else:
            poi.setPosition(AGENT_POI_ID, pose.x_m, pose.y_m)

    def path(self, points: Points) -> None:
        """The planned path as a line (an empty one hides it)."""
        polygon = self._api.polygon
        shape = [(float(x), float(y)) for x, y in points]
        if len(shape) < 2:
            if self._path_drawn:
                polygon.remove(PATH_POLYGON_ID)
                self._path_drawn = False
            return
        if self._path_drawn:
            polygon.setShape(PATH_POLYGON_ID, shape)
        else:
            polygon.add(PATH_POLYGON_ID, shape, PATH_COLOR, fill=False, polygonType="rcr path",
                        layer=PATH_LAYER, lineWidth=PATH_WIDTH_M)
            self._path_drawn = True

    def regions(self, shapes: Mapping[str, tuple[Color, Points]]) -> None:
        """Exactly these filled polygons (name -> (colour, outline)); the others go."""
        polygon = self._api.polygon
        for name in sorted(set(self._regions) - set(shapes)):
            polygon.remove(name)
            del self._regions[name]
        for name, (color, points) in sorted(shapes.items()):
            shape = tuple((float(x), float(y)) for x, y in points)
            drawn = self._regions.get(name)
            if drawn == (color, shape):
                continue
            if drawn is None:
                polygon.add(name, list(shape), color, fill=True, polygonType="rcr region",
                            layer=REGION_LAYER)
            else:
                polygon.setShape(name, list(shape))
                polygon.setColor(name, color)
            self._regions[name] = (color, shape)

    def screenshot_due(self, time_s: float) -> bool:
        """Whether the screenshot asked for at a time is due at episode time ``time_s``."""
        at_s = self._settings.screenshot_at_s
        return self._can_ask() and at_s is not None and time_s >= at_s

    def ask_screenshot(self, centre: Pose) -> None:
        """Ask sumo-gui for the screenshot of the view around ``centre``: it draws it at the
        next SUMO step (the episode's own: asking changes no step), then :meth:`collect`.
        It writes a file beside the path, renamed once complete: no half-written picture
        appears under the path's name."""
        if not self._can_ask():
            return
        path = Path(self._settings.screenshot_path).resolve()
        path.parent.mkdir(parents=True, exist_ok=True)
        partial = path.with_name(f".{path.stem}.partial{path.suffix}")
        partial.unlink(missing_ok=True)
        self._show_around(centre)
        self._api.gui.screenshot(self._view, str(partial))  # the view's own size
        self._pending = (partial, path)

    def collect_screenshot(self) -> Path | None:
        """After the step that followed :meth:`ask_screenshot`: wait for the picture and give
        it its name (None if none was asked for)."""
        if self._pending is None:
            return None
        (partial, path), self._pending = self._pending, None
        deadline = time.monotonic() + SCREENSHOT_WAIT_S
        while not _complete_png(partial):
            if time.monotonic() > deadline:
                partial.unlink(missing_ok=True)
                raise GuiError(f"sumo-gui wrote no screenshot to {path}")
            time.sleep(0.1)
        os.replace(partial, path)
        self._taken = True
        return path

    def last_screenshot(self, centre: Pose) -> Path | None:
        """At the episode's end: the screenshot not taken yet, with one more SUMO step to
        draw it (nothing is recorded after the episode's end)."""
        self.ask_screenshot(centre)
        if self._pending is None:
            return None
        self._api.simulationStep()
        return self.collect_screenshot()

    def _can_ask(self) -> bool:
        has_path = self._settings.screenshot_path is not None
        return has_path and bool(self._view) and not self._taken and self._pending is None

    def _show_around(self, pose: Pose) -> None:
        half = VIEW_HALF_WIDTH_M
        self._api.gui.setBoundary(self._view, pose.x_m - half, pose.y_m - half,
                                  pose.x_m + half, pose.y_m + half)


def _complete_png(path: Path) -> bool:
    """Whether ``path`` holds a PNG written to its end (its last chunk, IEND, is there)."""
    try:
        with path.open("rb") as file:
            head = file.read(8)
            file.seek(max(0, path.stat().st_size - 12))
            tail = file.read()
    except OSError:
        return False
    return head == b"\x89PNG\r\n\x1a\n" and b"IEND" in tail
