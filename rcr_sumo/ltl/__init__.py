"""LTL for rcr-sumo: parse formulas, translate them to state-based Büchi automata.

    from rcr_sumo.ltl import parse, to_buchi
    ba = to_buchi(parse("F goal & G !road"))
    [e.target for e in ba.edges_from(ba.initial) if e.guard.holds({"goal"})]
"""

from rcr_sumo.ltl.automaton import BuchiAutomaton, Edge
from rcr_sumo.ltl.buchi import to_buchi, translate
from rcr_sumo.ltl.budget import DEFAULT_BUDGET, TranslationBudget
from rcr_sumo.ltl.guards import Cube, Guard
from rcr_sumo.ltl.normal import to_nnf
from rcr_sumo.ltl.syntax import (
    FALSE,
    MAX_NESTING,
    TRUE,
    Formula,
    always,
    conj,
    disj,
    eventually,
    iff,
    implies,
    neg,
    next_,
    parse,
    prop,
    release,
    to_spin,
    until,
    weak_until,
)

__all__ = [
    "DEFAULT_BUDGET",
    "FALSE",
    "MAX_NESTING",
    "TRUE",
    "BuchiAutomaton",
    "Cube",
    "Edge",
    "Formula",
    "Guard",
    "TranslationBudget",
    "always",
    "conj",
    "disj",
    "eventually",
    "iff",
    "implies",
    "neg",
    "next_",
    "parse",
    "prop",
    "release",
    "to_buchi",
    "to_nnf",
    "to_spin",
    "translate",
    "until",
    "weak_until",
]
