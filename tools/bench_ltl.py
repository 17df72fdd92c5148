#!/usr/bin/env python3
"""Benchmark the LTL -> Büchi translation against ``spin -f`` on the test corpus.

    python tools/bench_ltl.py

Translates every corpus formula Spin can take (random X-free formulas plus the navigation
patterns, see tests/ltl/corpus.py) with rcr-sumo (uncached) and with ``spin -f``, and
prints a markdown table of translation times and state counts, then the time for
``F goal & G(!c1 & ... & !c500)``. Spin's time is the wall time of its process, start-up
included. Not a test: nothing here fails on a slow machine.
"""

from __future__ import annotations

import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from rcr_sumo.ltl import parse, to_spin, translate  # noqa: E402
from tests.ltl.corpus import avoid_all, corpus, spin_comparable  # noqa: E402
from tests.ltl.neverclaim import parse_never_claim, spin_path, spin_state_count  # noqa: E402

BIG_FORMULA = f"F goal & G({avoid_all(500)})"
BIG_REPEATS = 21


def percentile(values: list[float], fraction: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(fraction * (len(ordered) - 1))))]


def time_rcr(formula) -> tuple[float, int]:
    start = time.perf_counter()
    automaton = translate(formula)
    return time.perf_counter() - start, len(automaton.states)


def time_spin(formula, spin: str) -> tuple[float, int]:
    start = time.perf_counter()
    completed = subprocess.run([spin, "-f", to_spin(formula)], capture_output=True, text=True,
                               check=True, timeout=120)
    elapsed = time.perf_counter() - start
    return elapsed, spin_state_count(parse_never_claim(completed.stdout))


def time_big_formula() -> tuple[float, float, int]:
    """Median over repeats of (parse + translate) and of translate alone, and the size."""
    totals, translations = [], []
    states = 0
    for _ in range(BIG_REPEATS):
        start = time.perf_counter()
        formula = parse(BIG_FORMULA)
        parsed = time.perf_counter()
        states = len(translate(formula).states)
        done = time.perf_counter()
        totals.append(done - start)
        translations.append(done - parsed)
    return statistics.median(totals), statistics.median(translations), states


def time_guard_holds(calls: int = 200_000) -> float:
    """Seconds per ``Guard.holds`` call on the 501-literal guard of the big formula."""
    automaton = translate(BIG_FORMULA)
    guard = max((e.guard for e in automaton.edges), key=lambda g: len(g.propositions))
    letter = {"goal", "c7x", "sidewalk"}
    start = time.perf_counter()
    for _ in range(calls):
        guard.holds(letter)
    return (time.perf_counter() - start) / calls


def ms(seconds: float) -> str:
    return f"{seconds * 1000:.2f} ms"


def main() -> int:
    spin = spin_path()
    formulas = [f for f in corpus() if spin_comparable(f)]
    rcr_times, rcr_states, spin_times, spin_states = [], [], [], []
    for formula in formulas:
        elapsed, states = time_rcr(formula)
        rcr_times.append(elapsed)
        rcr_states.append(states)
        elapsed, states = time_spin(formula, spin)
        spin_times.append(elapsed)
        spin_states.append(states)
    ratios = [ours / theirs for ours, theirs in zip(rcr_states, spin_states, strict=True)]
    big_total, big_translate, big_states = time_big_formula()
    smaller = sum(r < 1 for r in ratios)
    equal = sum(r == 1 for r in ratios)
    bigger = sum(r > 1 for r in ratios)

    print(f"### LTL -> Büchi translation ({len(formulas)} corpus formulas)\n")
    print("| | rcr-sumo | spin -f |")
    print("|---|---:|---:|")
    print(f"| total time | {ms(sum(rcr_times))} | {ms(sum(spin_times))} |")
    print(f"| median time | {ms(statistics.median(rcr_times))} "
          f"| {ms(statistics.median(spin_times))} |")
    print(f"| p95 time | {ms(percentile(rcr_times, 0.95))} | {ms(percentile(spin_times, 0.95))} |")
    print(f"| total states | {sum(rcr_states)} | {sum(spin_states)} |")
    print(f"| median states | {statistics.median(rcr_states)} "
          f"| {statistics.median(spin_states)} |")
    print(f"| max states | {max(rcr_states)} | {max(spin_states)} |")
    print()
    print("| state-count ratio rcr-sumo / spin | value |")
    print("|---|---:|")
    print(f"| median | {statistics.median(ratios):.3f} |")
    print(f"| mean | {statistics.mean(ratios):.3f} |")
    print(f"| max | {max(ratios):.3f} |")
    print(f"| formulas smaller / equal / bigger | {smaller} / {equal} / {bigger} |")
    print(f"| total-time ratio | {sum(rcr_times) / sum(spin_times):.3f} |")
    print()
    print("| `F goal & G(!c1 & ... & !c500)` | value |")
    print("|---|---:|")
    print(f"| parse + translate (median of {BIG_REPEATS}) | {ms(big_total)} |")
    print(f"| translate only | {ms(big_translate)} |")
    print(f"| states | {big_states} |")
    print(f"| `Guard.holds` on its 501-literal guard | {time_guard_holds() * 1e9:.0f} ns/call |")
    print()
    print("Spin's times are process wall times (start-up included); rcr-sumo's exclude "
          "parsing except in the last table. Spin cannot be compared on the 500-proposition "
          "formula: it truncates guards longer than about 4000 characters.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
