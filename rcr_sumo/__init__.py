"""rcr-sumo: reactive constraint relaxation for a pedestrian robot in SUMO traffic.

The package is laid out by pipeline stage; a stage imports only stages below it:

    errors                        (the exception family, below everything)
    sumo_tools                    (floor 0: finding SUMO's programs)
    maps, ltl                     (floor 1: geometry and labels, logic)
    regions, sim, recording       (floor 2: transition system, worlds, logs)
    planning, analysis            (floor 3: task plan, paths, DWA; reading logs)
    relaxation, navigation        (floor 4: choosing what to relax; the navigator's parts)
    navigator, scenario           (floor 5)
    evaluation                    (floor 6)
    cli, commands                 (floor 7)

tests/test_project.py holds the same table and checks every import against it.
"""

__version__ = "0.1.0"
