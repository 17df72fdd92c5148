"""Scenario files: TOML in, frozen and validated settings out, and back out as TOML.

A scenario names a net, its traffic, the agent's start and goal (fixed, or sampled on
sidewalks by seed), the LTL task, the relaxation method, the robot and its sensor, and
where results go; further tables set every other knob an episode has (the navigator, the
crossing guard, SUMO, ...). Every mistake is one error line naming the file, the key, the
value and what is allowed; paths resolve relative to the scenario file. See
scenarios/README.md for every key, and :mod:`rcr_sumo.scenario.tables` for the mapping of
tables to configuration dataclasses.
"""

from rcr_sumo.scenario.effective import config_toml, effective_config
from rcr_sumo.scenario.load import VEHICLES_LOGGED_RANGE_M, load_scenario, read_scenario
from rcr_sumo.scenario.model import Scenario, TrafficSpec, sample_start_goal
from rcr_sumo.scenario.tables import SIDEWALKS_ONLY, TABLES, EndpointSampling

__all__ = [
    "SIDEWALKS_ONLY",
    "TABLES",
    "VEHICLES_LOGGED_RANGE_M",
    "EndpointSampling",
    "Scenario",
    "TrafficSpec",
    "config_toml",
    "effective_config",
    "load_scenario",
    "read_scenario",
    "sample_start_goal",
]
