"""The Büchi automata of an episode's relaxed tasks, translated once per shape.

A relaxation policy tries many relaxed tasks (each candidate with the regions relaxed so
far), and each differs from the others only in region names: ``F goal & G(!road &
!crosswalk)`` with ``crosswalk_12`` relaxed and with ``crosswalk_31`` relaxed are the same
formula but for one name. Translating each to an automaton took 1.4-1.6 s of a downtown
episode's 18 s (a few hundred trials, 4-8 ms each).

The translation compares names only by their sorted order (guards and cubes are sorted),
so renaming a relaxed task's names in a way that keeps that order (among themselves and
among the task's own propositions) renames its automaton, edge for edge, cube for cube. A
task of the same *shape* (the same classes with as many regions each, the names in the
same sorted places) is therefore translated once and renamed for the others.
``tests/relaxation/test_automata.py`` checks the result against direct translation: equal
for the shipped tasks' shapes; for a task with two states reached on equal guards (which
the translator numbers in the order Python's string hashing lists them, so that direct
translation itself differs from one process to the next) it is one of those numberings,
with the same language. A task whose relaxed names occur in the original task itself (a
task that names a region) is translated directly: its rewrite depends on the names.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from rcr_sumo.ltl import Formula, to_buchi
from rcr_sumo.ltl.automaton import BuchiAutomaton, Edge
from rcr_sumo.ltl.guards import Cube, Guard
from rcr_sumo.relaxation.rewrite import relax_regions

SHAPES_KEPT = 256  # distinct shapes an episode meets are a few dozen


class RelaxedTaskAutomata:
    """``automaton(relaxed)``: the automaton of ``relax_regions(task, relaxed)``, with its
    formula, as :func:`~rcr_sumo.ltl.to_buchi` would give it."""

    def __init__(self, task: Formula):
        self.task = task
        self._task_names = frozenset(task.propositions)
        # shape -> (the relaxed names it was translated with, in slot order; its automaton)
        self._by_shape: dict[tuple, tuple[tuple[str, ...], BuchiAutomaton]] = {}

    def automaton(self, relaxed: Mapping[str, Sequence[str]]) -> BuchiAutomaton:
        groups = {label: tuple(names) for label, names in relaxed.items() if names}
        names = tuple(name for group in groups.values() for name in group)
        if len(set(names)) < len(names) or not self._task_names.isdisjoint(names):
            return to_buchi(relax_regions(self.task, groups))
        shape = self._shape(groups, names)
        kept = self._by_shape.get(shape)
        if kept is None:
            if len(self._by_shape) >= SHAPES_KEPT:
                self._by_shape.clear()
            kept = self._by_shape[shape] = (names, to_buchi(relax_regions(self.task, groups)))
        kept_names, automaton = kept
        if kept_names == names:
            return automaton
        return renamed(automaton, dict(zip(kept_names, names, strict=True)))

    def _shape(self, groups: dict[str, tuple[str, ...]], names: tuple[str, ...]) -> tuple:
        """The classes with their counts, and every name's sorted place: each relaxed name
        stands as its slot (its position in ``names``), the task's own as themselves."""
        slot = {name: i for i, name in enumerate(names)}
        order = tuple(slot.get(name, name) for name in sorted(self._task_names | slot.keys()))
        return tuple((label, len(group)) for label, group in groups.items()), order


def renamed(automaton: BuchiAutomaton, names: Mapping[str, str]) -> BuchiAutomaton:
    """``automaton`` with the propositions renamed by ``names`` (others kept)."""

    def rename_set(items: frozenset[str]) -> frozenset[str]:
        return frozenset(names.get(item, item) for item in items)

    def rename_guard(guard: Guard) -> Guard:
        return Guard(tuple(Cube(rename_set(c.pos), rename_set(c.neg)) for c in guard.cubes))

    edges = tuple(Edge(e.source, rename_guard(e.guard), e.target) for e in automaton.edges)
    formula = None if automaton.formula is None else renamed_formula(automaton.formula, names)
    return BuchiAutomaton(
        automaton.initial,
        automaton.states,
        automaton.accepting,
        edges,
        rename_set(automaton.propositions),
        formula,
    )


def renamed_formula(formula: Formula, names: Mapping[str, str]) -> Formula:
    """``formula`` with its propositions renamed by ``names`` (shared sub-trees once)."""
    done: dict[Formula, Formula] = {}

    def walk(node: Formula) -> Formula:
        out = done.get(node)
        if out is None:
            if node.op == "ap":
                out = Formula("ap", (), names.get(node.name, node.name))
            else:
                out = Formula(node.op, tuple(walk(arg) for arg in node.args))
            done[node] = out
        return out

    return walk(formula)
