"""The relaxed tasks' automata, translated once per shape, against direct translation."""

import numpy as np
import pytest

from rcr_sumo.ltl import parse, to_buchi
from rcr_sumo.relaxation.automata import RelaxedTaskAutomata
from rcr_sumo.relaxation.rewrite import relax_regions

# Tasks whose direct translation is the same in every process (checked across
# PYTHONHASHSEED values): a class used positively too, an equivalence (normal form first).
TASKS = [
    "F goal & G(!road & !crosswalk & !grass)",
    "F goal & G(!road & !crosswalk)",
    "F crosswalk & F goal & G(!road & !grass)",
    "F goal & G((road <-> crosswalk) | !grass)",
]
# Its automaton has two states reached on equal guards, numbered in the order Python's
# string hashing puts them in: direct translation itself varies from process to process.
TIED_TASK = "G(crosswalk -> X !road) & F goal & G !grass"
LABELS = ("crosswalk", "grass", "road")


def random_relaxed(rng: np.random.Generator) -> dict[str, list[str]]:
    """Up to three regions of each class, numbered so that some names prefix others
    (crosswalk_1, crosswalk_12): the case where sorted order is easiest to get wrong."""
    relaxed = {}
    for label in LABELS:
        count = int(rng.integers(0, 4))
        numbers = rng.choice([1, 2, 9, 12, 19, 120, 203, 7777], size=count, replace=False)
        relaxed[label] = [f"{label}_{n}" for n in numbers]
    return relaxed


def shared_and_direct(text: str, seed: int, count: int):
    """(relaxed, the shared automaton, direct translation) for ``count`` random relaxations
    of one task, asked of one RelaxedTaskAutomata in turn."""
    task = parse(text)
    automata = RelaxedTaskAutomata(task)
    rng = np.random.default_rng(seed)
    for _ in range(count):
        relaxed = random_relaxed(rng)
        yield relaxed, automata.automaton(relaxed), to_buchi(relax_regions(task, relaxed))


@pytest.mark.parametrize("text", TASKS)
def test_every_relaxed_task_gets_the_automaton_direct_translation_gives(text):
    for relaxed, shared, direct in shared_and_direct(text, seed=5, count=150):
        assert shared == direct  # states, edges in order, cubes, propositions, formula
        assert shared.formula == relax_regions(parse(text), relaxed)


def test_trials_of_one_class_share_a_few_translations():
    """A trigger check's trials: the regions relaxed so far and one candidate each; the
    candidate's sorted place among the relaxed names is all that differs."""
    task = parse(TASKS[0])
    automata = RelaxedTaskAutomata(task)
    for number in range(1, 61):
        relaxed = {"crosswalk": ["crosswalk_40", f"crosswalk_{number}"], "road": ["road_7"]}
        automata.automaton(relaxed)
    assert len(automata._by_shape) == 2  # before crosswalk_40 in sorted order, or after


def random_letter(rng: np.random.Generator, relaxed: dict[str, list[str]]) -> set[str]:
    """A transition system's letter: one class, maybe one of its regions, maybe the goal."""
    label = str(rng.choice(LABELS + ("sidewalk",)))
    letter = {label}
    names = relaxed.get(label, [])
    if names and rng.random() < 0.5:
        letter.add(str(rng.choice(names)))
    if rng.random() < 0.2:
        letter.add("goal")
    return letter


def test_where_direct_translation_varies_the_shared_automaton_keeps_its_language():
    rng = np.random.default_rng(11)
    for relaxed, shared, direct in shared_and_direct(TIED_TASK, seed=11, count=60):
        assert shared.formula == direct.formula
        for _ in range(20):
            prefix = [random_letter(rng, relaxed) for _ in range(int(rng.integers(0, 4)))]
            cycle = [random_letter(rng, relaxed) for _ in range(int(rng.integers(1, 3)))]
            assert shared.accepts_lasso(prefix, cycle) == direct.accepts_lasso(prefix, cycle)


def test_a_task_that_names_the_relaxed_region_is_translated_as_it_is():
    task = parse("F goal & G(!crosswalk_12 & !road)")
    automata = RelaxedTaskAutomata(task)
    for relaxed in ({"crosswalk": ["crosswalk_12"]}, {"crosswalk": ["crosswalk_3"]}):
        assert automata.automaton(relaxed) == to_buchi(relax_regions(task, relaxed))


def test_renamed_automaton_runs_like_the_one_it_stands_for():
    """A trial's automaton reads the letters of the region it names, not the name it was
    first translated with."""
    task = parse("F goal & G(!road & !crosswalk)")
    automata = RelaxedTaskAutomata(task)
    automata.automaton({"crosswalk": ["crosswalk_5"]})
    ba = automata.automaton({"crosswalk": ["crosswalk_7"]})
    prefix = [{"crosswalk", "crosswalk_7"}, {"goal"}]
    assert ba.accepts_lasso(prefix, [set()])
    assert not ba.accepts_lasso([{"crosswalk", "crosswalk_5"}, {"goal"}], [set()])
