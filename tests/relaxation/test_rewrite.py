"""Relaxation rewrites against the textbook LTL semantics on random formulas and lassos."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from rcr_sumo.ltl import neg, parse, to_buchi
from rcr_sumo.relaxation.rewrite import (
    drop_constraints,
    fold_constants,
    negative_occurrences,
    relax_region,
)
from tests.ltl.oracle import holds_on_lasso
from tests.ltl.strategies import formulas, lassos

NAMES = ("road", "road_1", "goal", "b")
SETTINGS = settings(max_examples=400, deadline=None, derandomize=True)


def _positive_occurrences(formula) -> frozenset[str]:
    """Propositions occurring positively: the negative ones of the negated formula."""
    return negative_occurrences(neg(formula))


def _map_word(word, change):
    prefix, cycle = word
    return [change(letter) for letter in prefix], [change(letter) for letter in cycle]


@SETTINGS
@given(formulas(NAMES, depth=4), lassos(NAMES))
def test_relaxing_only_weakens_the_task(task, word):
    relaxed = relax_region(task, "road_1", "road")
    if holds_on_lasso(task, *word):
        assert holds_on_lasso(relaxed, *word)


def _not_the_region(letter: frozenset[str]) -> frozenset[str]:
    """The letter as the relaxed task sees it: road_1 is no longer a road, nor forbidden."""
    if "road_1" in letter:
        return letter - {"road", "road_1"}
    return letter


@SETTINGS
@given(formulas(NAMES, depth=4), lassos(NAMES))
def test_relaxing_a_constraint_frees_exactly_that_region(task, word):
    if {"road", "road_1"} & _positive_occurrences(task):
        return  # the exact statement is for constraints; positive uses stay as they were
    relaxed = relax_region(task, "road_1", "road")
    assert holds_on_lasso(relaxed, *word) == holds_on_lasso(task, *_map_word(word, _not_the_region))


@SETTINGS
@given(formulas(NAMES, depth=4), lassos(NAMES))
def test_dropping_a_class_constraint_is_ignoring_the_class(task, word):
    if "road" in _positive_occurrences(task):
        return
    full = drop_constraints(task, ["road"])
    no_roads = _map_word(word, lambda letter: letter - {"road"})
    assert holds_on_lasso(full, *word) == holds_on_lasso(task, *no_roads)


@SETTINGS
@given(formulas(NAMES, depth=5), lassos(NAMES))
def test_constant_folding_keeps_the_meaning(formula, word):
    assert holds_on_lasso(fold_constants(formula), *word) == holds_on_lasso(formula, *word)


def test_the_rest_of_the_task_is_untouched():
    task = parse("F(a & F goal) & G(!road & !crosswalk & !grass)")
    relaxed = relax_region(task, "crosswalk_3", "crosswalk")
    assert str(relaxed) == "F (a & F goal) & G (!road & !(crosswalk & !crosswalk_3) & !grass)"
    twice = relax_region(relaxed, "grass_9", "grass")
    assert str(twice) == (
        "F (a & F goal) & G (!road & !(crosswalk & !crosswalk_3) & !(grass & !grass_9))"
    )
    # A positive use of the class is not a constraint and stays as it was.
    visit = parse("F(road & F goal) & G !road_12")
    assert str(relax_region(visit, "road_12", "road")) == "F (road & F goal)"


def test_full_relaxation_of_the_sidewalk_task_is_reach_the_goal():
    task = parse("F goal & G(!road & !crosswalk & !grass)")
    full = drop_constraints(task, ["road", "crosswalk", "grass"])
    assert full == parse("F goal")
    assert len(to_buchi(full).states) == 2


@settings(max_examples=100, deadline=None, derandomize=True)
@given(st.sampled_from(["road", "crosswalk", "grass"]), st.integers(0, 999))
def test_relaxed_automaton_accepts_walking_through_the_region(label, number):
    task = parse("F goal & G(!road & !crosswalk & !grass)")
    region = f"{label}_{number}"
    buchi = to_buchi(relax_region(task, region, label))
    through = [frozenset({"sidewalk"}), frozenset({label, region})]
    at_goal = [frozenset({"sidewalk", "goal"})]
    assert buchi.accepts_lasso(through, at_goal)
    other = [frozenset({"sidewalk"}), frozenset({label, f"{label}_{number + 1}"})]
    assert not buchi.accepts_lasso(other, at_goal)
