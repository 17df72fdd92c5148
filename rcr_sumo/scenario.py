"""Scenario files: TOML in, frozen and validated settings out.

A scenario names a net, its traffic, the agent's start and goal (fixed, or sampled on
sidewalks by seed), the LTL task, the relaxation method, the robot and its sensor, and
where results go. Every mistake is an error naming the file and the key; paths resolve
relative to the scenario file. See scenarios/README.md for every key.
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import tomllib
from scipy import ndimage

from rcr_sumo.errors import RcrError, ScenarioError
from rcr_sumo.ltl import parse, to_buchi
from rcr_sumo.maps.nets import NetFiles, resolve_net
from rcr_sumo.maps.rasterise import cached_semantic_map
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.maps.street_grid import street_grid
from rcr_sumo.planning.dwa import DwaConfig
from rcr_sumo.relaxation.commonsense import NumberbatchScores, PaperScores
from rcr_sumo.relaxation.config import RelaxationConfig
from rcr_sumo.sim.perception import SensorConfig
from rcr_sumo.sim.traffic import TrafficConfig, TrafficFiles

SIDEWALKS_ONLY = "F goal & G(!road & !crosswalk & !grass)"
# Propositions a task may name without declaring them: the map's classes, one region of a
# class by its name (crosswalk_9375, crosswalk_9375_1), and the goal. Anything else is
# true nowhere, so `G !raod` would silently allow the road: it must be declared.
CLASS_PROPOSITIONS = tuple(label.key for label in Label)
GOAL_PROPOSITION = "goal"
REGION_NAME = re.compile(rf"(?:{'|'.join(CLASS_PROPOSITIONS)})_\d+(?:_\d+)?")
SCENARIO_FORMAT = 1
ROBOT_KEYS = tuple(f.name for f in dataclasses.fields(DwaConfig) if f.name != "dt_s")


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
class EndpointSampling:
    """Start and goal drawn on sidewalks, ``min_distance_m``..``max_distance_m`` apart."""

    seed: int
    min_distance_m: float
    max_distance_m: float


@dataclass(frozen=True)
class Scenario:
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
    robot: DwaConfig
    sensor: SensorConfig
    start_xy_m: tuple[float, float] | None = None
    goal_xy_m: tuple[float, float] | None = None
    sampling: EndpointSampling | None = None
    raw: Mapping[str, Any] = field(default_factory=dict, repr=False)  # for logs' metadata

    def endpoints(self, semantic: SemanticMap, episode: int = 0):
        """Start and goal of an episode: the fixed ones, or episode ``episode``'s sample."""
        if self.sampling is None:
            return self.start_xy_m, self.goal_xy_m
        rng = np.random.default_rng([self.sampling.seed, episode])
        return sample_start_goal(
            semantic,
            rng,
            self.sampling.min_distance_m,
            self.sampling.max_distance_m,
            clearance_m=self.robot.robot_radius_m,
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

    def check_on_map(
        self, episodes: tuple[int, ...] = (0,), cache_dir: Path | None = None
    ) -> SemanticMap:
        """Every check that needs the map, in the caller's process before any worker:
        the net reads, start and goal are on walkable ground the task allows, and the
        sampler finds endpoints for ``episodes``."""
        semantic = self.semantic_map(cache_dir)
        self.check_against(semantic)
        for episode in episodes:
            try:
                self.endpoints(semantic, episode)
            except ScenarioError as error:
                where = f"{self.path}: agent.sample, episode {episode}"
                raise ScenarioError(f"{where}: {error}") from None
        return semantic


# --- reading ---------------------------------------------------------------------------


class _Table:
    """A TOML table being read: typed look-ups whose errors name the file and the key."""

    def __init__(self, path: Path, name: str, data: Mapping[str, Any]):
        self.path, self.name, self.data = path, name, data
        self.used: set[str] = set()

    def _where(self, key: str) -> str:
        return f"{self.path}: {self.name + '.' if self.name else ''}{key}"

    def get(self, key: str, kinds, default=None, *, required: bool = False):
        self.used.add(key)
        if key not in self.data:
            if required:
                raise ScenarioError(f"{self._where(key)} is missing")
            return default
        value = self.data[key]
        kinds = kinds if isinstance(kinds, tuple) else (kinds,)
        if float in kinds and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if isinstance(value, bool) and bool not in kinds or not isinstance(value, kinds):
            wanted = " or ".join(k.__name__ for k in kinds)
            raise ScenarioError(f"{self._where(key)} must be {wanted}, got {value!r}")
        return value

    def number(self, key: str, default=None, *, required=False, positive=False, minimum=None):
        value = self.get(key, float, default, required=required)
        if value is None:
            return None
        if not math.isfinite(value):
            raise ScenarioError(f"{self._where(key)} must be a finite number, got {value}")
        if positive and value <= 0:
            raise ScenarioError(f"{self._where(key)} must be positive, got {value}")
        if minimum is not None and value < minimum:
            raise ScenarioError(f"{self._where(key)} must be at least {minimum}, got {value}")
        return value

    def point(self, key: str):
        value = self.get(key, list)
        if value is None:
            return None
        if len(value) != 2 or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value
        ):
            raise ScenarioError(f"{self._where(key)} must be [x, y] in metres, got {value!r}")
        if not all(math.isfinite(v) for v in value):
            raise ScenarioError(f"{self._where(key)} must be finite numbers, got {value!r}")
        return (float(value[0]), float(value[1]))

    def file(self, key: str, *, required=False, must_exist=True) -> Path | None:
        value = self.get(key, str, required=required)
        if value is None:
            return None
        path = (self.path.parent / value).resolve()
        if must_exist and not path.exists():
            raise ScenarioError(f"{self._where(key)}: {value} does not exist ({path})")
        return path

    def table(self, key: str) -> _Table:
        value = self.get(key, dict, {})
        return _Table(self.path, f"{self.name}.{key}" if self.name else key, value)

    def finish(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            known = ", ".join(sorted(self.used)) or "none"
            raise ScenarioError(
                f"{self._where(unknown[0])}: unknown key (known keys here: {known})"
            )


def load_scenario(path: str | Path, semantic: SemanticMap | None = None) -> Scenario:
    """Read and validate a scenario file; with ``semantic``, check start and goal on it."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"scenario file {path} does not exist")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ScenarioError(f"{path}: not valid TOML ({error})") from None
    root = _Table(path.resolve(), "", data)
    scenario = _read(root, data)
    if semantic is not None:
        scenario.check_against(semantic)
    return scenario


def _read(root: _Table, data: Mapping[str, Any]) -> Scenario:
    path = root.path
    head = root.table("scenario")
    fmt = head.get("format", int, SCENARIO_FORMAT)
    if fmt != SCENARIO_FORMAT:
        raise ScenarioError(
            f"{path}: scenario.format {fmt} is not {SCENARIO_FORMAT}, "
            "the format this rcr-sumo reads"
        )
    name = head.get("name", str, path.stem)
    net_spec = head.get("net", str, required=True)
    try:
        net = resolve_net(path.parent / net_spec)
    except RcrError as error:
        raise ScenarioError(f"{path}: scenario.net: {error}") from None
    resolution_m = head.number("resolution_m", 0.5, positive=True)
    seed = head.get("seed", int, 0)
    time_limit_s = head.number("time_limit_s", 600.0, positive=True)
    step_length_s = head.number("step_length_s", 0.1, positive=True)
    output = head.get("output", str, f"out/{name}")
    output_dir = (path.parent / output).resolve()
    head.finish()

    traffic = _read_traffic(root.table("traffic"), seed)
    start, goal, sampling = _read_agent(root.table("agent"))
    sensor = _read_sensor(root.table("sensor"))
    robot = _read_robot(root.table("robot"), step_length_s)
    task = _read_task(root.table("task"))
    relaxation = _read_relaxation(root.table("relaxation"), seed, net)
    root.finish()
    return Scenario(
        path=path,
        name=name,
        net=net,
        resolution_m=resolution_m,
        seed=seed,
        time_limit_s=time_limit_s,
        step_length_s=step_length_s,
        output_dir=output_dir,
        traffic=traffic,
        task=task,
        relaxation=relaxation,
        robot=robot,
        sensor=sensor,
        start_xy_m=start,
        goal_xy_m=goal,
        sampling=sampling,
        raw=data,
    )


def _read_traffic(table: _Table, seed: int) -> TrafficSpec:
    kind = table.get("kind", str, "random")
    kinds = ("random", "routes", "sumocfg", "none")
    if kind not in kinds:
        raise ScenarioError(
            f"{table._where('kind')} must be one of {', '.join(kinds)}, got {kind!r}"
        )
    spec = TrafficSpec()
    try:
        if kind == "random":
            spec = TrafficSpec(
                random=TrafficConfig(
                    seed=table.get("seed", int, seed),
                    period_s=table.number("period_s", 2.0, positive=True),
                    end_s=table.number("end_s", 3600.0, positive=True),
                    fringe_factor=table.number("fringe_factor", 5.0, minimum=1.0),
                    min_distance_m=table.number("min_distance_m", 0.0, minimum=0.0),
                )
            )
        elif kind == "routes":
            names = table.get("route_files", list, required=True)
            if not names or not all(isinstance(name, str) for name in names):
                raise ScenarioError(f"{table._where('route_files')} must be a list of file names")
            routes = []
            for name in names:
                route = (table.path.parent / name).resolve()
                if not route.is_file():
                    raise ScenarioError(f"{table._where('route_files')}: {name} does not exist")
                routes.append(route)
            spec = TrafficSpec(files=TrafficFiles(route_paths=tuple(routes)))
        elif kind == "sumocfg":
            spec = TrafficSpec(files=TrafficFiles(sumocfg=table.file("sumocfg", required=True)))
    except ScenarioError:
        raise
    except RcrError as error:
        raise ScenarioError(f"{table.path}: traffic: {error}") from None
    table.finish()
    return spec


def _read_agent(table: _Table):
    start = table.point("start_xy_m")
    goal = table.point("goal_xy_m")
    sample = table.get("sample", dict)
    sampling = None
    if sample is not None:
        sample_table = table.table("sample")
        low = sample_table.number("min_distance_m", 50.0, minimum=0.0)
        high = sample_table.number("max_distance_m", 300.0, positive=True)
        if high < low:
            raise ScenarioError(
                f"{sample_table._where('max_distance_m')} must be at least min_distance_m ({low})"
            )
        sampling = EndpointSampling(sample_table.get("seed", int, 0), low, high)
        sample_table.finish()
        if start is not None or goal is not None:
            raise ScenarioError(
                f"{table.path}: agent: give start_xy_m and goal_xy_m, or agent.sample, not both"
            )
    elif start is None or goal is None:
        raise ScenarioError(
            f"{table.path}: agent needs start_xy_m and goal_xy_m, or an agent.sample table"
        )
    table.finish()
    return start, goal, sampling


def _read_sensor(table: _Table) -> SensorConfig:
    full = table.get("full", bool, False)
    range_m = table.number("range_m", 20.0, positive=True)
    line_of_sight = table.get("line_of_sight", bool, False)
    table.finish()
    return SensorConfig(range_m=range_m, full=full, line_of_sight=line_of_sight)


def _read_robot(table: _Table, step_length_s: float) -> DwaConfig:
    values = {}
    for key in ROBOT_KEYS:  # every key is looked up, so an unknown one's error lists them
        default = getattr(DwaConfig, key)
        kind = float if isinstance(default, float) else type(default)
        values[key] = table.get(key, kind, default)
    table.finish()
    try:
        return DwaConfig(dt_s=step_length_s, **values)
    except RcrError as error:
        raise ScenarioError(f"{table.path}: robot: {error}") from None


def _read_task(table: _Table) -> str:
    formula = table.get("formula", str, SIDEWALKS_ONLY)
    declared = _declared_propositions(table)
    table.finish()
    try:
        parsed = parse(formula)
    except RcrError as error:
        raise ScenarioError(f"{table._where('formula')}: {error}") from None
    if GOAL_PROPOSITION not in parsed.propositions:
        raise ScenarioError(f"{table._where('formula')} must mention the proposition 'goal'")
    unknown = sorted(
        name
        for name in parsed.propositions
        if name not in CLASS_PROPOSITIONS
        and name != GOAL_PROPOSITION
        and not REGION_NAME.fullmatch(name)
        and name not in declared
    )
    if unknown:
        raise ScenarioError(
            f"{table._where('formula')} names {', '.join(map(repr, unknown))}, which no map "
            f"or task defines; known: the classes {', '.join(CLASS_PROPOSITIONS)}, one region "
            f"by name (crosswalk_9375), and {GOAL_PROPOSITION} (declare others in "
            "task.propositions)"
        )
    return formula


def _declared_propositions(table: _Table) -> frozenset[str]:
    """``task.propositions``: extra proposition names the formula may use. No region of the
    map carries them, so they are false everywhere (see scenarios/README.md)."""
    names = table.get("propositions", list, [])
    for name in names:
        if not isinstance(name, str):
            raise ScenarioError(f"{table._where('propositions')} must be a list of names")
        try:
            valid = parse(name).propositions == frozenset({name})
        except RcrError:
            valid = False
        if not valid:
            raise ScenarioError(
                f"{table._where('propositions')}: {name!r} is not a proposition name"
            )
    return frozenset(names)


MANHATTAN_AXES = ("map", "streets")


def _manhattan_angle_deg(table: _Table, net: NetFiles) -> float:
    """``manhattan_axes``: "map" (the map's x/y, the paper's), "streets" (the net's street
    grid, :func:`rcr_sumo.maps.street_grid.street_grid`) or an angle in degrees."""
    value = table.get("manhattan_axes", (str, float), "map")
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ScenarioError(f"{table._where('manhattan_axes')} must be finite, got {value}")
        return value
    if value not in MANHATTAN_AXES:
        raise ScenarioError(
            f"{table._where('manhattan_axes')} must be one of {', '.join(MANHATTAN_AXES)} "
            f"or an angle in degrees, got {value!r}"
        )
    if value == "map":
        return 0.0
    try:
        return street_grid(net.net_path).angle_deg
    except RcrError as error:
        raise ScenarioError(f"{table._where('manhattan_axes')}: {error}") from None


def _read_relaxation(table: _Table, seed: int, net: NetFiles) -> RelaxationConfig:
    method = table.get("method", str, "reactive")
    manhattan_angle_deg = _manhattan_angle_deg(table, net)
    threshold_m = table.number("threshold_m", 10.0)
    crossover = table.number("grass_over_crosswalk_m")
    weight = table.number("weight", None if crossover is not None else 3.887)
    source_spec = table.get("commonsense", str, "paper")
    random_seed = table.get("seed", int, seed)
    max_relaxations = table.get("max_relaxations", int, 50)
    table.finish()
    try:
        commonsense = _commonsense_source(table, source_spec)
        return RelaxationConfig(
            method=method,
            threshold_m=threshold_m,
            weight=weight,
            grass_over_crosswalk_m=crossover,
            commonsense=commonsense,
            seed=random_seed,
            max_relaxations=max_relaxations,
            manhattan_angle_deg=manhattan_angle_deg,
        )
    except ScenarioError:
        raise
    except RcrError as error:
        raise ScenarioError(f"{table.path}: relaxation: {error}") from None


def _commonsense_source(table: _Table, spec: str):
    if spec == "paper":
        return PaperScores()
    path = (table.path.parent / spec).resolve()
    if not path.is_file():
        raise ScenarioError(
            f"{table._where('commonsense')}: give 'paper' or a Numberbatch file; "
            f"{spec} does not exist"
        )
    return NumberbatchScores.from_file(path, ["crosswalk", "grass", "road"])


# --- sampling endpoints ----------------------------------------------------------------------


def sample_start_goal(
    semantic: SemanticMap,
    rng: np.random.Generator,
    min_distance_m: float,
    max_distance_m: float,
    clearance_m: float = 0.3,
    attempts: int = 2000,
) -> tuple[tuple[float, float], tuple[float, float]]:
    """A start and a goal on sidewalk cells with ``clearance_m`` of sidewalk around them."""
    sidewalk = semantic.labels == Label.SIDEWALK
    radius_cells = max(int(math.ceil(clearance_m / semantic.resolution_m)), 0)
    if radius_cells:
        sidewalk = ndimage.binary_erosion(sidewalk, iterations=radius_cells)
    rows, cols = np.nonzero(sidewalk)
    if len(rows) < 2:
        raise ScenarioError("the map has no sidewalk wide enough to place the agent on")
    x, y = semantic.cell_centre(rows, cols)
    for _ in range(attempts):
        start = int(rng.integers(len(x)))
        distance = np.hypot(x - x[start], y - y[start])
        choices = np.nonzero((distance >= min_distance_m) & (distance <= max_distance_m))[0]
        if len(choices):
            goal = int(choices[rng.integers(len(choices))])
            return (float(x[start]), float(y[start])), (float(x[goal]), float(y[goal]))
    raise ScenarioError(
        f"no two sidewalk points {min_distance_m:g}-{max_distance_m:g} m apart were found"
    )
