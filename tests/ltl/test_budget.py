"""Conjunctions of eventualities, and the budget that refuses automata too big to build.

``F p1 & ... & F pn`` needs 2^n states in any Büchi automaton: after a prefix visiting the
subset S of the p_i, two different subsets cannot share a state (the rest of one word would
complete the other and skip an eventuality). So the translator must give about 2^n states,
and past its budget it must say so instead of running for minutes.
"""

from __future__ import annotations

import random

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rcr_sumo.errors import LtlError
from rcr_sumo.ltl import (
    DEFAULT_BUDGET,
    FALSE,
    TranslationBudget,
    conj,
    parse,
    to_buchi,
    translate,
)
from tests.ltl.corpus import random_lassos
from tests.ltl.oracle import holds_on_lasso
from tests.ltl.strategies import formulas, lassos


def eventualities(count: int) -> str:
    """``F goal & F p1 & ... & F p(count-1)``: the waypoints of a visit-in-any-order task."""
    return " & ".join(["F goal"] + [f"F p{i}" for i in range(1, count)])


def subsets(names: list[str]) -> list[frozenset[str]]:
    return [frozenset(n for i, n in enumerate(names) if mask >> i & 1)
            for mask in range(2 ** len(names))]


@pytest.mark.parametrize("count", range(1, 7))
def test_eventualities_accept_exactly_the_right_lassos(count):
    formula = parse(eventualities(count))
    automaton = to_buchi(formula)
    names = sorted(formula.propositions)
    words = []
    for visited in subsets(names):
        # Visit `visited` one by one, then the others all at once, then nothing forever.
        rest = frozenset(names) - visited
        words.append(([frozenset({n}) for n in sorted(visited)] + [rest], [frozenset()]))
        # Only ever see `visited`: accepted iff that is everything.
        words.append(([], [visited, frozenset({"unrelated"})]))
    words += random_lassos(random.Random(count), [*names, "unrelated"], 200)
    for prefix, cycle in words:
        expected = holds_on_lasso(formula, prefix, cycle)
        assert automaton.accepts_lasso(prefix, cycle) == expected, (prefix, cycle)


@pytest.mark.parametrize("count", range(1, 7))
def test_eventualities_need_and_get_two_to_the_n_states(count):
    automaton = to_buchi(eventualities(count))
    assert 2 ** count <= len(automaton.states) <= 2 ** count + 1
    assert len(automaton.accepting) >= 1


@pytest.mark.parametrize("text", [
    "F a & F b & F c & F d & F e & F(a & b)",  # 64 product transitions, some dominated
    "F a & F b & F c & F d & F e & G(a -> F b) & G !x",
    "(F a & F b & F c & F d & F e) | (F(a & c) & G !b)",
])
def test_big_overlapping_conjunctions_agree_with_the_semantics(text):
    """Obligations sharing propositions: pruned, through the indexed subset search."""
    formula = parse(text)
    automaton = to_buchi(formula)
    names = sorted(formula.propositions)
    for prefix, cycle in random_lassos(random.Random(text), [*names, "unrelated"], 300):
        expected = holds_on_lasso(formula, prefix, cycle)
        assert automaton.accepts_lasso(prefix, cycle) == expected, (prefix, cycle)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(formulas(("a", "b"), depth=3), formulas(("c", "d"), depth=3),
       st.lists(lassos(), min_size=6, max_size=6))
def test_conjunction_of_independent_parts_agrees_with_the_semantics(left, right, words):
    """Parts over disjoint propositions take the translator's no-pruning shortcut."""
    formula = conj(left, right)
    automaton = to_buchi(formula)
    for prefix, cycle in words:
        assert automaton.accepts_lasso(prefix, cycle) == holds_on_lasso(formula, prefix, cycle)


def test_twenty_eventualities_are_refused_naming_the_budget():
    with pytest.raises(LtlError, match=r"budget of 200000 transitions \(max_transitions\)"):
        to_buchi(eventualities(20))


def test_the_total_counts_not_just_one_state():
    """Each state of ten eventualities has at most 2^10 transitions; together they have 3^10.
    (Fourteen used to run for minutes: no single state was over the limit.)"""
    with pytest.raises(LtlError, match=r"budget of 5000 transitions \(max_transitions\)"):
        translate(eventualities(10), TranslationBudget(max_transitions=5000))


def test_each_budget_is_named_when_exceeded():
    with pytest.raises(LtlError, match=r"budget of 4 states \(max_states\)"):
        translate(eventualities(3), TranslationBudget(max_states=4))
    # Not independent (both mention a): counted while the transitions are generated.
    with pytest.raises(LtlError, match=r"budget of 5 transitions \(max_transitions\)"):
        translate("G F a & G(a -> F b) & F(a & b)", TranslationBudget(max_transitions=5))
    with pytest.raises(LtlError, match=r"time budget of 0.001 s \(max_seconds\)"):
        translate(eventualities(8), TranslationBudget(max_seconds=0.001))


def test_a_bigger_budget_lets_a_bigger_automaton_through():
    budget = TranslationBudget(max_transitions=1_000)
    with pytest.raises(LtlError, match="max_transitions"):
        to_buchi(eventualities(7), budget)  # 3^7 = 2187 transitions
    assert len(to_buchi(eventualities(7), DEFAULT_BUDGET).states) == 2 ** 7
    assert len(to_buchi(eventualities(6), budget).states) == 2 ** 6  # 729 transitions


def test_cached_automaton_does_not_escape_a_smaller_budget():
    to_buchi(eventualities(5))
    with pytest.raises(LtlError, match="max_states"):
        to_buchi(eventualities(5), TranslationBudget(max_states=10))


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"max_states": 0}, "max_states must be a positive integer"),
        ({"max_transitions": -3}, "max_transitions must be a positive integer"),
        ({"max_states": 2.5}, "max_states must be a positive integer"),
        ({"max_states": True}, "max_states must be a positive integer"),
        ({"max_seconds": 0}, "max_seconds must be a positive number"),
        ({"max_seconds": float("nan")}, "max_seconds must be a positive number"),
        ({"max_seconds": float("inf")}, "max_seconds must be a positive number"),
    ],
)
def test_bad_budget_is_refused(fields, message):
    with pytest.raises(LtlError, match=message):
        TranslationBudget(**fields)


def test_the_project_task_and_its_relaxations_keep_their_automata():
    task = parse("F goal & G(!road & !crosswalk & !grass)")
    relaxed = task.substitute({"crosswalk": parse("crosswalk & !crosswalk_9375")})
    dropped = task.substitute({"crosswalk": FALSE})
    for formula in (task, relaxed, dropped):
        automaton = to_buchi(formula)
        assert len(automaton.states) == 2 and len(automaton.edges) == 3
    assert to_buchi(relaxed).accepts_lasso([{"crosswalk", "crosswalk_9375"}], [{"goal"}])
    assert not to_buchi(relaxed).accepts_lasso([{"crosswalk"}], [{"goal"}])
    assert not to_buchi(task).accepts_lasso([{"crosswalk", "crosswalk_9375"}], [{"goal"}])
