"""The automaton accepts a lasso word exactly when the formula holds on it.

The judge is ``tests/ltl/oracle.py`` (textbook semantics on lassos), which shares no code
with the translator. Also: the API contract the planner relies on, guard evaluation, the
navigation patterns and relaxation rewrites, and the size of big avoid-set constraints.
"""

from __future__ import annotations

import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rcr_sumo.ltl import (
    FALSE,
    BuchiAutomaton,
    Edge,
    Formula,
    Guard,
    parse,
    to_buchi,
    to_nnf,
)
from tests.ltl.automata import from_rcr, plain_accepts
from tests.ltl.corpus import avoid_all, navigation_patterns, random_lassos, short_id
from tests.ltl.oracle import holds_on_lasso
from tests.ltl.strategies import formulas_over_some_props, lassos

LASSOS_PER_FORMULA = 8


@pytest.mark.slow
@settings(max_examples=600, deadline=None, derandomize=True)
@given(formulas_over_some_props(depth=5), st.lists(lassos(), min_size=LASSOS_PER_FORMULA,
                                                   max_size=LASSOS_PER_FORMULA))
def test_automaton_agrees_with_the_semantics(formula, words):
    automaton = to_buchi(formula)
    for prefix, cycle in words:
        expected = holds_on_lasso(formula, prefix, cycle)
        assert automaton.accepts_lasso(prefix, cycle) == expected, (str(formula), prefix, cycle)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, derandomize=True)
@given(formulas_over_some_props(depth=4), st.lists(lassos(), min_size=6, max_size=6))
def test_independent_acceptance_check_agrees(formula, words):
    """The library's lasso search is itself checked by the naive one in the tests."""
    automaton = to_buchi(formula)
    plain = from_rcr(automaton)
    for prefix, cycle in words:
        assert plain_accepts(plain, prefix, cycle) == automaton.accepts_lasso(prefix, cycle)


@pytest.mark.slow
@settings(max_examples=200, deadline=None, derandomize=True)
@given(formulas_over_some_props(depth=5), st.lists(lassos(), min_size=4, max_size=4))
def test_normal_form_keeps_the_semantics(formula, words):
    normal = to_nnf(formula)
    assert {op for op in _operators(normal)} <= {"true", "false", "ap", "!", "&", "|", "X",
                                                 "U", "R"}
    for prefix, cycle in words:
        assert holds_on_lasso(normal, prefix, cycle) == holds_on_lasso(formula, prefix, cycle)


def _operators(formula: Formula):
    yield formula.op
    for arg in formula.args:
        yield from _operators(arg)


@pytest.mark.slow
@settings(max_examples=200, deadline=None, derandomize=True)
@given(formulas_over_some_props(depth=4))
def test_automaton_is_well_formed(formula):
    automaton = to_buchi(formula)
    assert isinstance(automaton, BuchiAutomaton)
    assert automaton.initial == 0
    assert automaton.states == tuple(range(len(automaton.states)))
    assert automaton.accepting <= set(automaton.states)
    assert formula.propositions <= automaton.propositions
    seen_pairs = set()
    for edge in automaton.edges:
        assert isinstance(edge, Edge) and isinstance(edge.guard, Guard)
        assert edge.source in automaton.states and edge.target in automaton.states
        assert not edge.guard.is_false
        assert (edge.source, edge.target) not in seen_pairs  # parallel edges merged
        seen_pairs.add((edge.source, edge.target))
        assert edge.guard.propositions <= automaton.propositions
    for state in automaton.states:
        assert automaton.edges_from(state) == tuple(e for e in automaton.edges
                                                    if e.source == state)


# ---------------------------------------------------------------------------------------
# Navigation patterns


def _words_for(formula: Formula, seed: int, count: int) -> list:
    """Random lassos over the formula's propositions (at most 8 of them, plus a stranger)."""
    names = sorted(formula.propositions)
    rng = random.Random(seed)
    chosen = rng.sample(names, min(8, len(names))) + ["unrelated"]
    return random_lassos(rng, chosen, count)


@pytest.mark.parametrize("formula", navigation_patterns(), ids=short_id)
def test_navigation_patterns_agree_with_the_semantics(formula):
    automaton = to_buchi(formula)
    for prefix, cycle in _words_for(formula, 7, 200):
        assert automaton.accepts_lasso(prefix, cycle) == holds_on_lasso(formula, prefix, cycle)


