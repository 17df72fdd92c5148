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
from rcr_sumo.scenario import tables
from rcr_sumo.scenario.forms import table_values
from rcr_sumo.scenario.model import Scenario, TrafficSpec
from rcr_sumo.scenario.toml_text import dumps


def effective_config(scenario: Scenario) -> dict[str, Any]:
    """Every table of the scenario with every key's value (a TOML document as a dict)."""
    configs = table_configs(scenario)
    document: dict[str, Any] = {}
    for spec in tables.TABLES:
        parent, _, name = spec.name.rpartition(".")
        into = document[parent] if parent else document
        config = configs[spec.name]
        into[name] = {} if config is None else table_values(spec, config)
    document["traffic"] = {**_traffic_kind(scenario.traffic), **document["traffic"]}
    if scenario.sampling is None:
        del document["agent"]["sample"]
    return document


def table_configs(scenario: Scenario) -> dict[str, Any]:
    """The configuration each table of :data:`~rcr_sumo.scenario.tables.TABLES` built in
    ``scenario``, by the table's name (None: no such table, no traffic of that kind)."""
    navigator = scenario.navigator
    return {
        "scenario": _head(scenario),
        "traffic": scenario.traffic.random,
        "agent": tables.AgentTable(scenario.start_xy_m, scenario.goal_xy_m),
        "agent.sample": scenario.sampling,
        "area": scenario.area,
        "sensor": navigator.sensor,
        "robot": navigator.dwa,
        "task": tables.TaskTable(scenario.task, scenario.propositions),
        "relaxation": scenario.relaxation,
        "navigator": navigator,
        "cost_map": navigator.cost_map,
        "regions": navigator.regions,
        "crossing": navigator.crossing,
        "sumo": scenario.sumo,
        "safety": scenario.safety,
    }


def config_toml(scenario: Scenario) -> str:
    """:func:`effective_config` as TOML text a user can save, edit and run."""
    comment = (
        f"The effective configuration of {scenario.path} (rcr-sumo {__version__}):\n"
        "every key with the value an episode uses. Save it, edit it, run it with\n"
        "rcr-sumo run FILE; scenarios/README.md says what each key does."
    )
    return dumps(effective_config(scenario), comment)


def _head(scenario: Scenario) -> tables.ScenarioTable:
    return tables.ScenarioTable(
        name=scenario.name,
        net=_net_spec(scenario.net),
        format=tables.SCENARIO_FORMAT,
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


def _traffic_kind(traffic: TrafficSpec) -> dict[str, Any]:
    """The traffic table's keys that are no field of the random traffic's configuration."""
    files = traffic.files
    if traffic.random is not None:
        return {"kind": "random"}
    if files is None:
        return {"kind": "none"}
    if files.sumocfg is not None:
        return {"kind": "sumocfg", "sumocfg": str(files.sumocfg)}
    return {"kind": "routes", "route_files": [str(path) for path in files.route_paths]}
