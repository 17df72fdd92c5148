"""The HOA text of every corpus formula is read back by an independent parser and the
rebuilt automaton accepts the same lassos as the formula."""

from __future__ import annotations

import random

import pytest

from rcr_sumo.ltl import to_buchi
from tests.ltl.automata import plain_accepts
from tests.ltl.corpus import corpus, random_lassos, short_id
from tests.ltl.hoa import parse_hoa
from tests.ltl.oracle import holds_on_lasso


@pytest.mark.parametrize("formula", corpus(), ids=short_id)
def test_hoa_round_trip(formula):
    automaton = to_buchi(formula)
    header, rebuilt = parse_hoa(automaton.to_hoa())
    assert int(header["States"]) == len(automaton.states)
    assert header["name"] == f'"{formula}"'
    assert rebuilt.accepting == set(automaton.accepting)
    rng = random.Random(len(str(formula)))
    names = sorted(formula.propositions)
    chosen = rng.sample(names, min(6, len(names))) + ["unrelated"]
    for prefix, cycle in random_lassos(rng, chosen, 20):
        assert plain_accepts(rebuilt, prefix, cycle) == holds_on_lasso(formula, prefix, cycle)


def test_hoa_header_of_the_readme_example():
    text = to_buchi("F goal & G !road").to_hoa()
    assert text.splitlines()[:9] == [
        "HOA: v1",
        'name: "F goal & G !road"',
        "States: 2",
        "Start: 0",
        'AP: 2 "goal" "road"',
        "acc-name: Buchi",
        "Acceptance: 1 Inf(0)",
        "properties: trans-labels explicit-labels state-acc",
        "--BODY--",
    ]
    assert "[0&!1] 1" in text and "State: 1 {0}" in text and text.endswith("--END--\n")
