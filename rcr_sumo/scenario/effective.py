"""A scenario's effective configuration: every value an episode uses, as TOML tables.

What ``rcr-sumo run FILE --print-config`` prints and each episode log keeps in its
metadata. Defaults are filled in, derived choices resolved (``manhattan_axes = "streets"``
is its angle), paths absolute: saved to any folder, the text loads back to the same
configuration (sumolib's ``--save-configuration`` is the convention followed).
"""

from __future__ import annotations

from typing import Any

from rcr_sumo import __version__
from rcr_sumo.errors import RcrError
from rcr_sumo.maps.nets import NetFiles, resolve_net
from rcr_sumo.scenario.forms import table_values
from rcr_sumo.scenario.model import Scenario, TrafficSpec
from rcr_sumo.scenario.tables import (
    AGENT,
    COST_MAP,
    CROSSING,
    NAVIGATOR,
    REGIONS,
    RELAXATION,
    ROBOT,
    SAFETY,
    SAMPLE,
    SCENARIO,
    SCENARIO_FORMAT,
    SENSOR,
    SUMO,
    TASK,
    TRAFFIC,
    AgentTable,
    ScenarioTable,
    TaskTable,
)
from rcr_sumo.scenario.toml_text import dumps


def effective_config(scenario: Scenario) -> dict[str, Any]:
    """Every table of the scenario with every key's value (a TOML document as a dict)."""
    navigator = scenario.navigator
    agent = table_values(AGENT, AgentTable(scenario.start_xy_m, scenario.goal_xy_m))
    if scenario.sampling is not None:
        agent["sample"] = table_values(SAMPLE, scenario.sampling)
    return {
        "scenario": table_values(SCENARIO, _head(scenario)),
        "traffic": _traffic(scenario.traffic),
        "agent": agent,
        "sensor": table_values(SENSOR, navigator.sensor),
        "robot": table_values(ROBOT, navigator.dwa),
        "task": table_values(TASK, TaskTable(scenario.task, scenario.propositions)),
        "relaxation": table_values(RELAXATION, scenario.relaxation),
        "navigator": table_values(NAVIGATOR, navigator),
        "cost_map": table_values(COST_MAP, navigator.cost_map),
        "regions": table_values(REGIONS, navigator.regions),
        "crossing": table_values(CROSSING, navigator.crossing),
        "sumo": table_values(SUMO, scenario.sumo),
        "safety": table_values(SAFETY, scenario.safety),
    }


def config_toml(scenario: Scenario) -> str:
    """:func:`effective_config` as TOML text a user can save, edit and run."""
    comment = (
        f"The effective configuration of {scenario.path} (rcr-sumo {__version__}):\n"
        "every key with the value an episode uses. Save it, edit it, run it with\n"
        "rcr-sumo run FILE; scenarios/README.md says what each key does."
    )
    return dumps(effective_config(scenario), comment)


def _head(scenario: Scenario) -> ScenarioTable:
    return ScenarioTable(
        name=scenario.name,
        net=_net_spec(scenario.net),
        format=SCENARIO_FORMAT,
        resolution_m=scenario.resolution_m,
        seed=scenario.seed,
        time_limit_s=scenario.time_limit_s,
        step_length_s=scenario.step_length_s,
        output=str(scenario.output_dir),
    )


def _net_spec(net: NetFiles) -> str:
    """The net's folder if it names these very files (as it does for nets/NAME), else the
    net file itself."""
    try:
        if resolve_net(net.folder) == net:
            return str(net.folder)
    except RcrError:
        pass  # a lone .net.xml whose folder is no net folder
    return str(net.net_path)


def _traffic(traffic: TrafficSpec) -> dict[str, Any]:
    if traffic.random is not None:
        return {"kind": "random", **table_values(TRAFFIC, traffic.random)}
    files = traffic.files
    if files is None:
        return {"kind": "none"}
    if files.sumocfg is not None:
        return {"kind": "sumocfg", "sumocfg": str(files.sumocfg)}
    return {"kind": "routes", "route_files": [str(path) for path in files.route_paths]}
