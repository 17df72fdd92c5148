"""Hypothesis strategies: random formula trees and random lasso words."""

from __future__ import annotations

from hypothesis import strategies as st

from rcr_sumo.ltl import FALSE, TRUE, Formula, prop

PROPOSITIONS = ("a", "b", "c", "d")
UNARY_OPS = ("!", "X", "F", "G")
BINARY_OPS = ("->", "<->", "U", "R", "W")
JUNCTIONS = ("&", "|")


def formulas(names: tuple[str, ...] = PROPOSITIONS, depth: int = 5,
             next_allowed: bool = True) -> st.SearchStrategy[Formula]:
    """Formulas of tree depth at most ``depth + 1`` over ``names``."""
    leaves = st.one_of(st.sampled_from([prop(n) for n in names]), st.just(TRUE), st.just(FALSE))
    if depth == 0:
        return leaves
    smaller = formulas(names, depth - 1, next_allowed)
    unary_ops = UNARY_OPS if next_allowed else tuple(op for op in UNARY_OPS if op != "X")
    unary = st.builds(lambda op, f: Formula(op, (f,)), st.sampled_from(unary_ops), smaller)
    binary = st.builds(lambda op, f, g: Formula(op, (f, g)),
                       st.sampled_from(BINARY_OPS), smaller, smaller)
    junction = st.builds(lambda op, fs: Formula(op, tuple(fs)),
                         st.sampled_from(JUNCTIONS), st.lists(smaller, min_size=2, max_size=3))
    return st.one_of(leaves, unary, binary, junction)


def formulas_over_some_props(depth: int = 5, next_allowed: bool = True):
    """A formula over the first 1-4 of a, b, c, d."""
    return st.integers(1, 4).flatmap(
        lambda n: formulas(PROPOSITIONS[:n], depth, next_allowed)
    )


def letters(names: tuple[str, ...] = PROPOSITIONS) -> st.SearchStrategy[frozenset[str]]:
    return st.frozensets(st.sampled_from(names))


def lassos(names: tuple[str, ...] = PROPOSITIONS):
    """(prefix, cycle) with a prefix of 0-4 letters and a cycle of 1-4 letters."""
    return st.tuples(st.lists(letters(names), max_size=4),
                     st.lists(letters(names), min_size=1, max_size=4))
