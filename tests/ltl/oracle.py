"""Textbook LTL semantics on ultimately periodic words, independent of the translator.

A lasso ``prefix · cycle^ω`` has finitely many distinct suffixes: positions
0 .. len(prefix)+len(cycle)-1, where the successor of the last position is the first
position of the cycle. Every sub-formula's truth value at each position is computed
bottom-up; ``U`` is the least and ``R``/``W`` the greatest fixpoint of its one-step
unfolding over this finite successor structure.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from rcr_sumo.ltl import Formula


def holds_on_lasso(
    formula: Formula, prefix: Sequence[frozenset[str]], cycle: Sequence[frozenset[str]]
) -> bool:
    """Does ``prefix · cycle^ω`` satisfy ``formula`` (at position 0)?"""
    assert cycle, "a lasso needs a non-empty cycle"
    letters = list(prefix) + list(cycle)
    size = len(letters)
    loop_start = len(prefix)
    successor = [i + 1 if i + 1 < size else loop_start for i in range(size)]
    memo: dict[Formula, list[bool]] = {}

    def values(f: Formula) -> list[bool]:
        if f not in memo:
            memo[f] = evaluate(f)
        return memo[f]

    def fixpoint(start: bool, step: Callable[[int, list[bool]], bool]) -> list[bool]:
        current = [start] * size
        for _ in range(size + 1):  # monotone; stabilises within `size` rounds
            updated = [step(i, current) for i in range(size)]
            if updated == current:
                break
            current = updated
        return current

    def evaluate(f: Formula) -> list[bool]:
        op = f.op
        if op == "true":
            return [True] * size
        if op == "false":
            return [False] * size
        if op == "ap":
            return [f.name in letter for letter in letters]
        sub = [values(arg) for arg in f.args]
        if op == "!":
            return [not v for v in sub[0]]
        if op == "&":
            return [all(column) for column in zip(*sub, strict=True)]
        if op == "|":
            return [any(column) for column in zip(*sub, strict=True)]
        if op == "->":
            return [(not a) or b for a, b in zip(*sub, strict=True)]
        if op == "<->":
            return [a == b for a, b in zip(*sub, strict=True)]
        if op == "X":
            return [sub[0][successor[i]] for i in range(size)]
        if op == "F":
            a = sub[0]
            return fixpoint(False, lambda i, cur: a[i] or cur[successor[i]])
        if op == "G":
            a = sub[0]
            return fixpoint(True, lambda i, cur: a[i] and cur[successor[i]])
        a, b = sub
        if op == "U":
            return fixpoint(False, lambda i, cur: b[i] or (a[i] and cur[successor[i]]))
        if op == "W":
            return fixpoint(True, lambda i, cur: b[i] or (a[i] and cur[successor[i]]))
        if op == "R":
            return fixpoint(True, lambda i, cur: b[i] and (a[i] or cur[successor[i]]))
        raise AssertionError(f"unknown operator {op}")

    return values(formula)[0]
