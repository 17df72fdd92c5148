"""rcr-sumo: reactive constraint relaxation for a pedestrian robot in SUMO traffic.

The package is laid out by pipeline stage; a stage imports only stages below it:

    errors                        (the exception family, below everything)
    sumo_tools                    (floor 0: finding SUMO's programs)
    maps, ltl                     (floor 1: geometry and labels, logic)
    regions, sim, recording       (floor 2: transition system, worlds, logs)
    planning, analysis            (floor 3: task plan, paths, DWA; reading logs)
    relaxation, navigation        (floor 4: choosing what to relax; the navigator's parts)
    navigator                     (floor 5)
    scenario                      (floor 6)
    evaluation                    (floor 7)
    cli, commands                 (floor 8)
    api                           (floor 9: the Python API, below)

tests/test_project.py holds the same table and checks every import against it.

From Python (see :mod:`rcr_sumo.api`)::

    import rcr_sumo
    result = rcr_sumo.run("scenarios/grid-cross.toml", method="zero")
    result.trajectory, result.decisions          # pandas tables from the episode's log
    logs = rcr_sumo.load_logs("out/grid-cross")  # the analysis tables of many logs

The API's names are imported on first use: ``import rcr_sumo`` (and so the CLI's start-up)
loads none of pandas, SUMO or scipy.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

# name -> module it comes from, imported when the name is first asked for
_LAZY = {
    "run": "rcr_sumo.api",
    "make_scenario": "rcr_sumo.api",
    "with_settings": "rcr_sumo.api",
    "EpisodeResult": "rcr_sumo.api",
    "load_logs": "rcr_sumo.analysis.load",
    "LogSet": "rcr_sumo.analysis.load",
    "load_scenario": "rcr_sumo.scenario",
    "Scenario": "rcr_sumo.scenario",
}
__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module 'rcr_sumo' has no attribute {name!r}")
    return getattr(importlib.import_module(_LAZY[name]), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
