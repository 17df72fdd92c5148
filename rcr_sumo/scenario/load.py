"""Reading a scenario file: TOML in, a frozen and checked :class:`Scenario` out.

Every table of :data:`~rcr_sumo.scenario.tables.TABLES` is read with
:func:`~rcr_sumo.scenario.forms.read_table`: the keys and their forms are checked there,
the values by the dataclasses themselves. What is left here is what spans tables (the
DWA's step is the scenario's, every vehicle range within SUMO's), the kinds of traffic,
the agent's two ways to get its endpoints, and paths, resolved against the file's folder.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import tomllib

from rcr_sumo.errors import RcrError, ScenarioError
from rcr_sumo.maps.nets import NetFiles, resolve_net
from rcr_sumo.maps.street_grid import street_grid
from rcr_sumo.planning.crossing import CrossingConfig
from rcr_sumo.planning.dwa import DwaConfig
from rcr_sumo.relaxation.commonsense import NumberbatchScores, PaperScores
from rcr_sumo.relaxation.config import RelaxationConfig
from rcr_sumo.scenario.forms import (
    NUMBER,
    STRING,
    STRINGS,
    Form,
    Site,
    check_keys,
    read_table,
    read_value,
    subtable,
)
from rcr_sumo.scenario.model import Scenario, TrafficSpec
from rcr_sumo.scenario.tables import (
    AGENT,
    AREA,
    COST_MAP,
    CROSSING,
    MANHATTAN_AXES,
    NAVIGATOR,
    REGIONS,
    RELAXATION,
    ROBOT,
    SAFETY,
    SAMPLE,
    SCENARIO,
    SENSOR,
    SUMO,
    TABLES,
    TASK,
    TRAFFIC,
    TRAFFIC_KINDS,
    ScenarioTable,
)
from rcr_sumo.sim.sumo.config import SumoConfig
from rcr_sumo.sim.sumo.traffic import TrafficFiles

# The episode logs the vehicles within this range of the agent (rcr_sumo.evaluation):
# SUMO must report them that far.
VEHICLES_LOGGED_RANGE_M = 30.0
TOP_TABLES = tuple(spec.name for spec in TABLES if "." not in spec.name)


def load_scenario(path: str | Path, semantic=None) -> Scenario:
    """Read and check a scenario file; with ``semantic``, check start and goal on it."""
    path = Path(path)
    if not path.is_file():
        raise ScenarioError(f"scenario file {path} does not exist")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as error:
        raise ScenarioError(f"{path}: not valid TOML ({error})") from None
    scenario = read_scenario(path.resolve(), data)
    if semantic is not None:
        scenario.check_against(semantic)
    return scenario


def read_scenario(path: Path, data: Mapping[str, Any]) -> Scenario:
    """The scenario of the TOML document ``data`` read from ``path`` (an absolute path:
    the file's folder is where its relative paths start)."""
    root = Site(path, "")
    check_keys(root, data, TOP_TABLES)
    head, net = _read_head(root, data)
    robot = read_table(*_part(root, data, "robot"), ROBOT, derived={"dt_s": head.step_length_s})
    navigator, sumo, safety = _read_agent_settings(root, data, head, robot)
    start, goal, sampling = _read_agent(*_part(root, data, "agent"))
    task = read_table(*_part(root, data, "task"), TASK)
    return Scenario(
        path=path,
        name=head.name,
        net=net,
        resolution_m=head.resolution_m,
        seed=head.seed,
        time_limit_s=head.time_limit_s,
        step_length_s=head.step_length_s,
        output_dir=(path.parent / head.output).resolve(),
        traffic=_read_traffic(*_part(root, data, "traffic"), head.seed),
        task=task.formula,
        relaxation=_read_relaxation(*_part(root, data, "relaxation"), head.seed, net),
        navigator=navigator,
        sumo=sumo,
        safety=safety,
        start_xy_m=start,
        goal_xy_m=goal,
        sampling=sampling,
        area=read_table(*_part(root, data, "area"), AREA),
        propositions=task.propositions,
        raw=data,
    )


def _part(site: Site, data: Mapping[str, Any], name: str) -> tuple[Site, Mapping[str, Any]]:
    return site.child(name), subtable(site, data, name)


def _read_head(root: Site, data: Mapping[str, Any]) -> tuple[ScenarioTable, NetFiles]:
    site, table = _part(root, data, "scenario")
    name = table.get("name", root.path.stem)
    defaults = {"name": root.path.stem, "output": f"out/{name}"}
    head = read_table(site, table, SCENARIO, defaults=defaults)
    try:
        net = resolve_net((root.path.parent / head.net).resolve())
    except RcrError as error:
        raise site.error("net", f" = {head.net!r}: {error}") from None
    return head, net


def _read_agent_settings(root: Site, data, head: ScenarioTable, robot: DwaConfig):
    """The navigator's configuration with its parts, SUMO's and the safety check's."""
    radius = {"robot_radius_m": robot.robot_radius_m}
    crossing = read_table(*_part(root, data, "crossing"), CROSSING)
    parts = {
        "dwa": robot,
        "cost_map": read_table(*_part(root, data, "cost_map"), COST_MAP, derived=radius),
        "regions": read_table(*_part(root, data, "regions"), REGIONS),
        "sensor": read_table(*_part(root, data, "sensor"), SENSOR),
        "crossing": crossing,
    }
    navigator = read_table(*_part(root, data, "navigator"), NAVIGATOR, derived=parts)
    sumo_derived = {
        "step_length_s": head.step_length_s,
        "seed": head.seed,
        "agent_radius_m": robot.robot_radius_m,
    }
    sumo = read_table(*_part(root, data, "sumo"), SUMO, derived=sumo_derived)
    safety = read_table(*_part(root, data, "safety"), SAFETY, derived=radius)
    _check_vehicle_ranges(root.path, robot, crossing, sumo)
    return navigator, sumo, safety


def _check_vehicle_ranges(
    path: Path, robot: DwaConfig, crossing: CrossingConfig, sumo: SumoConfig
) -> None:
    """Whoever asks for the vehicles near the agent asks within SUMO's range (beyond it,
    SUMO reports none: the world refuses to answer, mid-episode)."""
    reach_m = sumo.subscription_range_m
    if reach_m < VEHICLES_LOGGED_RANGE_M:
        raise ScenarioError(
            f"{path}: sumo.subscription_range_m = {reach_m!r}: must be at least "
            f"{VEHICLES_LOGGED_RANGE_M:g}, the range the episode logs vehicles within"
        )
    asks = [("robot.obstacle_range_m", robot.obstacle_range_m)]
    if crossing.enabled:
        asks.append(("crossing.vehicle_range_m", crossing.vehicle_range_m))
    for key, range_m in asks:
        if range_m > reach_m:
            raise ScenarioError(
                f"{path}: {key} = {range_m!r}: must be at most sumo.subscription_range_m "
                f"({reach_m:g}), the range SUMO reports vehicles within"
            )


def _read_traffic(site: Site, table: Mapping[str, Any], seed: int) -> TrafficSpec:
    kind = read_value(site, "kind", table.get("kind", "random"), STRING)
    if kind not in TRAFFIC_KINDS:
        raise site.bad_value("kind", kind, f"one of {', '.join(TRAFFIC_KINDS)}")
    if kind == "random":
        random = read_table(site, table, TRAFFIC, defaults={"seed": seed}, also=("kind",))
        return TrafficSpec(random=random)
    key = {"routes": "route_files", "sumocfg": "sumocfg", "none": None}[kind]
    check_keys(site, table, ("kind", key) if key else ("kind",))
    if key is None:
        return TrafficSpec()
    if key not in table:
        raise site.error(key, f" is missing (kind = {kind!r} needs it)")
    if kind == "sumocfg":
        sumocfg = _existing_file(site, key, read_value(site, key, table[key], STRING))
        return TrafficSpec(files=TrafficFiles(sumocfg=sumocfg))
    names = read_value(site, key, table[key], STRINGS)
    if not names:
        raise site.bad_value(key, [], "a list of one or more route files")
    routes = tuple(_existing_file(site, key, name) for name in names)
    return TrafficSpec(files=TrafficFiles(route_paths=routes))


def _existing_file(site: Site, key: str, name: str) -> Path:
    path = (site.path.parent / name).resolve()
    if not name or not path.is_file():
        raise site.bad_value(key, name, f"an existing file ({path} is none)")
    return path


def _read_agent(site: Site, table: Mapping[str, Any]):
    agent = read_table(site, table, AGENT, also=("sample",))
    start, goal = agent.start_xy_m, agent.goal_xy_m
    if "sample" not in table:
        if start is None or goal is None:
            raise ScenarioError(
                f"{site.path}: agent needs start_xy_m and goal_xy_m, or an agent.sample table"
            )
        return start, goal, None
    sampling = read_table(*_part(site, table, "sample"), SAMPLE)
    if start is not None or goal is not None:
        raise ScenarioError(
            f"{site.path}: agent: give start_xy_m and goal_xy_m, or agent.sample, not both"
        )
    return None, None, sampling


AXES = Form(
    f"one of {', '.join(MANHATTAN_AXES)} or an angle in degrees",
    lambda v: v in MANHATTAN_AXES or NUMBER.accepts(v) and math.isfinite(v),
)


def _read_relaxation(
    site: Site, table: Mapping[str, Any], seed: int, net: NetFiles
) -> RelaxationConfig:
    given = {"commonsense": _commonsense(site, table.get("commonsense", "paper"))}
    if "manhattan_axes" in table:
        if "manhattan_angle_deg" in table:
            raise site.error("manhattan_axes", ": give it or manhattan_angle_deg, not both")
        given["manhattan_angle_deg"] = _manhattan_angle_deg(site, table["manhattan_axes"], net)
    weight = None if "grass_over_crosswalk_m" in table else RELAXATION.default("weight")
    defaults = {"seed": seed, "weight": weight}
    return read_table(
        site, table, RELAXATION, defaults=defaults, given=given, also=("manhattan_axes",)
    )


def _commonsense(site: Site, value: Any):
    spec = read_value(site, "commonsense", value, RELAXATION.form("commonsense"))
    if spec == "paper":
        return PaperScores()
    path = (site.path.parent / spec).resolve()
    if not path.is_file():
        allowed = f"'paper' or a Numberbatch file ({path} does not exist)"
        raise site.bad_value("commonsense", spec, allowed)
    try:
        return NumberbatchScores.from_file(path, ["crosswalk", "grass", "road"])
    except RcrError as error:
        raise site.error("commonsense", f": {error}") from None


def _manhattan_angle_deg(site: Site, value: Any, net: NetFiles) -> float:
    """``manhattan_axes``: "map" (the map's x/y, the paper's), "streets" (the net's street
    grid, :func:`rcr_sumo.maps.street_grid.street_grid`) or an angle in degrees."""
    value = read_value(site, "manhattan_axes", value, AXES)
    if value == "streets":
        try:
            return street_grid(net.net_path).angle_deg
        except RcrError as error:
            raise site.error("manhattan_axes", f": {error}") from None
    return 0.0 if value == "map" else float(value)
