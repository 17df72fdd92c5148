"""How an episode relaxes: the method and its parameters, validated when built.

Methods (paper section 5):

- ``reactive``: the paper's method: when the trigger fires, relax the best-scoring region;
- ``zero``: never relax;
- ``full``: every constraint dropped from the start;
- ``random``: when the trigger fires, relax a uniformly random candidate (seeded);
- ``distance-only`` / ``commonsense-only``: the paper's ablations, ranking by S_d or S_c;
- ``"package.module:Class"``: a policy class of the user's (:mod:`rcr_sumo.relaxation.plugins`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from rcr_sumo.errors import (
    require,
    require_finite,
    require_integer,
    require_non_negative,
    require_one_of,
)
from rcr_sumo.maps.semantic_map import Label
from rcr_sumo.relaxation.commonsense import CommonsenseSource, PaperScores
from rcr_sumo.relaxation.methods import METHOD_CLASSES
from rcr_sumo.relaxation.plugins import is_plugin_name, load_policy_class, method_class
from rcr_sumo.relaxation.scores import PAPER_WEIGHT, Scoring, weight_for_crossover

METHODS = tuple(METHOD_CLASSES)  # what each one does: rcr_sumo.relaxation.methods
DEFAULT_THRESHOLD_M = 10.0


TRIGGERS = ("paper", "budget")


@dataclass(frozen=True)
class RelaxationConfig:
    """The relaxation method of an episode.

    ``weight`` is Eq. 5's ``w``. Give ``grass_over_crosswalk_m`` instead to set ``w`` from
    its meaning on the episode's map ("relax grass rather than a crosswalk that is more
    than this many metres farther from the goal"); see :meth:`weight_for_map`.
    """

    # one of METHODS (rcr_sumo/relaxation/methods.py), or "package.module:Class" (plugins.py)
    method: str = "reactive"
    threshold_m: float = DEFAULT_THRESHOLD_M  # Eq. 2's trigger threshold
    weight: float | None = PAPER_WEIGHT  # Eq. 5's w
    # instead of weight: w such that grass beats a crosswalk that is this much farther
    grass_over_crosswalk_m: float | None = None
    # Eq. 4's scores: the paper's, or from ConceptNet Numberbatch word vectors (a file)
    commonsense: CommonsenseSource = field(default_factory=PaperScores)
    seed: int = 0  # for the random method
    max_relaxations: int = 50  # a bound, so a policy that relaxes uselessly still ends
    # The Manhattan distances (the trigger's d_min, Eq. 3's d_constraint) are measured
    # along axes turned this far from the map's x/y. 0 is the paper's reading (CARLA's towns
    # are built along x and y); on a town whose street grid is turned, the direction of its
    # streets keeps the paper's meaning, "distance walking along the blocks": measured along
    # the map's axes instead, a walk straight down a street turned by 20 degrees counts
    # 1.28 times its length, so the trigger lets a sidewalk detour grow that much longer.
    manhattan_angle_deg: float = 0.0
    # Eq. 2's reading: "paper" compares the plan left with the Manhattan distance left;
    # "budget" also fires when the walk since the last relaxation (or the start) plus the
    # plan left exceeds what Eq. 2 allowed then (a walk away and back is a detour too)
    trigger: str = "paper"
    # While the goal is out of sight, what makes a plan look long may be the unseen ground
    # alone ([cost_map] unseen_cost > 1): Eq. 2 fires, but would not with d_min priced like
    # d_robot (the unseen share of the straight line to the goal at unseen_cost). Then only
    # these classes are relaxed, and a road waits for a detour the agent can see. No effect
    # at unseen_cost = 1 (the paper's reading); every class: Eq. 2 alone decides.
    relax_out_of_sight: tuple[str, ...] = ("crosswalk", "grass")
    # A plan left longer than this many times d_min that none of the best-ranked candidates
    # shortens, alone or together, is a detour the ranking cannot open: the first region off
    # limits on the plan that ignores the constraints is relaxed, if that plan, its road
    # metres at [cost_map] relaxed_road_cost, is shorter. inf: never (the detour stands).
    # On village's known map at a1a031a, six of the first 60 pairs planned sidewalk
    # detours of 860-1430 m (1.9-4.7 times d_min) and walked them to the time limit.
    long_detour_ratio: float = 1.5

    def __post_init__(self) -> None:
        if is_plugin_name(self.method):
            load_policy_class(self.method)  # a user's class that fails, fails here, in one line
        else:
            require_one_of(self, "method", METHODS + ("'package.module:Class'",))
        require_one_of(self, "trigger", TRIGGERS)
        require(self, "threshold_m", self.threshold_m >= 0, "a number >= 0")  # inf: never
        for name in ("weight", "grass_over_crosswalk_m"):
            if getattr(self, name) is not None:
                require_non_negative(self, name)
        require(
            self,
            "grass_over_crosswalk_m",
            self.grass_over_crosswalk_m is None or self.grass_over_crosswalk_m > 0,
            "a positive number",
        )
        given = self.weight is not None, self.grass_over_crosswalk_m is not None
        require(self, "grass_over_crosswalk_m", not all(given), "left out when weight is given")
        require(self, "weight", any(given), "given, or grass_over_crosswalk_m instead")
        require_integer(self, "seed")
        require_integer(self, "max_relaxations", minimum=1)
        require_finite(self, "manhattan_angle_deg")
        require(self, "long_detour_ratio", self.long_detour_ratio >= 1, "a number >= 1")
        classes = {label.key for label in Label}
        require(
            self,
            "relax_out_of_sight",
            all(name in classes for name in self.relax_out_of_sight),
            f"class names of the map ({', '.join(sorted(classes))})",
        )
        if self.uses_scores:
            for label in ("crosswalk", "grass", "road"):
                self.commonsense.score(label)  # a label with no score fails here, not mid-run

    @property
    def manhattan_angle_rad(self) -> float:
        return math.radians(self.manhattan_angle_deg)

    @property
    def uses_scores(self) -> bool:
        return method_class(self.method).scoring is not None

    @property
    def scoring(self) -> Scoring:
        return method_class(self.method).scoring or Scoring.COMBINED

    def weight_for_map(self, map_size_m: float) -> float:
        """Eq. 5's ``w`` on a map of size ``l = map_size_m``."""
        if self.weight is not None:
            return self.weight
        return weight_for_crossover(
            self.grass_over_crosswalk_m,
            map_size_m,
            self.commonsense.score("crosswalk"),
            self.commonsense.score("grass"),
        )
