"""rcr-sumo: reactive constraint relaxation for a pedestrian robot in SUMO traffic.

The package is laid out by pipeline stage; a stage imports only stages below it:

    maps, ltl, recording          (floor 1: geometry and labels, logic, log format)
    regions, sim, analysis        (floor 2: transition system, worlds, reading logs)
    planning, relaxation          (floor 3: task plan, paths, DWA; choosing what to relax)
    navigator, scenario           (floor 4)
    evaluation                    (floor 5)
    cli, commands                 (floor 6)
"""

__version__ = "0.1.0"
