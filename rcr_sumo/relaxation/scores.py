"""Relaxation scores (paper Eqs. 3-5) and the choice of the region to relax.

- distance score ``S_d = 1 - d_constraint / (2 l)`` (Eq. 3), ``d_constraint`` the Manhattan
  distance from the region's centre to the goal (along the map's axes, or along the street
  grid's, see ``RelaxationConfig.manhattan_angle_deg``), ``l`` the map size;
- commonsense score ``S_c`` (Eq. 4, see :mod:`rcr_sumo.relaxation.commonsense`);
- combined ``S_s = w * S_d + S_c`` (Eq. 5).

The paper's ``w = 3.887`` "makes grass win over a crosswalk when no crosswalk is within
30 m". Comparing a crosswalk and a lawn, grass wins when the crosswalk is more than
``D = (S_c(crosswalk) - S_c(grass)) * 2 l / w`` metres farther from the goal; with the
paper's scores, ``D = 30 m`` holds for ``l = 389 m`` only. :func:`weight_for_crossover`
turns the meaning into a weight on any map: ``w = (S_c(crosswalk) - S_c(grass)) * 2 l / D``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from enum import Enum

import numpy as np

from rcr_sumo.errors import InputError
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.relaxation.commonsense import CommonsenseSource

PAPER_WEIGHT = 3.887
PAPER_CROSSOVER_M = 30.0


class Scoring(Enum):
    """Which terms of Eq. 5 rank the candidates (the paper's method and its ablations)."""

    COMBINED = "combined"
    DISTANCE_ONLY = "distance-only"
    COMMONSENSE_ONLY = "commonsense-only"


@dataclass(frozen=True)
class Candidate:
    """A constrained region that could be relaxed."""

    region: str  # its proposition, e.g. "crosswalk_12"
    label: str  # its class, e.g. "crosswalk"
    centre_xy_m: tuple[float, float]


@dataclass(frozen=True)
class ScoredCandidate:
    candidate: Candidate
    d_constraint_m: float
    distance_score: float  # S_d
    commonsense_score: float  # S_c
    combined_score: float  # S_s = w S_d + S_c
    rank_score: float  # the score the scoring mode ranks by

    def as_record(self) -> dict:
        """A plain dict for logs."""
        return {
            "region": self.candidate.region,
            "label": self.candidate.label,
            "centre_xy_m": list(self.candidate.centre_xy_m),
            "d_constraint_m": self.d_constraint_m,
            "s_d": self.distance_score,
            "s_c": self.commonsense_score,
            "s_s": self.combined_score,
            "rank_score": self.rank_score,
        }


def manhattan_m(
    a_xy_m: tuple[float, float], b_xy_m: tuple[float, float], axes_angle_rad: float = 0.0
) -> float:
    """The Manhattan distance along axes turned by ``axes_angle_rad`` from the map's x/y
    (see :attr:`rcr_sumo.relaxation.config.RelaxationConfig.manhattan_angle_deg`)."""
    dx, dy = a_xy_m[0] - b_xy_m[0], a_xy_m[1] - b_xy_m[1]
    if axes_angle_rad == 0.0:  # the paper's axes, exactly as before the option existed
        return abs(dx) + abs(dy)
    c, s = math.cos(axes_angle_rad), math.sin(axes_angle_rad)
    return abs(c * dx + s * dy) + abs(c * dy - s * dx)


def unseen_share_of_line(
    semantic_map: SemanticMap, a_xy_m: tuple[float, float], b_xy_m: tuple[float, float]
) -> float:
    """The share of the straight line from ``a`` to ``b`` over cells labelled unknown, by
    samples a cell apart (0 for a line shorter than a cell)."""
    length_m = math.hypot(b_xy_m[0] - a_xy_m[0], b_xy_m[1] - a_xy_m[1])
    samples = int(length_m / semantic_map.resolution_m)
    if samples < 1:
        return 0.0
    t = (np.arange(samples) + 0.5) / samples
    x_m = a_xy_m[0] + t * (b_xy_m[0] - a_xy_m[0])
    y_m = a_xy_m[1] + t * (b_xy_m[1] - a_xy_m[1])
    return float(np.mean(semantic_map.label_at(x_m, y_m) == Label.UNKNOWN))


def distance_score(d_constraint_m: float, map_size_m: float) -> float:
    """Eq. 3, ``1 - d / (2 l)``: 1 at the goal, 0 two map sizes away."""
    if map_size_m <= 0:
        raise InputError(f"map size must be positive, got {map_size_m}")
    return 1.0 - d_constraint_m / (2.0 * map_size_m)


def weight_for_crossover(
    crossover_m: float,
    map_size_m: float,
    crosswalk_score: float,
    grass_score: float,
) -> float:
    """The ``w`` of Eq. 5 at which grass beats a crosswalk ``crossover_m`` farther away."""
    if crossover_m <= 0:
        raise InputError(f"the grass-over-crosswalk distance must be positive, got {crossover_m}")
    if crosswalk_score <= grass_score:
        raise InputError(
            "the crossover weight needs crosswalks to score above grass on commonsense "
            f"(got crosswalk {crosswalk_score:.3f}, grass {grass_score:.3f})"
        )
    return (crosswalk_score - grass_score) * 2.0 * map_size_m / crossover_m


def score_candidates(
    candidates: Iterable[Candidate],
    goal_xy_m: tuple[float, float],
    map_size_m: float,
    commonsense: CommonsenseSource,
    weight: float,
    scoring: Scoring = Scoring.COMBINED,
    axes_angle_rad: float = 0.0,
) -> list[ScoredCandidate]:
    """Every candidate with its scores, best first (ties broken by region name)."""
    scored = []
    for candidate in candidates:
        d_m = manhattan_m(candidate.centre_xy_m, goal_xy_m, axes_angle_rad)
        s_d = distance_score(d_m, map_size_m)
        s_c = commonsense.score(candidate.label)
        s_s = weight * s_d + s_c
        rank = {Scoring.COMBINED: s_s, Scoring.DISTANCE_ONLY: s_d, Scoring.COMMONSENSE_ONLY: s_c}[
            scoring
        ]
        scored.append(ScoredCandidate(candidate, d_m, s_d, s_c, s_s, rank))
    scored.sort(key=lambda s: (-s.rank_score, s.candidate.region))
    return scored


def score_arrays(
    centres_xy_m: np.ndarray,
    commonsense_scores: np.ndarray,
    goal_xy_m: tuple[float, float],
    map_size_m: float,
    weight: float,
    scoring: Scoring = Scoring.COMBINED,
    axes_angle_rad: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Eqs. 3-5 for many candidates at once: (d_constraint, S_d, S_s, rank score) arrays.

    The same float operations as :func:`score_candidates`, so the same values bit for bit.
    """
    if map_size_m <= 0:
        raise InputError(f"map size must be positive, got {map_size_m}")
    dx = centres_xy_m[:, 0] - goal_xy_m[0]
    dy = centres_xy_m[:, 1] - goal_xy_m[1]
    if axes_angle_rad == 0.0:
        d_m = np.abs(dx) + np.abs(dy)
    else:
        c, s = math.cos(axes_angle_rad), math.sin(axes_angle_rad)
        d_m = np.abs(c * dx + s * dy) + np.abs(c * dy - s * dx)
    s_d = 1.0 - d_m / (2.0 * map_size_m)
    s_s = weight * s_d + commonsense_scores
    rank = {
        Scoring.COMBINED: s_s,
        Scoring.DISTANCE_ONLY: s_d,
        Scoring.COMMONSENSE_ONLY: commonsense_scores,
    }[scoring]
    return d_m, s_d, s_s, rank
