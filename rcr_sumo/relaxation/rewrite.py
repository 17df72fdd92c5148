"""Rewriting an LTL task so that one region, or every region of a class, may be entered.

A constraint is a *negative* occurrence of a class proposition: ``G !road`` forbids roads.
Relaxing region ``road_12`` replaces each negative occurrence of ``road`` by
``road & !road_12`` (so ``G !road`` becomes ``G !(road & !road_12)``, i.e. "no road but
road_12"), and a negative occurrence of ``road_12`` itself (a task that forbade that very
region) by ``false``. Positive occurrences (``F road``: "visit a road") are left alone:
relaxing a constraint must not change what the task asks for. The rest of the formula is
untouched, so the rewritten task still reads like the original.

Polarity: ``!`` flips it, the left side of ``->`` is negative, every temporal operator
keeps it. An occurrence under ``<->`` has both polarities; such a formula is first put into
negation normal form (where ``<->`` is gone), and then rewritten.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

from rcr_sumo.ltl import FALSE, TRUE, Formula, to_nnf
from rcr_sumo.ltl.syntax import conj, disj, neg, prop

_TEMPORAL = frozenset({"X", "F", "G", "U", "R", "W"})


def negative_occurrences(formula: Formula) -> frozenset[str]:
    """Propositions that occur negatively (as constraints) somewhere in ``formula``."""
    found: set[str] = set()
    _walk_polarity(
        formula, positive=True, visit=lambda f, pos: found.add(f.name) if not pos else None
    )
    return frozenset(found)


def _walk_polarity(formula: Formula, positive: bool, visit) -> None:
    stack = [(formula, positive)]
    while stack:
        node, polarity = stack.pop()
        if node.op == "ap":
            visit(node, polarity)
        elif node.op == "!":
            stack.append((node.args[0], not polarity))
        elif node.op == "->":
            stack.append((node.args[0], not polarity))
            stack.append((node.args[1], polarity))
        elif node.op == "<->":
            for arg in node.args:
                stack.append((arg, polarity))
                stack.append((arg, not polarity))
        else:
            stack.extend((arg, polarity) for arg in node.args)


def _has_mixed_polarity(formula: Formula, names: Iterable[str]) -> bool:
    names = set(names)
    seen: dict[str, set[bool]] = {}
    _walk_polarity(
        formula,
        positive=True,
        visit=lambda f, pos: seen.setdefault(f.name, set()).add(pos) if f.name in names else None,
    )
    return any(len(polarities) == 2 for polarities in seen.values()) and _has_iff(formula)


def _has_iff(formula: Formula) -> bool:
    stack = [formula]
    while stack:
        node = stack.pop()
        if node.op == "<->":
            return True
        stack.extend(node.args)
    return False


def _rewrite_negative(formula: Formula, replacements: dict[str, Formula]) -> Formula:
    """Replace negative occurrences of propositions; positive ones stay."""

    def rewrite(node: Formula, positive: bool) -> Formula:
        if node.op == "ap":
            if not positive and node.name in replacements:
                return replacements[node.name]
            return node
        return _rewrite_arguments(node, positive, rewrite)

    if _has_mixed_polarity(formula, replacements):
        formula = to_nnf(formula)
    return fold_constants(rewrite(formula, True))


def _rewrite_arguments(node: Formula, positive: bool,
                       rewrite: Callable[[Formula, bool], Formula]) -> Formula:
    """``node`` with ``rewrite(argument, polarity)`` applied to its arguments.

    The polarity flips under ``!`` and on the left of ``->``; the callers have put a formula
    whose rewritten names sit under ``<->`` into negation normal form. ``node`` itself is
    returned when no argument changed, so an untouched sub-formula keeps its identity.
    """
    if node.op == "!":
        args = (rewrite(node.args[0], not positive),)
    elif node.op == "->":
        args = (rewrite(node.args[0], not positive), rewrite(node.args[1], positive))
    else:
        args = tuple(rewrite(arg, positive) for arg in node.args)
    return node if args == node.args else Formula(node.op, args)


def fold_constants(formula: Formula) -> Formula:
    """Drop the ``true``/``false`` a rewrite leaves (``G !false`` -> ``true``), bottom up."""
    if not formula.args:
        return formula
    args = tuple(fold_constants(arg) for arg in formula.args)
    op = formula.op
    consts = [a.op for a in args]
    if op == "!" and consts[0] in ("true", "false"):
        return FALSE if consts[0] == "true" else TRUE
    if op in ("X", "F", "G") and consts[0] in ("true", "false"):
        return args[0]
    if op in ("&", "|"):
        absorbing, neutral = ("false", "true") if op == "&" else ("true", "false")
        if absorbing in consts:
            return args[consts.index(absorbing)]
        kept = tuple(a for a in args if a.op != neutral)
        if not kept:
            return TRUE if op == "&" else FALSE
        return kept[0] if len(kept) == 1 else Formula(op, kept)
    if op == "->":
        if consts[0] == "false" or consts[1] == "true":
            return TRUE
        if consts[0] == "true":
            return args[1]
    if op in ("U", "R", "W") and consts[1] in ("true", "false"):
        if consts[1] == "true" or op in ("U", "R"):
            return args[1]  # a U true, a R true, a W true = true; a U false = a R false = false
    return formula if args == formula.args else Formula(op, args)


def relax_region(task: Formula, region: str, label: str) -> Formula:
    """``task`` with region ``region`` (of class ``label``) allowed wherever it was forbidden."""
    allowed_here = conj(prop(label), neg(prop(region)))
    return _rewrite_negative(task, {label: allowed_here, region: FALSE})


def drop_constraints(task: Formula, labels: Iterable[str]) -> Formula:
    """``task`` with every constraint on the classes ``labels`` gone (full relaxation)."""
    return _rewrite_negative(task, {label: FALSE for label in labels})


def _is_state_formula(formula: Formula) -> bool:
    stack = [formula]
    while stack:
        node = stack.pop()
        if node.op in _TEMPORAL:
            return False
        stack.extend(node.args)
    return True


def relax_regions(task: Formula, relaxed: dict[str, Iterable[str]]) -> Formula:
    """``task`` with every region of ``relaxed`` ({class: region names}) allowed at once.

    The meaning of :func:`relax_region` applied region by region, on the letters a
    transition system produces (one class and one region name per letter), but with
    automaton guards linear in the number of relaxed regions: a state sub-formula ``psi``
    (no temporal operator) at positive polarity in which class ``c`` occurs negatively
    becomes ``psi | (r1 | r2 ..) & psi[negative c := false] | ...`` (one term per class),
    where the region-by-region rewrite gives ``psi[negative c := c & !r1 & !r2 ..]``, whose
    DNF multiplies across classes ((n_crosswalk + 1) (n_grass + 1) (n_road + 1) cubes).
    Negative-polarity state sub-formulas (left of ``->``) keep the region-by-region rewrite.
    """
    labels = {label: tuple(names) for label, names in relaxed.items() if names}
    names = {name: FALSE for group in labels.values() for name in group}
    if names:
        task = _rewrite_negative(task, names)  # a task that forbade the very region
    if _has_mixed_polarity(task, labels):
        task = to_nnf(task)

    def one_by_one(node: Formula) -> Formula:
        out = neg(node)
        for label, group in labels.items():
            for name in group:
                out = relax_region(out, name, label)
        return out.args[0] if out.op == "!" else fold_constants(neg(out))

    def rewrite(node: Formula, positive: bool) -> Formula:
        if _is_state_formula(node):
            if not positive:
                return one_by_one(node)
            negative = negative_occurrences(node)
            hit = [label for label in labels if label in negative]
            if not hit:
                return node
            allowed = [
                conj(disj(*map(prop, labels[label])), _rewrite_negative(node, {label: FALSE}))
                for label in hit
            ]
            return disj(node, *allowed)
        return _rewrite_arguments(node, positive, rewrite)

    return fold_constants(rewrite(task, True))
