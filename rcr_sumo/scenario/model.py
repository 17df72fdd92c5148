"""A scenario as rcr-sumo runs it: every table read, checked and resolved.

:func:`rcr_sumo.scenario.load.load_scenario` builds a :class:`Scenario` from a file; the
checks that need the net's map (start and goal on walkable ground the task allows) are
:meth:`Scenario.check_on_map`'s, run once before any episode.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import shapely
from scipy import ndimage

from rcr_sumo.errors import RcrError, ScenarioError
from rcr_sumo.ltl import to_buchi
from rcr_sumo.maps.area import AreaConfig
from rcr_sumo.maps.nets import NetFiles
from rcr_sumo.maps.rasterise import cached_semantic_map
from rcr_sumo.maps.semantic_map import WALKABLE_CLASSES, Label, SemanticMap
from rcr_sumo.maps.town import TownMap
from rcr_sumo.navigator import NavigatorConfig
from rcr_sumo.relaxation.config import RelaxationConfig
from rcr_sumo.scenario.tables import EndpointSampling
from rcr_sumo.sim.safety import SafetyConfig
from rcr_sumo.sim.sumo.config import SumoConfig
from rcr_sumo.sim.sumo.traffic import TrafficConfig, TrafficFiles


@dataclass(frozen=True)
class TrafficSpec:
    """Where vehicles come from: SUMO's randomTrips (``random``), the user's own route files
    or ``.sumocfg`` (``files``), or nowhere (both None)."""

    random: TrafficConfig | None = None
    files: TrafficFiles | None = None

    @property
    def kind(self) -> str:
        return "random" if self.random else "files" if self.files else "none"


@dataclass(frozen=True)
class Scenario:
    """A scenario file's every setting, defaults filled in, paths resolved (see
    scenarios/README.md; :func:`rcr_sumo.scenario.effective_config` writes it back)."""

    path: Path
    name: str
    net: NetFiles
    resolution_m: float
    seed: int
    time_limit_s: float
    step_length_s: float
    output_dir: Path
    traffic: TrafficSpec
    task: str
    relaxation: RelaxationConfig
    navigator: NavigatorConfig  # with the robot, sensor, cost map, regions and crossing
    sumo: SumoConfig
    safety: SafetyConfig
    start_xy_m: tuple[float, float] | None = None
    goal_xy_m: tuple[float, float] | None = None
    sampling: EndpointSampling | None = None
    area: AreaConfig = AreaConfig()  # what part of a big town an episode maps
    propositions: tuple[str, ...] = ()  # the task's declared propositions
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False)  # the file as read

    def overridden(self, method: str | None = None, output_dir: Path | None = None) -> Scenario:
        """This scenario with the command line's overrides: a relaxation method, an output
        folder (None: keep the file's)."""
        scenario = self
        if method is not None:
            scenario = replace(scenario, relaxation=replace(self.relaxation, method=method))
        if output_dir is not None:
            scenario = replace(scenario, output_dir=Path(output_dir).resolve())
        return scenario

    def endpoints(self, semantic: SemanticMap, episode: int = 0):
        """Start and goal of an episode: the fixed ones, or episode ``episode``'s sample."""
        return self._fixed_or_sampled(sample_start_goal, semantic, episode)

    def _fixed_or_sampled(self, sampler, where, episode: int):
        """The fixed start and goal, or ``sampler``'s for ``episode`` on ``where`` (a map or
        a town), seeded by the scenario's sampling seed and the episode number."""
        if self.sampling is None:
            return self.start_xy_m, self.goal_xy_m
        rng = np.random.default_rng([self.sampling.seed, episode])
        return sampler(
            where,
            rng,
            self.sampling.min_distance_m,
            self.sampling.max_distance_m,
            clearance_m=self.navigator.dwa.robot_radius_m,
        )

    def check_against(self, semantic: SemanticMap) -> None:
        """Fixed start and goal must lie on the map, outside buildings, and the task must
        allow the ground the agent starts on (the start is never relaxed)."""
        for key, xy in (("agent.start_xy_m", self.start_xy_m), ("agent.goal_xy_m", self.goal_xy_m)):
            if xy is None:
                continue
            label = Label(int(semantic.label_at(*xy)))
            if label is Label.UNKNOWN:
                xmin, ymin, xmax, ymax = semantic.bounds_m
                inside = xmin <= xy[0] <= xmax and ymin <= xy[1] <= ymax
                where = "on no mapped ground (no lane or polygon)" if inside else "off the map"
                raise ScenarioError(
                    f"{self.path}: {key} = {list(xy)} is {where} "
                    f"(x {xmin:.0f}..{xmax:.0f}, y {ymin:.0f}..{ymax:.0f})"
                )
            if label is Label.BUILDING:
                raise ScenarioError(f"{self.path}: {key} = {list(xy)} is inside a building")
        if self.start_xy_m is not None:
            start_label = Label(int(semantic.label_at(*self.start_xy_m)))
            where = f"agent.start_xy_m = {list(self.start_xy_m)} is on {start_label.key}"
        else:
            start_label, where = Label.SIDEWALK, "agent.sample starts the agent on a sidewalk"
        if not self.task_allows_start(start_label):
            raise ScenarioError(
                f"{self.path}: {where}, which task.formula forbids from the first step "
                f"({self.task}); the start is never relaxed, so start where the task allows"
            )

    def task_allows_start(self, label: Label) -> bool:
        """Whether the task's automaton has a move on the first step for a start on
        ``label`` (the navigator's start check, before any episode runs)."""
        automaton = to_buchi(self.task)
        return bool(automaton.successors(automaton.initial, frozenset({label.key})))

    def semantic_map(self, cache_dir: Path | None = None) -> SemanticMap:
        """The net's semantic map (cached under ``cache_dir``, see rcr_sumo.caches); a net
        that cannot be read is this scenario's error."""
        try:
            return cached_semantic_map(self.net, self.resolution_m, cache_dir)
        except RcrError as error:
            raise ScenarioError(f"{self.path}: scenario.net: {error}") from None

    def town_map(self, cache_dir: Path | None = None) -> TownMap:
        """The net's ground for episodes (whole, or by area in a big town); a net that
        cannot be read is this scenario's error."""
        try:
            return TownMap(self.net, self.resolution_m, self.area, cache_dir)
        except RcrError as error:
            raise ScenarioError(f"{self.path}: scenario.net: {error}") from None

    def episode_map(
        self, town: TownMap, episode: int = 0
    ) -> tuple[SemanticMap, tuple[float, float], tuple[float, float]]:
        """Episode ``episode``'s map (the whole town's, or its area's), start and goal,
        checked as :meth:`check_against` checks them."""
        try:  # the net itself (read once, then cached)
            whole = town.whole_map() if town.whole else None
            town_m = whole.bounds_m if whole is not None else town.town_bounds()
        except RcrError as error:
            raise ScenarioError(f"{self.path}: scenario.net: {error}") from None
        if whole is not None:
            self.check_against(whole)
            with self._about_endpoints(episode):
                start, goal = self.endpoints(whole, episode)
            return whole, start, goal
        self._check_in_town(town_m)
        with self._about_endpoints(episode):
            start, goal = self._endpoints_in_town(town, episode)
            semantic = town.episode_map(start, goal)  # an area too big to map: said here
        self.check_against(semantic)
        return semantic, start, goal

    @contextmanager
    def _about_endpoints(self, episode: int):
        """An error in finding (or mapping around) the endpoints, as the scenario's: which
        table, which episode."""
        try:
            yield
        except RcrError as error:
            where = f"agent.sample, episode {episode}" if self.sampling is not None else "agent"
            raise ScenarioError(f"{self.path}: {where}: {error}") from None

    def _check_in_town(self, town_m: tuple[float, float, float, float]) -> None:
        """Fixed endpoints must lie in the town (in a big town, before any map is made)."""
        xmin, ymin, xmax, ymax = town_m
        for key, xy in (("agent.start_xy_m", self.start_xy_m), ("agent.goal_xy_m", self.goal_xy_m)):
            if xy is not None and not (xmin <= xy[0] <= xmax and ymin <= xy[1] <= ymax):
                raise ScenarioError(
                    f"{self.path}: {key} = {list(xy)} is off the map "
                    f"(x {xmin:.0f}..{xmax:.0f}, y {ymin:.0f}..{ymax:.0f})"
                )

    def _endpoints_in_town(self, town: TownMap, episode: int):
        return self._fixed_or_sampled(sample_start_goal_in_town, town, episode)

    def check_on_map(
        self, episodes: tuple[int, ...] = (0,), cache_dir: Path | None = None
    ) -> SemanticMap:
        """Every check that needs the map, in the caller's process before any worker:
        the net reads, start and goal are on walkable ground the task allows, and the
        sampler finds endpoints for ``episodes``. Returns the first episode's map."""
        town = self.town_map(cache_dir)
        maps = [self.episode_map(town, episode)[0] for episode in episodes]
        return maps[0]


def sample_start_goal(
    semantic: SemanticMap,
    rng: np.random.Generator,
    min_distance_m: float,
    max_distance_m: float,
    clearance_m: float = 0.3,
    attempts: int = 200,
) -> tuple[tuple[float, float], tuple[float, float]]:
    """A start and a goal on sidewalk cells with ``clearance_m`` of sidewalk around them,
    ``min_distance_m``-``max_distance_m`` apart, joined by walkable ground (a pair that
    no relaxation can join measures no method: downtown's pair 74 at ``79f4c03`` had its
    goal on a sidewalk walled in by buildings and unmapped ground).

    The start is drawn uniformly over the map's bounds, the goal uniformly over the ring
    around it, each in fixed batches of points of which the first on such a cell is kept.
    The generator draws the same numbers whatever the map holds, so an edit of the map
    redraws only the pairs whose points fall on the ground it changed (drawing among the
    map's sidewalk cells by index would redraw them all).
    """
    placeable = _placeable_mask(semantic, clearance_m)
    if np.count_nonzero(placeable) < 2:
        raise ScenarioError("the map has no sidewalk wide enough to place the agent on")
    areas = _walkable_areas(semantic)
    xmin, ymin, xmax, ymax = semantic.bounds_m
    for _ in range(attempts):
        x, y = rng.uniform(xmin, xmax, _BATCH), rng.uniform(ymin, ymax, _BATCH)
        start = _first_placeable(semantic, placeable, x, y)
        if start is None:
            continue
        goal = _goal_around(semantic, placeable, areas, start, min_distance_m, max_distance_m, rng)
        if goal is not None:
            return start, goal
    raise ScenarioError(
        f"no two sidewalk points {min_distance_m:g}-{max_distance_m:g} m apart were found"
    )


def sample_start_goal_in_town(
    town: TownMap,
    rng: np.random.Generator,
    min_distance_m: float,
    max_distance_m: float,
    clearance_m: float = 0.3,
    attempts: int = 50,
) -> tuple[tuple[float, float], tuple[float, float]]:
    """:func:`sample_start_goal` in a big town, without rasterising it whole.

    The start is a point drawn uniformly on the town's sidewalk area (a sidewalk element
    by its area, then a point in it), moved to the nearest sidewalk cell with
    ``clearance_m`` around it; the goal is drawn as :func:`sample_start_goal` draws it,
    on the ring around the start, on the map of a window that holds the ring.
    """
    sidewalks = town.sidewalk_elements()
    if not sidewalks:
        raise ScenarioError("the map has no sidewalk wide enough to place the agent on")
    weights = np.array([element.geometry.area for element in sidewalks])
    weights /= weights.sum()
    # the ring around a start within SNAP_M of the point, and the erosion's reach, all
    # inside the window
    reach_m = max_distance_m + clearance_m + _SNAP_M + 2 * town.resolution_m
    for _ in range(attempts):
        px, py = _point_in(sidewalks[int(rng.choice(len(sidewalks), p=weights))], rng)
        window = town.map_of((px - reach_m, py - reach_m, px + reach_m, py + reach_m))
        placeable = _placeable_mask(window, clearance_m)
        rows, cols = np.nonzero(placeable)
        if len(rows) == 0:
            continue
        x, y = window.cell_centre(rows, cols)
        nearest = int(np.argmin(np.hypot(x - px, y - py)))
        if math.hypot(x[nearest] - px, y[nearest] - py) > _SNAP_M:
            continue  # a sidewalk too narrow to stand on here: draw again
        start = (float(x[nearest]), float(y[nearest]))
        areas = _walkable_areas(window)
        goal = _goal_around(window, placeable, areas, start, min_distance_m, max_distance_m, rng)
        if goal is not None:
            return start, goal
    raise ScenarioError(
        f"no two sidewalk points {min_distance_m:g}-{max_distance_m:g} m apart were found"
    )


_SNAP_M = 3.0  # a drawn start this far from ground the agent fits on is drawn again
_BATCH = 512  # points drawn at a time for one endpoint; the first placeable one is kept


def _placeable_mask(semantic: SemanticMap, clearance_m: float) -> np.ndarray:
    """The sidewalk cells with ``clearance_m`` of sidewalk around them."""
    sidewalk = semantic.labels == Label.SIDEWALK
    radius_cells = max(int(math.ceil(clearance_m / semantic.resolution_m)), 0)
    if radius_cells:
        sidewalk = ndimage.binary_erosion(sidewalk, iterations=radius_cells)
    return sidewalk


def _walkable_areas(semantic: SemanticMap) -> np.ndarray:
    """Each cell's connected area of walkable ground (0: not walkable). 4-connected, as
    the global path is: its diagonal steps need both cells beside them free."""
    walkable = np.isin(semantic.labels, [Label.from_key(key) for key in WALKABLE_CLASSES])
    return ndimage.label(walkable)[0]


def _first_placeable(semantic: SemanticMap, placeable: np.ndarray, x, y, keep=None):
    """Centre of the cell of the first point (in draw order) on a placeable cell that
    ``keep`` (a mask over the centres, or None) allows; None if there is none."""
    row, col = semantic.cell_of(x, y)
    inside = semantic.contains_cell(row, col)
    hit = np.zeros(len(row), dtype=bool)
    hit[inside] = placeable[row[inside], col[inside]]
    cx, cy = semantic.cell_centre(row, col)
    found = np.flatnonzero(hit)
    if keep is not None and len(found):
        found = found[keep(cx[found], cy[found])]
    if not len(found):
        return None
    return float(cx[found[0]]), float(cy[found[0]])


def _goal_around(semantic, placeable, areas, start, min_distance_m, max_distance_m, rng):
    """A goal drawn uniformly on the ring ``min_distance_m``-``max_distance_m`` around
    ``start`` (by area), on a placeable cell whose centre is in the ring, in the start's
    walkable area (``areas``: :func:`_walkable_areas`); None if one batch finds none."""
    radius_m = np.sqrt(rng.uniform(min_distance_m**2, max_distance_m**2, _BATCH))
    angle_rad = rng.uniform(0.0, 2.0 * math.pi, _BATCH)
    x = start[0] + radius_m * np.cos(angle_rad)
    y = start[1] + radius_m * np.sin(angle_rad)

    start_area = areas[semantic.cell_of(*start)]

    def in_ring(cx, cy):
        distance_m = np.hypot(cx - start[0], cy - start[1])
        row, col = semantic.cell_of(cx, cy)  # of placeable cells: on the map
        joined = areas[row, col] == start_area
        return (distance_m >= min_distance_m) & (distance_m <= max_distance_m) & joined

    return _first_placeable(semantic, placeable, x, y, keep=in_ring)


def _point_in(element, rng: np.random.Generator) -> tuple[float, float]:
    """A point drawn uniformly in an element's area (rejection in its bounding box)."""
    geometry = element.geometry
    xmin, ymin, xmax, ymax = geometry.bounds
    for _ in range(20):
        x, y = rng.uniform(xmin, xmax, 64), rng.uniform(ymin, ymax, 64)
        inside = np.flatnonzero(shapely.contains_xy(geometry, x, y))
        if len(inside):
            return float(x[inside[0]]), float(y[inside[0]])
    point = geometry.representative_point()  # a sliver: any point of it will do
    return point.x, point.y
