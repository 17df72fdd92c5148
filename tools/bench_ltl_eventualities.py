#!/usr/bin/env python3
"""Time ``F goal & F p1 & ... & F p(n-1)`` (n eventualities) against rcr-sumo and spin.

    python tools/bench_ltl_eventualities.py [--tree DIR] [--budget N] [--spin-timeout S] N...

Each translation runs in its own Python process, so that its peak RSS is its own
(``ru_maxrss`` of the child). ``--tree DIR`` imports rcr_sumo from another checkout (e.g. a
``git worktree`` of an older commit, for a before/after table); ``--budget N`` sets the
transition budget (default: the translator's own default, so the big cases show the
error and how fast it comes). Spin (``spin -f``) runs on the same formulas with a timeout,
from the smallest n up, and is not tried again after its first timeout. Not a test:
nothing here fails on a slow machine. Prints a markdown table.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from rcr_sumo.ltl import parse, to_spin  # noqa: E402
from tests.ltl.neverclaim import parse_never_claim, spin_path, spin_state_count  # noqa: E402

# Runs in the child: translate one formula, report size, times and peak memory as JSON.
CHILD = """
import json, resource, sys, time
sys.path.insert(0, sys.argv[1])
from rcr_sumo.errors import LtlError
from rcr_sumo.ltl import translate
import rcr_sumo.ltl as ltl
formula, transitions = sys.argv[2], int(sys.argv[3])
args = [formula]
if transitions and hasattr(ltl, "TranslationBudget"):
    args.append(ltl.TranslationBudget(max_transitions=transitions,
                                      max_states=max(20_000, transitions)))
wall, cpu = time.perf_counter(), time.process_time()
try:
    automaton = translate(*args)
    result = {"states": len(automaton.states), "edges": len(automaton.edges)}
except LtlError as error:
    result = {"error": str(error)}
result["wall_s"] = time.perf_counter() - wall
result["cpu_s"] = time.process_time() - cpu
result["peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(result))
"""


def eventualities(count: int) -> str:
    return " & ".join(["F goal"] + [f"F p{i}" for i in range(1, count)])


def run_rcr(tree: Path, formula: str, transitions: int, timeout_s: float) -> dict:
    try:
        completed = subprocess.run(
            [sys.executable, "-c", CHILD, str(tree), formula, str(transitions)],
            capture_output=True, text=True, timeout=timeout_s, check=True,
        )
    except subprocess.TimeoutExpired:
        return {"timeout": timeout_s}
    return json.loads(completed.stdout)


def run_spin(formula: str, timeout_s: float) -> dict:
    start = time.perf_counter()
    try:
        completed = subprocess.run([spin_path(), "-f", to_spin(parse(formula))],
                                   capture_output=True, text=True, timeout=timeout_s, check=True)
    except subprocess.TimeoutExpired:
        return {"timeout": timeout_s}
    elapsed = time.perf_counter() - start
    return {"states": spin_state_count(parse_never_claim(completed.stdout)), "wall_s": elapsed}


def rcr_cell(result: dict) -> str:
    if "timeout" in result:
        return f"> {result['timeout']:g} s (killed) | | |"
    size = (f"{result['states']} / {result['edges']}" if "states" in result
            else "error: " + result["error"].split(": ", 1)[-1])
    return f"{size} | {result['wall_s']:.2f} s ({result['cpu_s']:.2f} s CPU) " \
           f"| {result['peak_mb']:.0f} MB |"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("counts", nargs="+", type=int, metavar="N")
    parser.add_argument("--tree", type=Path, default=REPO)
    parser.add_argument("--budget", type=int, default=0, metavar="TRANSITIONS")
    parser.add_argument("--timeout", type=float, default=300.0, help="per rcr-sumo run")
    parser.add_argument("--spin-timeout", type=float, default=60.0)
    args = parser.parse_args()
    print("| n | rcr-sumo states / edges | time | peak RSS | spin states | spin time |")
    print("|---:|---|---:|---:|---:|---:|")
    spin_gave_up = False
    for count in args.counts:
        formula = eventualities(count)
        ours = rcr_cell(run_rcr(args.tree, formula, args.budget, args.timeout))
        if spin_gave_up:
            theirs = "not run | (timed out on a smaller n)"
        else:
            spin = run_spin(formula, args.spin_timeout)
            spin_gave_up = "timeout" in spin
            theirs = (f"? | > {spin['timeout']:g} s (killed)" if spin_gave_up
                      else f"{spin['states']} | {spin['wall_s']:.2f} s")
        print(f"| {count} | {ours} {theirs} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
