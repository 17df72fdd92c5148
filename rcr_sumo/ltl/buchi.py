"""LTL -> state-based Büchi automaton, in the manner of Gastin & Oddoux (LTL2BA).

Pipeline (each step keeps the language; one module per step):

1. negation normal form (:mod:`rcr_sumo.ltl.normal`);
2. very weak alternating automaton (:mod:`rcr_sumo.ltl.vwaa`);
3. generalized Büchi automaton with transition acceptance (:mod:`rcr_sumo.ltl.gba`);
4. degeneralisation with a counter into a state-based Büchi automaton, and
5. its simplification, repeated until nothing changes (:mod:`rcr_sumo.ltl.state_based`);

then a deterministic breadth-first numbering of the states (here). Every translation runs
under a :class:`~rcr_sumo.ltl.budget.TranslationBudget` and is cached.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace
from functools import lru_cache

from rcr_sumo.ltl.automaton import BuchiAutomaton, Edge
from rcr_sumo.ltl.budget import DEFAULT_BUDGET, Meter, TranslationBudget
from rcr_sumo.ltl.gba import build_gba, simplify_gba
from rcr_sumo.ltl.guards import Guard
from rcr_sumo.ltl.normal import to_nnf
from rcr_sumo.ltl.state_based import degeneralize, simplify_ba
from rcr_sumo.ltl.syntax import Formula, parse


def _guard_key(guard: Guard) -> tuple:
    """A cheap total order on guards, for a deterministic state numbering."""
    return tuple((len(c.pos) + len(c.neg), sorted(c.pos), sorted(c.neg)) for c in guard.cubes)


def _number_states(initial, accepting: set, guards: dict) -> tuple:
    """Breadth-first numbering from the initial state (0), edges in a stable order."""
    successors: dict = {}
    for (source, target), guard in guards.items():
        successors.setdefault(source, []).append((target, guard))
    keys: dict[Guard, tuple] = {}

    def key_of(target_guard: tuple) -> tuple:
        guard = target_guard[1]
        key = keys.get(guard)
        if key is None:
            key = keys[guard] = _guard_key(guard)
        return key

    number = {initial: 0}
    queue = [initial]
    position = 0
    while position < len(queue):
        node = queue[position]
        position += 1
        for target, _ in sorted(successors.get(node, []), key=key_of):
            if target not in number:
                number[target] = len(number)
                queue.append(target)
    edges = sorted(
        (Edge(number[s], g, number[t]) for (s, t), g in guards.items()),
        key=lambda e: (e.source, e.target),
    )
    return tuple(range(len(number))), frozenset(number[s] for s in accepting), tuple(edges)


def translate(formula: Formula | str,
              budget: TranslationBudget = DEFAULT_BUDGET) -> BuchiAutomaton:
    """The Büchi automaton of ``formula`` computed afresh, bypassing the cache (benchmarks).

    Raises LtlError as soon as the translation exceeds ``budget``.
    """
    formula = parse(formula)
    automaton = _translate_normal_form.__wrapped__(to_nnf(formula), budget)
    return replace(automaton, formula=formula,
                   propositions=automaton.propositions | formula.propositions)


@contextmanager
def _cyclic_gc_paused() -> Iterator[None]:
    """Pause Python's cycle collector, restoring it afterwards (also on an error).

    A big translation allocates hundreds of thousands of tuples and sets, none of them in a
    reference cycle, and the collector would rescan them over and over: two thirds of the
    time of ``F p1 & ... & F p10``. Memory is still freed by reference counting.
    """
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


@lru_cache(maxsize=512)
def _translate_normal_form(normal: Formula, budget: TranslationBudget) -> BuchiAutomaton:
    meter = Meter(budget)
    with _cyclic_gc_paused():
        gba = simplify_gba(build_gba(normal, meter), meter)
        initial, _states, accepting, guards = simplify_ba(degeneralize(gba, meter), meter)
        states, accepting_numbers, edges = _number_states(initial, accepting, guards)
    names: set[str] = set(normal.propositions)
    for edge in edges:
        names |= edge.guard.propositions
    return BuchiAutomaton(0, states, accepting_numbers, edges, frozenset(names), normal)


@lru_cache(maxsize=512)
def _translate_formula(formula: Formula, budget: TranslationBudget) -> BuchiAutomaton:
    automaton = _translate_normal_form(to_nnf(formula), budget)
    return replace(automaton, formula=formula,
                   propositions=automaton.propositions | formula.propositions)


def to_buchi(formula: Formula | str,
             budget: TranslationBudget = DEFAULT_BUDGET) -> BuchiAutomaton:
    """The state-based Büchi automaton of an LTL formula (a Formula or its text).

    Cached on the formula, its normal form and the budget. ``ba.propositions`` are the
    formula's propositions (even those simplification made irrelevant, e.g. in ``a | !a``).
    Raises LtlError, naming the budget, when the automaton would exceed ``budget``
    (see TranslationBudget: ``F p1 & ... & F pn`` needs 2^n states, so some formulas must).
    """
    return _translate_formula(parse(formula), budget)
