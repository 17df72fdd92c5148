"""Negation normal form with cheap, always-sound simplifications.

The normal form uses only ``true false ap ! & | X U R``, with ``!`` on propositions only
(``F a`` is ``true U a``, ``G a`` is ``false R a``, ``a W b`` is ``b R (a | b)``). ``&`` and
``|`` are flattened, deduplicated and sorted, so that formulas differing only by the order
of a conjunction share one normal form (and one cached automaton).
"""

from __future__ import annotations

from rcr_sumo.errors import LtlError
from rcr_sumo.ltl.syntax import FALSE, TRUE, Formula

# Expanding <-> doubles its operands; a chain of them would make the normal form (and any
# automaton built from it) exponentially large. Past this many nodes we refuse clearly.
MAX_NORMAL_FORM_SIZE = 50_000


def to_nnf(formula: Formula) -> Formula:
    """The simplified negation normal form of ``formula`` (same models).

    Raises LtlError when the normal form would exceed MAX_NORMAL_FORM_SIZE nodes.
    """
    memo: dict[tuple[Formula, bool], Formula] = {}
    return _nnf(formula, False, memo)


def _nnf(formula: Formula, negated: bool, memo: dict[tuple[Formula, bool], Formula]) -> Formula:
    key = (formula, negated)
    result = memo.get(key)
    if result is None:
        result = _nnf_uncached(formula, negated, memo)
        if result.size > MAX_NORMAL_FORM_SIZE:
            raise LtlError(f"formula too large to translate (its normal form exceeds "
                           f"{MAX_NORMAL_FORM_SIZE} operators; long chains of <-> do this)")
        memo[key] = result
    return result


def _nnf_uncached(formula: Formula, negated: bool, memo: dict) -> Formula:
    op, args = formula.op, formula.args

    def sub(index: int, flip: bool = False) -> Formula:
        return _nnf(args[index], negated != flip, memo)

    if op == "ap":
        return Formula("!", (formula,)) if negated else formula
    if op == "true":
        return FALSE if negated else TRUE
    if op == "false":
        return TRUE if negated else FALSE
    if op == "!":
        if not negated and args[0].op == "ap":
            return formula  # already a literal: reuse it (and its cached text)
        return _nnf(args[0], not negated, memo)
    if op in ("&", "|"):
        parts = [_nnf(arg, negated, memo) for arg in args]
        return make_or(parts) if (op == "|") != negated else make_and(parts)
    if op == "->":  # a -> b  ==  !a | b
        left, right = _nnf(args[0], not negated, memo), sub(1)
        return make_and([left, right]) if negated else make_or([left, right])
    if op == "<->":
        return _nnf_iff(args[0], args[1], negated, memo)
    if op == "X":
        return make_next(sub(0))
    if op == "F":  # F a == true U a;  !F a == G !a == false R !a
        return make_release(FALSE, sub(0)) if negated else make_until(TRUE, sub(0))
    if op == "G":
        return make_until(TRUE, sub(0)) if negated else make_release(FALSE, sub(0))
    if op == "U":  # !(a U b) == !a R !b
        return (make_release if negated else make_until)(sub(0), sub(1))
    if op == "R":
        return (make_until if negated else make_release)(sub(0), sub(1))
    if op == "W":  # a W b == b R (a | b);  !(a W b) == !b U (!a & !b)
        if negated:
            return make_until(sub(1), make_and([sub(0), sub(1)]))
        return make_release(sub(1), make_or([sub(0), sub(1)]))
    raise AssertionError(f"unhandled operator {op}")


def _nnf_iff(left: Formula, right: Formula, negated: bool, memo: dict) -> Formula:
    """a <-> b == (a & b) | (!a & !b); its negation pairs opposite polarities."""
    pos_left, neg_left = _nnf(left, False, memo), _nnf(left, True, memo)
    pos_right, neg_right = _nnf(right, False, memo), _nnf(right, True, memo)
    if negated:
        pos_right, neg_right = neg_right, pos_right
    return make_or([make_and([pos_left, pos_right]), make_and([neg_left, neg_right])])


