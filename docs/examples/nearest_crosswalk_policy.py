"""A relaxation policy of one's own: relax only crosswalks, the one on the shortest way.

Use it from a scenario file (this folder on PYTHONPATH, or the module installed)::

    [relaxation]
    method = "nearest_crosswalk_policy:NearestCrosswalk"

    PYTHONPATH=docs/examples rcr-sumo run scenarios/grid-cross.toml

The protocol (rcr_sumo/relaxation/plugins.py): built as ``NearestCrosswalk(config)`` once per
episode; ``choose(context, candidates)`` is called when the trigger fires and returns one of
the candidates, or None to relax nothing. Grass and road are never relaxed here: when no
crosswalk is on the frontier the agent keeps its detour (or has no plan).
"""

from __future__ import annotations

import math


class NearestCrosswalk:
    """The crosswalk on the frontier whose centre makes the shortest straight detour from
    the agent to the goal (agent -> centre -> goal); ties go to the region's name."""

    def __init__(self, config):
        self.config = config  # the episode's RelaxationConfig (unused: nothing random here)

    def choose(self, context, candidates):
        crosswalks = [c for c in candidates if c.label == "crosswalk"]
        if not crosswalks or context.goal_xy_m is None:
            return None

        def detour_m(candidate):
            x_m, y_m = candidate.centre_xy_m
            to_it = math.dist(context.agent_xy_m, (x_m, y_m))
            return to_it + math.dist((x_m, y_m), context.goal_xy_m), candidate.region

        return min(crosswalks, key=detour_m)
