"""Differential check against ``spin -f`` on the corpus (random X-free formulas plus the
navigation patterns): same language on random lassos, and state counts recorded.

Spin is required (CI installs it); these tests fail loudly when it is missing.
"""

from __future__ import annotations

import random
import statistics
import zlib
from functools import cache

import pytest

from rcr_sumo.ltl import Formula, to_buchi, to_spin
from tests.ltl.automata import PlainBuchi, plain_accepts
from tests.ltl.corpus import corpus, random_lassos, short_id, spin_comparable
from tests.ltl.neverclaim import parse_never_claim, spin_automaton, spin_state_count
from tests.ltl.oracle import holds_on_lasso

SPIN_CORPUS = [f for f in corpus() if spin_comparable(f)]
LASSOS = 30


@cache
def spin_for(formula: Formula) -> PlainBuchi:
    return spin_automaton(to_spin(formula))


def test_corpus_is_big_enough():
    assert len(SPIN_CORPUS) >= 200


@pytest.mark.parametrize("formula", SPIN_CORPUS, ids=short_id)
def test_spin_and_rcr_sumo_accept_the_same_lassos(formula):
    ours, theirs = to_buchi(formula), spin_for(formula)
    names = sorted(formula.propositions)
    rng = random.Random(zlib.crc32(str(formula).encode()))
    chosen = rng.sample(names, min(6, len(names))) + ["unrelated"]
    for prefix, cycle in random_lassos(rng, chosen, LASSOS):
        truth = holds_on_lasso(formula, prefix, cycle)
        assert plain_accepts(theirs, prefix, cycle) == truth, ("spin", prefix, cycle)
        assert ours.accepts_lasso(prefix, cycle) == truth, ("rcr-sumo", prefix, cycle)


def test_state_counts_are_about_spins(record_property):
    ratios = []
    for formula in SPIN_CORPUS:
        ours, theirs = len(to_buchi(formula).states), spin_state_count(spin_for(formula))
        ratios.append(ours / theirs)
    median = statistics.median(ratios)
    record_property("median_state_ratio", median)
    record_property("mean_state_ratio", statistics.mean(ratios))
    assert median <= 1.0


def test_never_claim_reader_understands_spins_idioms():
    claim = """never  {    /* (a V b) */
accept_init:
T0_init:
	do
	:: ((b)) -> goto T0_init
	:: atomic { ((a) && (b)) -> assert(!((a) && (b))) }
	od;
accept_all:
	skip
}
"""
    automaton = parse_never_claim(claim)
    assert automaton.initial == "accept_init"
    assert plain_accepts(automaton, [], [frozenset({"b"})])
    assert plain_accepts(automaton, [frozenset({"a", "b"})], [frozenset()])
    assert not plain_accepts(automaton, [frozenset({"b"})], [frozenset({"a"})])
