"""Edge guards: boolean formulas over propositions, kept as a DNF of cubes.

A cube is a conjunction of literals, stored as (positive set, negative set); it holds for a
letter (the set of true propositions) iff ``pos <= letter`` and ``neg`` is disjoint from it.
A guard is a disjunction of cubes. Guards never enumerate the 2^AP letters, so a guard
forbidding 500 regions is one cube with 500 negative literals.
"""

from __future__ import annotations

from collections.abc import Iterable
from collections.abc import Set as AbstractSet
from dataclasses import dataclass
from typing import NamedTuple

from rcr_sumo.ltl.syntax import FALSE, TRUE, Formula, conj, disj, neg, prop

EMPTY: frozenset[str] = frozenset()


class Cube(NamedTuple):
    """A conjunction: every name in ``pos`` true and every name in ``neg`` false."""

    pos: frozenset[str]
    neg: frozenset[str]

    def implies(self, other: Cube) -> bool:
        """Every letter satisfying self satisfies other (self is satisfiable)."""
        return other.pos <= self.pos and other.neg <= self.neg

    def holds(self, letter: AbstractSet[str]) -> bool:
        return self.pos.issubset(letter) and self.neg.isdisjoint(letter)


TOP = Cube(EMPTY, EMPTY)


def cube_and(first: Cube, second: Cube) -> Cube | None:
    """The conjunction of two cubes, or None when it is unsatisfiable."""
    if first is TOP or (not first.pos and not first.neg):
        return second
    if not second.pos and not second.neg:
        return first
    pos = first.pos | second.pos
    negs = first.neg | second.neg
    if not pos.isdisjoint(negs):
        return None
    return _new_cube(Cube, (pos, negs))  # Cube(pos, negs) without the Python-level __new__


_new_cube = tuple.__new__


def literal_cube(name: str, positive: bool) -> Cube:
    return Cube(frozenset((name,)), EMPTY) if positive else Cube(EMPTY, frozenset((name,)))


def _cube_sort_key(cube: Cube) -> tuple:
    return (len(cube.pos) + len(cube.neg), sorted(cube.pos), sorted(cube.neg))


def simplify_cubes(cubes: Iterable[Cube]) -> tuple[Cube, ...]:
    """A smaller equivalent DNF: drop subsumed cubes, resolve ``x & c | !x & c'``.

    Self-subsuming resolution: if cube c contains x, cube d contains !x, and d without !x
    is implied by c without x, then c can drop x (``a | !a & b`` is ``a | b``). Repeated
    until nothing changes; the result is sorted so equal DNFs compare equal.
    """
    current = set(cubes)
    if len(current) == 1:
        (only,) = current
        if only.pos.isdisjoint(only.neg):
            return (only,)  # nothing to subsume or resolve (the common case)
    changed = True
    while changed:
        changed = False
        current = _drop_subsumed(current)
        for first in list(current):
            for second in current:
                reduced = _resolve(first, second)
                if reduced is not None:
                    current.discard(first)
                    current.add(reduced)
                    changed = True
                    break
            if changed:
                break
    return tuple(sorted(current, key=_cube_sort_key))


def _drop_subsumed(cubes: set[Cube]) -> set[Cube]:
    if any(not c.pos and not c.neg for c in cubes):
        return {TOP}
    ordered = sorted(cubes, key=lambda c: len(c.pos) + len(c.neg))
    kept: list[Cube] = []
    for cube in ordered:  # a cube is redundant when it implies a (shorter) kept one
        if not any(cube.implies(other) for other in kept):
            kept.append(cube)
    return set(kept)


def _resolve(first: Cube, second: Cube) -> Cube | None:
    """``first`` with one literal removed by resolution against ``second``, or None."""
    for name in first.pos & second.neg:
        if (second.pos <= first.pos) and (second.neg - {name}) <= first.neg:
            return Cube(first.pos - {name}, first.neg)
    for name in first.neg & second.pos:
        if (second.neg <= first.neg) and (second.pos - {name}) <= first.pos:
            return Cube(first.pos, first.neg - {name})
    return None


@dataclass(frozen=True, slots=True)
class Guard:
    """A boolean formula over propositions as a simplified DNF of cubes.

    ``holds(letter)`` is the hot path of the product search: a loop over a few cubes with
    two C-level set operations each.
    """

    cubes: tuple[Cube, ...]

    @staticmethod
    def of(cubes: Iterable[Cube]) -> Guard:
        """The guard for the disjunction of ``cubes``, simplified."""
        return Guard(simplify_cubes(cubes))

    @property
    def is_true(self) -> bool:
        """The guard is the constant true."""
        return len(self.cubes) == 1 and not self.cubes[0].pos and not self.cubes[0].neg

    @property
    def is_false(self) -> bool:
        return not self.cubes

    @property
    def propositions(self) -> frozenset[str]:
        names: set[str] = set()
        for cube in self.cubes:
            names |= cube.pos | cube.neg
        return frozenset(names)

    def holds(self, true_props: AbstractSet[str]) -> bool:
        """Does the letter (propositions in ``true_props`` true, all others false) satisfy it?"""
        if not isinstance(true_props, (set, frozenset)):
            true_props = frozenset(true_props)
        for pos, negs in self.cubes:
            if pos.issubset(true_props) and negs.isdisjoint(true_props):
                return True
        return False

    def __or__(self, other: Guard) -> Guard:
        return Guard.of(self.cubes + other.cubes)

    def to_formula(self) -> Formula:
        """The guard as an LTL (propositional) formula."""
        if self.is_false:
            return FALSE
        if self.is_true:
            return TRUE
        return disj(*(_cube_formula(cube) for cube in self.cubes))

    def __str__(self) -> str:
        return str(self.to_formula())

    def to_hoa(self, index: dict[str, int]) -> str:
        """HOA label expression, propositions numbered by ``index``."""
        if self.is_false:
            return "f"
        if self.is_true:
            return "t"
        return " | ".join(_cube_hoa(cube, index) for cube in self.cubes)


def _cube_literals(cube: Cube) -> list[tuple[str, bool]]:
    return sorted([(name, True) for name in cube.pos] + [(name, False) for name in cube.neg])


def _cube_formula(cube: Cube) -> Formula:
    literals = [prop(name) if positive else neg(prop(name))
                for name, positive in _cube_literals(cube)]
    return conj(*literals)


def _cube_hoa(cube: Cube, index: dict[str, int]) -> str:
    return "&".join(f"{'' if positive else '!'}{index[name]}"
                    for name, positive in _cube_literals(cube))


TRUE_GUARD = Guard((TOP,))
FALSE_GUARD = Guard(())
