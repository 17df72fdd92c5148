"""Step 2 of the translation: the very weak alternating automaton (VWAA) of a formula.

Its states are sub-formulas in negation normal form; its transitions ``delta(f)`` are pairs
(cube, set of successor sub-formulas) in disjunctive normal form; ``U`` sub-formulas are the
co-Büchi ("must leave") states. A transition with a stronger guard and more obligations
than another one from the same state adds no word and is pruned.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from rcr_sumo.ltl.bitsets import BitNames, MinimalSets
from rcr_sumo.ltl.budget import Meter
from rcr_sumo.ltl.guards import TOP, Cube, cube_and, literal_cube
from rcr_sumo.ltl.syntax import Formula

# A VWAA transition: (guard cube, successor obligations).
VTransition = tuple[Cube, frozenset[Formula]]


def product(first: Iterable[VTransition], second: Iterable[VTransition],
             meter: Meter) -> list[VTransition]:
    """Conjunction of two transition sets: both guards hold, both obligations follow."""
    result = []
    second = list(second)
    for cube_a, targets_a in first:
        for cube_b, targets_b in second:
            cube = cube_and(cube_a, cube_b)
            if cube is not None:
                result.append((cube, targets_a | targets_b))
        meter.check_transitions(meter.transitions + len(result))
    return result


def vwaa_order(transition: VTransition) -> tuple[int, int]:
    """Fewest obligations, then fewest literals first: a dominating transition comes first."""
    cube, targets = transition
    return len(targets), len(cube.pos) + len(cube.neg)


def prune_vwaa(transitions: Iterable[VTransition], names: BitNames) -> tuple[VTransition, ...]:
    """Drop transitions implied by another: stronger guard and more obligations."""
    unique = sorted(set(transitions), key=vwaa_order)
    kept: list[VTransition] = []
    minimal = MinimalSets()
    for cube, targets in unique:
        # (c, t) implies (cube, targets) iff c's literals and t are among theirs.
        mask = names.cube_mask(cube) | names.set_mask(targets)
        if not minimal.has_subset_of(mask):
            minimal.add(mask)
            kept.append((cube, targets))
    return tuple(kept)


class Vwaa:
    """Transitions of the alternating automaton, computed on demand and memoised."""

    def __init__(self, meter: Meter) -> None:
        self._meter = meter
        self.names = BitNames()
        self._vocabulary: dict[Formula, int] = {}
        self._delta: dict[Formula, tuple[VTransition, ...]] = {}
        self._closure: dict[Formula, tuple[frozenset[Formula], ...]] = {}

    def delta(self, formula: Formula) -> tuple[VTransition, ...]:
        result = self._delta.get(formula)
        if result is None:
            result = prune_vwaa(self._delta_uncached(formula), self.names)
            self._delta[formula] = result
        return result

    def _delta_uncached(self, formula: Formula) -> list[VTransition]:
        op, args = formula.op, formula.args
        nothing: frozenset[Formula] = frozenset()
        if op == "true":
            return [(TOP, nothing)]
        if op == "false":
            return []
        if op == "ap":
            return [(literal_cube(formula.name, True), nothing)]
        if op == "!":
            return [(literal_cube(args[0].name, False), nothing)]
        if op == "&":
            return self._conjunction(args)
        if op == "|":
            return [t for arg in args for t in self.delta(arg)]
        if op == "X":
            return [(TOP, targets) for targets in self.closure(args[0])]
        stay = [(TOP, frozenset((formula,)))]
        if op == "U":  # b now, or a now and a U b next
            return [*self.delta(args[1]), *product(self.delta(args[0]), stay, self._meter)]
        if op == "R":  # b now, and (a now or a R b next)
            return product(self.delta(args[1]), [*self.delta(args[0]), *stay], self._meter)
        raise AssertionError(f"not in negation normal form: {op}")

    def _conjunction(self, args: Sequence[Formula]) -> list[VTransition]:
        # A conjunction of literals is one cube; building it directly keeps
        # G(!c1 & ... & !c500) linear instead of quadratic.
        literals = [a for a in args if a.is_literal]
        pos = frozenset(a.name for a in literals if a.op == "ap")
        negs = frozenset(a.args[0].name for a in literals if a.op == "!")
        if not pos.isdisjoint(negs):
            return []
        result: list[VTransition] = [(Cube(pos, negs), frozenset())]
        others = [arg for arg in args if not arg.is_literal]
        deltas = [self.delta(arg) for arg in others]
        literal_names = self.names.mask(("name", n) for n in pos | negs)
        if self.independent(others) and not literal_names & self.vocabulary_of(others):
            # The product then has exactly this size (F p1 & ... & F p20: 2^20): refuse early.
            self._meter.check_transitions(self._meter.transitions
                                          + math.prod(len(d) for d in deltas))
        for delta in deltas:
            result = product(result, delta, self._meter)
        return result

    def vocabulary(self, formula: Formula) -> int:
        """Bits of the propositions and successors in ``delta(formula)``."""
        result = self._vocabulary.get(formula)
        if result is None:
            result = 0
            for cube, targets in self.delta(formula):
                result |= self.names.mask(("name", n) for n in cube.pos | cube.neg)
                result |= self.names.set_mask(targets)
            self._vocabulary[formula] = result
        return result

    def vocabulary_of(self, formulas: Iterable[Formula]) -> int:
        result = 0
        for formula in formulas:
            result |= self.vocabulary(formula)
        return result

    def independent(self, formulas: Iterable[Formula]) -> bool:
        """No two of ``formulas`` share a proposition or a successor in their transitions."""
        seen = 0
        for formula in formulas:
            vocabulary = self.vocabulary(formula)
            if seen & vocabulary:
                return False
            seen |= vocabulary
        return True

    def closure(self, formula: Formula) -> tuple[frozenset[Formula], ...]:
        """The formula as a disjunction of obligation sets (``[[f]]`` in the paper)."""
        result = self._closure.get(formula)
        if result is None:
            result = self._closure_uncached(formula)
            self._closure[formula] = result
        return result

    def _closure_uncached(self, formula: Formula) -> tuple[frozenset[Formula], ...]:
        op = formula.op
        if op == "true":
            return (frozenset(),)
        if op == "false":
            return ()
        if op == "|":
            options = [s for arg in formula.args for s in self.closure(arg)]
        elif op == "&":
            options = [frozenset()]
            for arg in formula.args:
                options = [a | b for a in options for b in self.closure(arg)]
        else:
            return (frozenset((formula,)),)
        # A set containing another one is a stronger obligation: redundant in a disjunction.
        unique = sorted(set(options), key=len)
        kept: list[frozenset[Formula]] = []
        for option in unique:
            if not any(k <= option for k in kept):
                kept.append(option)
        return tuple(kept)
