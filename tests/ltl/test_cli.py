"""``rcr-sumo ltl2ba``: HOA or Graphviz on stdout; bad input is one line and exit 2."""

from __future__ import annotations

import pytest

from rcr_sumo.cli import main
from tests.ltl.hoa import parse_hoa


def test_prints_hoa(capsys):
    assert main(["ltl2ba", "F goal & G !road"]) == 0
    out = capsys.readouterr().out
    header, automaton = parse_hoa(out)
    assert header["States"] == "2"
    assert plain_accepts_goal(automaton)


def plain_accepts_goal(automaton) -> bool:
    from tests.ltl.automata import plain_accepts

    return plain_accepts(automaton, [], [frozenset({"goal"})])


def test_prints_dot(capsys):
    assert main(["ltl2ba", "--dot", "[]<>a"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("digraph") and "doublecircle" in out


@pytest.mark.parametrize(
    ("formula", "fragment"),
    [
        ("F (goal &", "column 10"),
        ("(a", "column 3"),
        ("a)", "unbalanced"),
        ("", "empty formula"),
        ("a ? b", "illegal character '?'"),
        ("Q a", "unknown operator"),
        ("!" * 100_000 + "a", "nested too deeply"),
    ],
)
def test_bad_formula_is_one_line_and_exit_2(capsys, formula, fragment):
    assert main(["ltl2ba", formula]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("rcr-sumo ltl2ba: error: ")
    assert fragment in lines[0]
    assert "Traceback" not in captured.err


TWENTY_EVENTUALITIES = " & ".join(["F goal"] + [f"F p{i}" for i in range(1, 20)])


@pytest.mark.parametrize(
    ("argv", "fragment"),
    [
        ([TWENTY_EVENTUALITIES], "budget of 200000 transitions (max_transitions)"),
        (["--max-states", "3", "F a & F b"], "budget of 3 states (max_states)"),
        (["--max-states", "0", "F a"], "max_states must be a positive integer, got 0"),
        (["--max-transitions", "-1", "F a"], "max_transitions must be a positive integer"),
        (["--max-seconds", "0", "F a"], "max_seconds must be a positive number, got 0.0"),
        (["--max-seconds", "nan", "F a"], "max_seconds must be a positive number, got nan"),
    ],
)
def test_over_budget_is_one_line_and_exit_2(capsys, argv, fragment):
    assert main(["ltl2ba", *argv]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("rcr-sumo ltl2ba: error: formula too large") \
        or lines[0].startswith("rcr-sumo ltl2ba: error: translation budget")
    assert fragment in lines[0]


def test_a_budget_just_big_enough_translates(capsys):
    four = " & ".join(["F goal"] + [f"F p{i}" for i in range(1, 4)])  # 2^4 states, 3^4 edges
    assert main(["ltl2ba", "--max-transitions", "100", four]) == 0
    header, _automaton = parse_hoa(capsys.readouterr().out)
    assert header["States"] == "16"
    assert main(["ltl2ba", "--max-transitions", "50", four]) == 2
    assert "budget of 50 transitions" in capsys.readouterr().err
