"""Every table a scenario file may hold, and the configuration dataclass each one builds.

:data:`TABLES` is the one list: the reader reads it, ``--print-config`` writes it, and
scenarios/README.md's key reference is generated from it (``tools/scenario_keys.py``).
The scenario's own tables (``[scenario]``, ``[agent]``, ``[agent.sample]``, ``[task]``)
are dataclasses here, checked as the others are.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from rcr_sumo.errors import (
    ConfigError,
    RcrError,
    require,
    require_integer,
    require_non_negative,
    require_positive,
)
from rcr_sumo.ltl import parse
from rcr_sumo.maps.area import AreaConfig
from rcr_sumo.maps.semantic_map import Label
from rcr_sumo.navigator import NavigatorConfig
from rcr_sumo.planning.crossing import CrossingConfig
from rcr_sumo.planning.dwa import DwaConfig
from rcr_sumo.planning.global_path import CostMapConfig
from rcr_sumo.regions.growing import RegionConfig
from rcr_sumo.relaxation.config import RelaxationConfig
from rcr_sumo.scenario.forms import Form, TableSpec
from rcr_sumo.sim.perception import SensorConfig
from rcr_sumo.sim.safety import SafetyConfig
from rcr_sumo.sim.sumo.config import SumoConfig
from rcr_sumo.sim.sumo.traffic import TrafficConfig

SCENARIO_FORMAT = 1
SIDEWALKS_ONLY = "F goal & G(!road & !crosswalk & !grass)"
# Propositions a task may name without declaring them: the map's classes, one region of a
# class by its name (crosswalk_9375, crosswalk_9375_1), and the goal. Anything else is
# true nowhere, so `G !raod` would silently allow the road: it must be declared.
CLASS_PROPOSITIONS = tuple(label.key for label in Label)
GOAL_PROPOSITION = "goal"
REGION_NAME = re.compile(rf"(?:{'|'.join(CLASS_PROPOSITIONS)})_\d+(?:_\d+)?")
NAME = re.compile(r"[\w.-]+")  # a scenario's name is part of its logs' file names
TRAFFIC_KINDS = ("random", "routes", "sumocfg", "none")
MANHATTAN_AXES = ("map", "streets")


@dataclass(frozen=True)
class ScenarioTable:
    """The town, the seed, the clock and where results go."""

    name: str = ""  # the episodes' and logs' name
    net: str = ""  # a net folder or .net.xml[.gz] file (nets/README.md)
    format: int = SCENARIO_FORMAT  # the scenario format this rcr-sumo reads
    resolution_m: float = 0.5  # the semantic map's cell size
    seed: int = 0  # SUMO's seed, and the traffic's and the relaxation's unless they set one
    time_limit_s: float = 600.0  # simulated time before the episode ends
    step_length_s: float = 0.1  # SUMO's step and the control period
    output: str = ""  # the folder for logs and pictures (rcr-sumo run --output overrides it)

    def __post_init__(self) -> None:
        named = isinstance(self.name, str) and bool(NAME.fullmatch(self.name))
        require(self, "name", named, "a name of letters, digits, '.', '_' and '-'")
        require(self, "net", bool(self.net), "a net folder or file")
        ok = self.format == SCENARIO_FORMAT
        require(self, "format", ok, f"{SCENARIO_FORMAT}, the format this rcr-sumo reads")
        require_positive(self, "resolution_m", "time_limit_s", "step_length_s")
        require_integer(self, "seed")
        require(self, "output", bool(self.output), "a folder")


@dataclass(frozen=True)
class AgentTable:
    """Where the agent starts and what it walks to: both points, or an [agent.sample]."""

    # in the net's x/y metres; not in a building, not off the map, on ground the task
    # allows (a start is never relaxed)
    start_xy_m: tuple[float, float] | None = None
    goal_xy_m: tuple[float, float] | None = None  # (the same)

    def __post_init__(self) -> None:
        for name in ("start_xy_m", "goal_xy_m"):
            point = getattr(self, name)
            finite = point is None or all(map(math.isfinite, point))
            require(self, name, finite, "[x, y], two finite numbers in metres")


@dataclass(frozen=True)
class EndpointSampling:
    """Start and goal drawn on sidewalks by (seed, episode number), this far apart and
    joined by walkable ground (:func:`rcr_sumo.scenario.model.sample_start_goal`)."""

    seed: int = 0  # with the episode number: the same pair for the same episode
    min_distance_m: float = 50.0  # start and goal lie this far apart (a straight line) ...
    max_distance_m: float = 300.0  # ... up to this far

    def __post_init__(self) -> None:
        require_integer(self, "seed")
        require_non_negative(self, "min_distance_m")
        require_positive(self, "max_distance_m")
        at_least = f"at least min_distance_m ({self.min_distance_m:g})"
        require(self, "max_distance_m", self.max_distance_m >= self.min_distance_m, at_least)


@dataclass(frozen=True)
class TaskTable:
    """The LTL task: it must mention ``goal``; other names, see "Task propositions"."""

    formula: str = SIDEWALKS_ONLY  # must mention goal
    propositions: tuple[str, ...] = ()  # names the formula may use beyond the built-in ones

    def __post_init__(self) -> None:
        for name in self.propositions:
            try:
                valid = parse(name).propositions == frozenset({name})
            except RcrError:
                valid = False
            allowed = f"a list of proposition names ({name!r} is not one)"
            require(self, "propositions", valid, allowed)
        try:
            parsed = parse(self.formula)
        except RcrError as error:
            allowed = f"an LTL formula ({error})"
            raise ConfigError("TaskTable", "formula", self.formula, allowed) from None
        mentions = f"a formula that mentions the proposition {GOAL_PROPOSITION!r}"
        require(self, "formula", GOAL_PROPOSITION in parsed.propositions, mentions)
        unknown = sorted(
            name
            for name in parsed.propositions
            if name not in CLASS_PROPOSITIONS
            and name != GOAL_PROPOSITION
            and not REGION_NAME.fullmatch(name)
            and name not in self.propositions
        )
        known = (
            f"a formula of known propositions, not {', '.join(map(repr, unknown))}: the "
            f"classes {', '.join(CLASS_PROPOSITIONS)}, one region by name (crosswalk_9375) "
            f"and {GOAL_PROPOSITION}; declare others in task.propositions"
        )
        require(self, "formula", not unknown, known)


def _commonsense_name(source) -> str:
    return getattr(source, "source", source.name)  # a Numberbatch file, or "paper"


COMMONSENSE = Form(
    "'paper' or a ConceptNet Numberbatch file",
    lambda v: isinstance(v, str),
    write=_commonsense_name,
)
# The scenario's own defaults where they are not the dataclass's (kept as they were).
TRAFFIC_DEFAULTS = {"period_s": 2.0, "fringe_factor": 5.0}
ROBOT_RADIUS = "robot.robot_radius_m"

SCENARIO = TableSpec(
    "scenario",
    ScenarioTable,
    "the town, the seed, the clock and where results go",
    required=("net",),
    default_notes={"name": "the file's name", "output": '"out/" + name'},
)
TRAFFIC = TableSpec(
    "traffic",
    TrafficConfig,
    "the vehicles: SUMO's randomTrips (kind random: these keys), the user's files, or none",
    defaults=TRAFFIC_DEFAULTS,
    default_notes={"seed": "scenario.seed"},
    extra_keys={
        "kind": "random | routes | sumocfg | none (default random)",
        "route_files": 'kind = "routes": a list of SUMO route files',
        "sumocfg": 'kind = "sumocfg": a .sumocfg (its net is replaced by the scenario\'s)',
    },
)
AGENT = TableSpec("agent", AgentTable, "the agent's fixed start and goal")
SAMPLE = TableSpec(
    "agent.sample", EndpointSampling, "instead of fixed points: sampled on sidewalks"
)
AREA = TableSpec(
    "area",
    AreaConfig,
    "the part of a big town an episode maps: start and goal's box and a margin",
)
SENSOR = TableSpec(
    "sensor", SensorConfig, "the semantic LiDAR; unseen ground is planned through"
)
ROBOT = TableSpec(
    "robot",
    DwaConfig,
    "the robot's limits and its local planner (the DWA)",
    derived={"dt_s": "scenario.step_length_s"},
)
TASK = TableSpec("task", TaskTable, "the LTL task")
RELAXATION = TableSpec(
    "relaxation",
    RelaxationConfig,
    "how the task is relaxed (the paper's Eqs. 2-5)",
    forms={"commonsense": COMMONSENSE},
    default_notes={
        "seed": "scenario.seed",
        "weight": "3.887, the paper's; none when grass_over_crosswalk_m is given",
    },
    extra_keys={
        "manhattan_axes": '"map" (0), "streets" (the street grid\'s angle) or an angle: '
        "sets manhattan_angle_deg"
    },
)
NAVIGATOR = TableSpec(
    "navigator",
    NavigatorConfig,
    "when the agent replans and asks the relaxation",
    derived={
        "dwa": "[robot]",
        "cost_map": "[cost_map]",
        "regions": "[regions]",
        "sensor": "[sensor]",
        "crossing": "[crossing]",
    },
)
COST_MAP = TableSpec(
    "cost_map",
    CostMapConfig,
    "the global path's costs near the corridor's edges",
    derived={"robot_radius_m": ROBOT_RADIUS},
)
REGIONS = TableSpec("regions", RegionConfig, "how map cells are grouped into regions")
CROSSING = TableSpec(
    "crossing", CrossingConfig, "the crossing guard: when a road or crosswalk may be entered"
)
SUMO = TableSpec(
    "sumo",
    SumoConfig,
    "how SUMO runs and how the agent appears in it",
    derived={
        "step_length_s": "scenario.step_length_s",
        "seed": "scenario.seed",
        "agent_radius_m": ROBOT_RADIUS,
    },
)
SAFETY = TableSpec(
    "safety",
    SafetyConfig,
    "the agent's own collision and near-miss check",
    derived={"robot_radius_m": ROBOT_RADIUS},
)
TABLES = (
    SCENARIO,
    TRAFFIC,
    AGENT,
    SAMPLE,
    AREA,
    SENSOR,
    ROBOT,
    TASK,
    RELAXATION,
    NAVIGATOR,
    COST_MAP,
    REGIONS,
    CROSSING,
    SUMO,
    SAFETY,
)
