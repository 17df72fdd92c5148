"""``rcr-sumo ltl2ba 'FORMULA'``: print the Büchi automaton of an LTL formula.

HOA v1 (state-based Büchi acceptance) by default, Graphviz with ``--dot``. The translation
runs under a budget (states, transitions, seconds); a formula whose automaton would exceed
it is refused with one line naming the budget (``F p1 & ... & F pn`` needs 2^n states).
"""

from __future__ import annotations

import argparse
import sys

# rcr_sumo.ltl is pure Python (no SUMO, numpy or pandas): importing it keeps the CLI quick
from rcr_sumo.ltl import DEFAULT_BUDGET, TranslationBudget, to_buchi

HELP = "translate an LTL formula to a state-based Büchi automaton (HOA v1 or Graphviz)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "formula",
        help="LTL formula, e.g. 'F goal & G !road' (operators ! & | -> <-> X F G U R W; "
        "Spin's [] <> && || V also accepted)",
    )
    parser.add_argument("--dot", action="store_true", help="print Graphviz instead of HOA")
    parser.add_argument(
        "--max-states", type=int, default=DEFAULT_BUDGET.max_states, metavar="N",
        help=f"refuse automata with more states (default {DEFAULT_BUDGET.max_states})",
    )
    parser.add_argument(
        "--max-transitions", type=int, default=DEFAULT_BUDGET.max_transitions, metavar="N",
        help="refuse automata with more transitions "
        f"(default {DEFAULT_BUDGET.max_transitions})",
    )
    parser.add_argument(
        "--max-seconds", type=float, default=DEFAULT_BUDGET.max_seconds, metavar="S",
        help=f"give up after this many seconds (default {DEFAULT_BUDGET.max_seconds:g})",
    )


def run(args: argparse.Namespace) -> int:
    # A bad budget or a formula over it is an LtlError: one line on stderr, exit 2.
    budget = TranslationBudget(args.max_states, args.max_transitions, args.max_seconds)
    automaton = to_buchi(args.formula, budget)
    sys.stdout.write(automaton.to_dot() if args.dot else automaton.to_hoa())
    return 0
