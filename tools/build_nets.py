"""Rebuild the nets rcr-sumo ships in nets/, each with its one documented convert command.

    python tools/build_nets.py                 # all five
    python tools/build_nets.py grid village    # some
    python tools/build_nets.py --time          # also print a BENCHMARKS.md table
    python tools/build_nets.py --print         # only print the commands

Each recipe below IS the command in nets/README.md: it is parsed by the ``convert``
subcommand's own argument parser and run by its ``run()``, so the two cannot drift apart.
Paths are relative to the repository root (../shared is the shared data folder beside it).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO_ROOT))

from rcr_sumo.commands import convert as convert_command  # noqa: E402
from rcr_sumo.errors import RcrError  # noqa: E402

CARLA_CREDIT = (
    "CARLA Simulator, Computer Vision Center (CVC), UAB. MIT licence: LICENSE-CARLA-MAPS.txt"
)

# Net name -> arguments of `rcr-sumo convert` (run from the repository root).
RECIPES: dict[str, list[str]] = {
    "grid": ["--grid", "-o", "nets/grid", "--force"],
    # Built before conversions clipped to the extract's bounds (issue 21): whole ways.
    "village": [
        "../shared/data/osm/hoyerswerda.osm.pbf", "-o", "nets/village", "--force", "--whole-ways",
    ],
    "downtown": [
        "../shared/data/osm/nyc-lower-east-side.osm.pbf", "-o", "nets/downtown", "--force",
    ],
    "town10hd": [
        "../shared/data/carla/Town10HD.xodr", "-o", "nets/town10hd", "--force",
        "--license-file", "../shared/data/carla/LICENSE-CARLA-MAPS.txt",
        "--credit", CARLA_CREDIT,
    ],
    # The held-out town (README, "A held-out town"), clipped to its extract's bounds.
    "heidelberg": [
        "../shared/data/osm/heidelberg-altstadt.osm.pbf", "-o", "nets/heidelberg", "--force",
    ],
}  # fmt: skip


def command_line(name: str) -> str:
    """The recipe as a shell line for the README (quoted where it has spaces)."""
    words = [f'"{word}"' if " " in word else word for word in RECIPES[name]]
    return "python -m rcr_sumo.cli convert " + " ".join(words)


def build(name: str) -> float:
    """Run one recipe from the repository root; return its wall time [s]."""
    parser = argparse.ArgumentParser(prog="rcr-sumo convert")
    convert_command.add_arguments(parser)
    args = parser.parse_args(RECIPES[name])
    started = time.perf_counter()
    convert_command.run(args)
    return time.perf_counter() - started


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawTextHelpFormatter
    )
    parser.add_argument("names", nargs="*", help=f"nets to build: {', '.join(RECIPES)} (all)")
    parser.add_argument("--time", action="store_true", help="print a markdown table of times")
    parser.add_argument("--print", action="store_true", help="only print the commands")
    args = parser.parse_args(argv)
    names = args.names or list(RECIPES)
    unknown = [name for name in names if name not in RECIPES]
    if unknown:
        known = ", ".join(RECIPES)
        print(f"build_nets: error: unknown net {unknown[0]!r}; known: {known}", file=sys.stderr)
        return 2
    if args.print:
        for name in names:
            print(command_line(name))
        return 0
    os.chdir(REPO_ROOT)  # the recipes' relative paths
    times = {}
    try:
        for name in names:
            times[name] = build(name)
    except RcrError as error:
        print(f"build_nets: error: {error}", file=sys.stderr)
        return 2
    if args.time:
        print(f"\nconversion times, {platform.machine()}, {os.cpu_count()} cores, one run each:\n")
        print("| net | seconds |")
        print("|---|---|")
        for name, seconds in times.items():
            print(f"| {name} | {seconds:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
