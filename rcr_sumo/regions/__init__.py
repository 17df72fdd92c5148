"""Floor 2: regions grown from the semantic map, and the transition system over them."""

from rcr_sumo.regions.growing import (
    Adjacency,
    Region,
    RegionConfig,
    RegionGrower,
    RegionMap,
    grow_regions,
    split_instances,
)
from rcr_sumo.regions.transition_system import (
    GOAL_PROP,
    TransitionSystem,
    build_transition_system,
)

__all__ = [
    "GOAL_PROP",
    "Adjacency",
    "Region",
    "RegionConfig",
    "RegionGrower",
    "RegionMap",
    "TransitionSystem",
    "build_transition_system",
    "grow_regions",
    "split_instances",
]
