"""``rcr-sumo ltl2ba 'FORMULA'``: print the Büchi automaton of an LTL formula.

HOA v1 (state-based Büchi acceptance) by default, Graphviz with ``--dot``.
"""

from __future__ import annotations

import argparse
import sys

HELP = "translate an LTL formula to a state-based Büchi automaton (HOA v1 or Graphviz)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "formula",
        help="LTL formula, e.g. 'F goal & G !road' (operators ! & | -> <-> X F G U R W; "
        "Spin's [] <> && || V also accepted)",
    )
    parser.add_argument("--dot", action="store_true", help="print Graphviz instead of HOA")


def run(args: argparse.Namespace) -> int:
    from rcr_sumo.ltl import to_buchi  # here: building the CLI parser stays cheap

    automaton = to_buchi(args.formula)  # LtlSyntaxError -> one line on stderr, exit 2
    sys.stdout.write(automaton.to_dot() if args.dot else automaton.to_hoa())
    return 0
