"""The ``rcr-sumo`` command: argv in, exit code out.

Each subcommand lives in ``rcr_sumo/commands/<name>.py`` and offers ``HELP``,
``add_arguments(parser)`` and ``run(args) -> int``. A user's mistake arrives here as an
``RcrError`` and leaves as one line on stderr and exit code 2; never a traceback.

Building the parser imports every command module, so those modules import only what their
``HELP`` and ``add_arguments`` need at the top (argparse, constants); the work (SUMO,
pandas, scipy, matplotlib: seconds of imports) is imported inside ``run``, after parsing.
``--version``, ``--help`` and ``ltl2ba`` stay well under a second (BENCHMARKS.md), and a
test checks that building the parser imports none of those.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from rcr_sumo import __version__
from rcr_sumo.errors import RcrError

# Subcommand name -> module in rcr_sumo.commands.
COMMANDS = {
    "convert": "convert",
    "map": "map",
    "ltl2ba": "ltl2ba",
    "run": "run",
    "eval": "eval",
    "analyze": "analyze",
}

EXIT_USER_ERROR = 2


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rcr-sumo",
        description="Pedestrian robot navigation under relaxable LTL constraints in SUMO.",
    )
    parser.add_argument("--version", action="version", version=f"rcr-sumo {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(f"rcr_sumo.commands.{module_name}")
        cmd = sub.add_parser(name, help=module.HELP, description=module.HELP)
        module.add_arguments(cmd)
        cmd.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except RcrError as error:
        print(f"rcr-sumo {args.command}: error: {error}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print(f"rcr-sumo {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