def _complement_literal(formula: Formula) -> Formula | None:
    if formula.op == "ap":
        return Formula("!", (formula,))
    if formula.op == "!" and formula.args[0].op == "ap":
        return formula.args[0]
    return None


def _is_always(formula: Formula) -> bool:
    return formula.op == "R" and formula.args[0] == FALSE


def _is_eventually(formula: Formula) -> bool:
    return formula.op == "U" and formula.args[0] == TRUE


def _merge_modalities(op: str, items: list[Formula]) -> list[Formula]:
    """``G a & G b`` is ``G(a & b)``, ``F a | F b`` is ``F(a | b)``, ``X a & X b`` is
    ``X(a & b)`` (and ``X`` over ``|``): one obligation instead of several."""
    if op == "&":
        mergeable = [("G", _is_always, lambda f: f.args[1],
                      lambda fs: make_release(FALSE, make_and(fs)))]
        junction = make_and
    else:
        mergeable = [("F", _is_eventually, lambda f: f.args[1],
                      lambda fs: make_until(TRUE, make_or(fs)))]
        junction = make_or
    mergeable.append(("X", lambda f: f.op == "X", lambda f: f.args[0],
                      lambda fs: make_next(junction(fs))))
    for _name, matches, inner, rebuild in mergeable:
        group = [item for item in items if matches(item)]
        if len(group) > 1:
            items = [item for item in items if not matches(item)]
            items.append(rebuild([inner(item) for item in group]))
    return items


def _make_junction(op: str, parts: list[Formula]) -> Formula:
    """Flattened, deduplicated, sorted ``&``/``|`` with constants and ``p & !p`` folded."""
    unit, zero = (TRUE, FALSE) if op == "&" else (FALSE, TRUE)
    items: list[Formula] = []
    for part in parts:
        items.extend(part.args if part.op == op else (part,))
    items = _merge_modalities(op, items)
    flat: dict[Formula, None] = {}
    for part in items:
        for item in part.args if part.op == op else (part,):
            if item == zero:
                return zero
            if item != unit:
                flat[item] = None
    for item in flat:
        complement = _complement_literal(item)
        if complement is not None and complement in flat:
            return zero
    if not flat:
        return unit
    if len(flat) == 1:
        return next(iter(flat))
    return Formula(op, tuple(sorted(flat, key=str)))


def make_and(parts: list[Formula]) -> Formula:
    return _make_junction("&", parts)


def make_or(parts: list[Formula]) -> Formula:
    return _make_junction("|", parts)


def make_next(arg: Formula) -> Formula:
    return arg if arg.op in ("true", "false") else Formula("X", (arg,))


# U and R are duals (!(a U b) == !a R !b): every rule of _make_temporal holds for both,
# read with true/false and U/R swapped. F a is true U a, G a is false R a.
_DUAL = {"U": "R", "R": "U"}
_UNARY_LEFT = {"U": TRUE, "R": FALSE}


def make_until(left: Formula, right: Formula) -> Formula:
    return _make_temporal("U", left, right)


def make_release(left: Formula, right: Formula) -> Formula:
    return _make_temporal("R", left, right)


def _is_unary(formula: Formula, op: str) -> bool:
    """``formula`` is ``F x`` (``op`` U) or ``G x`` (``op`` R)."""
    return formula.op == op and formula.args[0] == _UNARY_LEFT[op]


def _make_temporal(op: str, left: Formula, right: Formula) -> Formula:
    """``left U right`` or ``left R right`` (``op``), simplified."""
    unary_left, dual = _UNARY_LEFT[op], _DUAL[op]
    if right.op in ("true", "false") or left == _UNARY_LEFT[dual] or left == right:
        return right  # false U b == true R b == b
    if _is_unary(right, op):
        return right  # a U F b == F b;  a R G b == G b
    if left == unary_left and right.op == op:
        return _make_temporal(op, unary_left, right.args[1])  # F(a U b) == F b, G(a R b) == G b
    if left == unary_left and _is_unary(right, dual) and _is_unary(right.args[1], op):
        return right  # F G F a == G F a;  G F G a == F G a
    return Formula(op, (left, right))
