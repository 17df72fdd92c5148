"""Parser, printer and Formula API: precedence, spellings, round trip, errors."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rcr_sumo.errors import LtlError, LtlSyntaxError, RcrError
from rcr_sumo.ltl import (
    FALSE,
    MAX_NESTING,
    TRUE,
    Formula,
    always,
    conj,
    disj,
    eventually,
    iff,
    implies,
    neg,
    next_,
    parse,
    prop,
    release,
    to_buchi,
    to_spin,
    until,
    weak_until,
)
from tests.ltl.strategies import formulas

a, b, c, goal, road = (prop(n) for n in ("a", "b", "c", "goal", "road"))

PRECEDENCE = [
    ("goal", goal),
    ("crosswalk_12", prop("crosswalk_12")),
    ("_x9", prop("_x9")),
    ("true", TRUE),
    ("false", FALSE),
    ("F goal & G !road", conj(eventually(goal), always(neg(road)))),
    ("!a U b", until(neg(a), b)),
    ("F a U b", until(eventually(a), b)),
    ("a U b U c", until(a, until(b, c))),
    ("a R b W c", release(a, weak_until(b, c))),
    ("a U b & c", conj(until(a, b), c)),
    ("a & b | c", disj(conj(a, b), c)),
    ("a | b & c", disj(a, conj(b, c))),
    ("a & b & c", conj(a, b, c)),
    ("a & (b & c)", conj(a, conj(b, c))),
    ("a -> b -> c", implies(a, implies(b, c))),
    ("a | b -> c", implies(disj(a, b), c)),
    ("a -> b <-> c", iff(implies(a, b), c)),
    ("a <-> b <-> c", iff(iff(a, b), c)),
    ("X X a", next_(next_(a))),
    ("!X a", neg(next_(a))),
    ("G F a", always(eventually(a))),
    ("GF a", always(eventually(a))),
    ("G(a -> F b)", always(implies(a, eventually(b)))),
    ("((a))", a),
]

SPIN_SPELLINGS = [
    ("[]<>a", "G F a"),
    ("<>goal && []!road", "F goal & G !road"),
    ("a || b", "a | b"),
    ("a V b", "a R b"),
    ("a /\\ b \\/ c", "a & b | c"),
    ("[](a -> <>b)", "G(a -> F b)"),
]


@pytest.mark.parametrize(("text", "expected"), PRECEDENCE)
def test_precedence_and_associativity(text, expected):
    assert parse(text) == expected


@pytest.mark.parametrize(("spin_text", "text"), SPIN_SPELLINGS)
def test_spin_spellings_are_accepted(spin_text, text):
    assert parse(spin_text) == parse(text)


@pytest.mark.parametrize(("text", "_expected"), PRECEDENCE)
def test_printed_text_parses_back(text, _expected):
    formula = parse(text)
    assert parse(str(formula)) == formula


@settings(max_examples=400, deadline=None, derandomize=True)
@given(formulas(depth=5))
def test_round_trip_of_random_formulas(formula):
    text = str(formula)
    assert parse(text) == formula
    assert str(parse(text)) == text


@settings(max_examples=200, deadline=None, derandomize=True)
@given(formulas(depth=4, next_allowed=False))
def test_spin_text_parses_back_to_an_equivalent_tree(formula):
    # Spin's text expands W, so compare W-free formulas structurally.
    if "W" not in str(formula):
        assert parse(to_spin(formula)) == formula


def test_formula_is_immutable_hashable_and_compared_by_structure():
    first, second = parse("F goal & G !road"), parse("F goal  &  G(!road)")
    assert first == second and hash(first) == hash(second)
    assert first is not second
    assert len({first, second}) == 1
    assert parse("a & b") != parse("b & a")
    with pytest.raises(AttributeError):
        first.op = "|"  # type: ignore[misc]


def test_propositions():
    assert parse("F goal & G !road").propositions == frozenset({"goal", "road"})
    assert parse("true U false").propositions == frozenset()


def test_substitute_replaces_propositions():
    formula = parse("F goal & G !road")
    relaxed = formula.substitute({"road": parse("road & !road_12")})
    assert relaxed == parse("F goal & G !(road & !road_12)")
    assert formula.substitute({"road": "road & !road_12"}) == relaxed  # strings are parsed
    assert relaxed.propositions == frozenset({"goal", "road", "road_12"})
    assert formula.substitute({"other": TRUE}) is formula
    assert parse("G(!c1 & !c2 & !c3)").substitute({"c3": FALSE}) == parse("G(!c1 & !c2 & !false)")


def test_repr_is_parseable():
    assert repr(parse("a U b")) == "parse('a U b')"


@pytest.mark.parametrize(
    ("op", "args", "name"),
    [("?", (), ""), ("&", (TRUE,), ""), ("!", (), ""), ("ap", (), "Bad"), ("ap", (), "true")],
)
def test_malformed_trees_are_refused(op, args, name):
    with pytest.raises(LtlError):
        Formula(op, args, name)


BAD_INPUT = [
    ("", "empty formula", 1),
    ("   ", "empty formula", 4),
    ("(a & b", "expected ')'", 7),
    ("a & b)", "unbalanced ')'", 6),
    ("((a)", "expected ')'", 5),
    ("a &", "found end of formula", 4),
    ("a & & b", "found '&'", 5),
    ("a b", "expected a binary operator", 3),
    ("a # b", "illegal character '#'", 3),
    ("road-12", "illegal character '-'", 5),
    ("crosswalk.3", "illegal character '.'", 10),
    ("a Q b", "unknown operator 'Q'", 3),
    ("Goal", "unknown operator 'Goal'", 1),
    ("12road", "illegal proposition '12road'", 1),
    ("F", "found end of formula", 2),
    ("a U", "found end of formula", 4),
    ("()", "found ')'", 2),
    ("a <- b", "illegal character '<'", 3),
    ("é", "illegal character", 1),
]


@pytest.mark.parametrize(("text", "fragment", "column"), BAD_INPUT)
def test_syntax_errors_name_the_problem_and_the_column(text, fragment, column):
    with pytest.raises(LtlSyntaxError) as caught:
        parse(text)
    message = str(caught.value)
    assert fragment in message
    assert f"column {column}" in message
    assert caught.value.column == column
    assert "\n" not in message
    assert isinstance(caught.value, RcrError)


@pytest.mark.parametrize("text", ["!" * 100_000 + "a", "(" * 100_000 + "a" + ")" * 100_000,
                                  "F " * 100_000 + "a", "a U " * 50_000 + "b"])
def test_deep_nesting_is_a_clear_error_not_a_crash(text):
    with pytest.raises(LtlSyntaxError, match="nested too deeply") as caught:
        parse(text)
    assert caught.value.column <= 2 * 4 * (MAX_NESTING + 2)
    assert len(str(caught.value)) < 200  # a huge formula is not echoed


def test_non_string_input_is_refused():
    with pytest.raises(LtlError):
        parse(42)  # type: ignore[arg-type]


def test_nesting_at_the_limit_works_end_to_end():
    deepest = "!" * (MAX_NESTING - 1) + "a"
    assert to_buchi(deepest).accepts_lasso([], [set()])  # an odd number of ! : !a
    # Each waypoint costs three levels: F, its parenthesis and the operand of &.
    count = MAX_NESTING // 3 - 2
    waypoints = "".join(f"F(w{i} & " for i in range(count)) + "F goal" + ")" * count
    formula = parse(waypoints)
    assert parse(str(formula)) == formula
    assert len(to_buchi(formula).states) == count + 2


@given(st.text(alphabet="ab!&|()UXFGRW<->[] ", max_size=30))
@settings(max_examples=300, deadline=None, derandomize=True)
def test_arbitrary_text_parses_or_fails_cleanly(text):
    try:
        formula = parse(text)
    except LtlSyntaxError as error:
        assert "column" in str(error)
    else:
        assert parse(str(formula)) == formula


def test_trees_built_in_code_are_bounded_too():
    from rcr_sumo.ltl.syntax import MAX_TREE_DEPTH

    formula = prop("a")
    with pytest.raises(LtlError, match="nested too deeply"):
        for _ in range(MAX_TREE_DEPTH + 1):
            formula = neg(formula)
    assert formula.depth == MAX_TREE_DEPTH
    assert str(formula).endswith("!a")
    negations = formula.depth - 1
    assert to_buchi(formula).accepts_lasso([], [{"a"}]) == (negations % 2 == 0)