@pytest.mark.parametrize("count", [1, 2, 10, 100, 500])
def test_big_avoid_sets_stay_small(count):
    automaton = to_buchi(f"F goal & G({avoid_all(count)})")
    assert len(automaton.states) == 2
    assert len(automaton.edges) == 3
    for edge in automaton.edges:
        assert len(edge.guard.cubes) == 1  # one cube, never 2^500 letters
    assert automaton.accepts_lasso([{"c7"}] if count < 7 else [set()], [{"goal"}])
    if count >= 7:
        assert not automaton.accepts_lasso([{"goal"}], [{"c7"}])


def test_reach_while_avoiding():
    automaton = to_buchi("F goal & G !c")
    assert automaton.accepts_lasso([set(), set()], [{"goal"}])
    assert not automaton.accepts_lasso([{"c"}], [{"goal"}])
    assert not automaton.accepts_lasso([], [set()])
    assert automaton.accepts_lasso([{"goal"}], [set()])


def test_relaxing_one_region_lets_the_robot_enter_it():
    strict = parse(f"F goal & G({avoid_all(5)})")
    relaxed = strict.substitute({"c3": FALSE})
    through_c3 = ([{"c3"}], [{"goal"}])
    through_c2 = ([{"c2"}], [{"goal"}])
    assert not to_buchi(strict).accepts_lasso(*through_c3)
    assert to_buchi(relaxed).accepts_lasso(*through_c3)
    assert not to_buchi(relaxed).accepts_lasso(*through_c2)
    road = parse("F goal & G(!road | road_12)")
    assert to_buchi(road).accepts_lasso([{"road", "road_12"}], [{"goal"}])
    assert not to_buchi(road).accepts_lasso([{"road"}], [{"goal"}])


def test_sequencing_and_recurrence_sizes():
    assert len(to_buchi("F(a & F(b & F goal)) & G !c").states) == 4
    assert len(to_buchi("G F a & G F b").states) == 3
    assert len(to_buchi("!c U goal").states) == 2


def test_constant_formulas():
    nothing = to_buchi("false")
    assert nothing.states == (0,) and not nothing.accepting and not nothing.edges
    assert not nothing.accepts_lasso([], [set()])
    everything = to_buchi("true")
    assert everything.accepting == {0} and everything.edges[0].guard.is_true
    assert to_buchi("a | !a").propositions == {"a"}


# ---------------------------------------------------------------------------------------
# API details the planner relies on


def test_guard_holds_on_any_set_like():
    automaton = to_buchi("F goal & G !road")
    guard = next(e.guard for e in automaton.edges if e.source != e.target)
    assert guard.holds({"goal"}) and guard.holds(frozenset({"goal", "other"}))
    assert guard.holds({"goal": 1}.keys())
    assert not guard.holds({"goal", "road"}) and not guard.holds(set())
    assert not guard.is_true
    assert str(guard) == "goal & !road"
    assert parse(str(guard)) == guard.to_formula()


def test_guard_simplification():
    from rcr_sumo.ltl.guards import Cube

    def cube(pos="", neg=""):
        return Cube(frozenset(pos.split()), frozenset(neg.split()))

    assert Guard.of([cube("a"), cube("", "a")]).is_true
    assert Guard.of([cube("a"), cube("a b")]) == Guard.of([cube("a")])
    assert Guard.of([cube("a"), cube("b", "a")]) == Guard.of([cube("a"), cube("b")])
    assert Guard.of([]).is_false


def test_translation_is_cached_and_accepts_text():
    formula = parse("F goal & G !road")
    assert to_buchi(formula) is to_buchi(formula)
    assert to_buchi("F goal & G !road") == to_buchi(formula)
    assert to_buchi("G !road & F goal").states == to_buchi(formula).states


def test_empty_cycle_is_refused():
    with pytest.raises(ValueError):
        to_buchi("F a").accepts_lasso([{"a"}], [])


def test_dot_output():
    dot = to_buchi("F goal & G !road").to_dot()
    assert dot.startswith("digraph") and "doublecircle" in dot and "goal & !road" in dot


@settings(max_examples=100, deadline=None, derandomize=True)
@given(formulas_over_some_props(depth=3), lassos())
def test_successors_match_guards(formula, word):
    automaton = to_buchi(formula)
    letter = set(word[1][0])
    for state in automaton.states:
        expected = tuple(e.target for e in automaton.edges_from(state) if e.guard.holds(letter))
        assert automaton.successors(state, letter) == expected

