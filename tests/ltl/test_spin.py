"""Differential check against ``spin -f`` on the corpus (random X-free formulas plus the
navigation patterns): same language on random lassos, and state counts recorded.

Without spin on PATH these tests are skipped, so the README's test command passes on any
machine; with ``RCR_SUMO_REQUIRE_SPIN=1`` (``.ci/run`` sets it, and installs spin) a missing
spin fails them instead, so CI never silently loses the differential check.
"""

from __future__ import annotations

import os
import random
import statistics
import zlib
from functools import cache

import pytest

from rcr_sumo.ltl import Formula, to_buchi, to_spin
from tests.ltl.automata import PlainBuchi, plain_accepts
from tests.ltl.corpus import corpus, random_lassos, short_id, spin_comparable
from tests.ltl.neverclaim import (
    find_spin,
    parse_never_claim,
    spin_automaton,
    spin_state_count,
)
from tests.ltl.oracle import holds_on_lasso

SPIN_CORPUS = [f for f in corpus() if spin_comparable(f)]
LASSOS = 30
REQUIRE_SPIN_VARIABLE = "RCR_SUMO_REQUIRE_SPIN"


def spin_is_required() -> bool:
    """Whether the environment asks for spin: ``1`` yes, ``0`` or unset no, anything else is
    a mistake (a CI typo such as ``true`` must not quietly turn the check into skips)."""
    value = os.environ.get(REQUIRE_SPIN_VARIABLE, "")
    if value not in ("", "0", "1"):
        pytest.fail(f"{REQUIRE_SPIN_VARIABLE} must be 1 or 0, not {value!r}", pytrace=False)
    return value == "1"


def need_spin() -> None:
    """Skip the calling test when spin is missing, or fail it if the environment requires spin.

    Called inside the test (not in a fixture) so that a required, missing spin is reported as
    a failed test rather than as a setup error."""
    required = spin_is_required()  # checked even with spin present: a typo shows in CI too
    if find_spin() is not None:
        return
    missing = "spin is not on PATH (Debian: apt-get install spin)"
    if required:
        pytest.fail(f"{missing}, and {REQUIRE_SPIN_VARIABLE}=1 requires it", pytrace=False)
    pytest.skip(f"{missing}; set {REQUIRE_SPIN_VARIABLE}=1 to make this a failure")


@cache
def spin_for(formula: Formula) -> PlainBuchi:
    return spin_automaton(to_spin(formula))


def test_corpus_is_big_enough():
    assert len(SPIN_CORPUS) >= 200


@pytest.mark.parametrize("formula", SPIN_CORPUS, ids=short_id)
def test_spin_and_rcr_sumo_accept_the_same_lassos(formula):
    need_spin()
    ours, theirs = to_buchi(formula), spin_for(formula)
    names = sorted(formula.propositions)
    rng = random.Random(zlib.crc32(str(formula).encode()))
    chosen = rng.sample(names, min(6, len(names))) + ["unrelated"]
    for prefix, cycle in random_lassos(rng, chosen, LASSOS):
        truth = holds_on_lasso(formula, prefix, cycle)
        assert plain_accepts(theirs, prefix, cycle) == truth, ("spin", prefix, cycle)
        assert ours.accepts_lasso(prefix, cycle) == truth, ("rcr-sumo", prefix, cycle)


def test_state_counts_are_about_spins(record_property):
    need_spin()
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
