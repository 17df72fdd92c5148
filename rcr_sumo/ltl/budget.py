"""How big and how slow one LTL translation may get: the budget and the meter spending it.

Some formulas have no small automaton at all: ``F p1 & ... & F pn`` needs 2^n states in any
Büchi automaton (after reading a subset S of the p_i, different S must lead to different
states, or a run could skip an eventuality) and ours has 3^n edges. Every translation
therefore runs under a :class:`TranslationBudget` (states, transitions, seconds) and stops
with an LtlError naming the budget as soon as it is exceeded.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from rcr_sumo.errors import LtlError


@dataclass(frozen=True)
class TranslationBudget:
    """How big and how slow a translation may get before it is refused with an LtlError.

    The defaults let ``F p1 & ... & F p11`` through (2048 states, 177147 transitions, a few
    seconds) and refuse bigger automata within seconds and a few hundred MB, before memory
    runs short; navigation tasks need a handful of states, and a user who wants more asks
    for it (``rcr-sumo ltl2ba --max-transitions``). ``max_states`` bounds the states at
    every stage (generalized, degeneralized), ``max_transitions`` the transitions of the
    generalized automaton (counted as they are generated, before pruning; a conjunction of
    independent obligations is refused before its product is built), ``max_seconds`` the
    wall-clock time of the whole translation (the net for whatever the sizes miss).
    """

    max_states: int = 20_000
    max_transitions: int = 200_000
    max_seconds: float = 30.0

    def __post_init__(self) -> None:
        for name in ("max_states", "max_transitions"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise LtlError(f"translation budget {name} must be a positive integer, "
                               f"got {value!r}")
        seconds = self.max_seconds
        if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) \
                or not math.isfinite(seconds) or seconds <= 0:
            raise LtlError(f"translation budget max_seconds must be a positive number, "
                           f"got {seconds!r}")


DEFAULT_BUDGET = TranslationBudget()


class Meter:
    """One translation's spending against its budget; raises LtlError when over."""

    def __init__(self, budget: TranslationBudget) -> None:
        self.budget = budget
        self._deadline = time.monotonic() + budget.max_seconds
        self._transitions = 0

    def check_time(self) -> None:
        if time.monotonic() > self._deadline:
            raise LtlError(f"formula too hard to translate: over the time budget of "
                           f"{self.budget.max_seconds:g} s (max_seconds)")

    def check_states(self, count: int) -> None:
        if count > self.budget.max_states:
            raise LtlError(f"formula too large to translate: its automaton exceeds the budget "
                           f"of {self.budget.max_states} states (max_states)")

    def check_transitions(self, count: int) -> None:
        if count > self.budget.max_transitions:
            raise LtlError(f"formula too large to translate: its automaton exceeds the budget "
                           f"of {self.budget.max_transitions} transitions (max_transitions)")

    @property
    def transitions(self) -> int:
        """Transitions of the generalized automaton's finished states so far."""
        return self._transitions

    def add_transitions(self, count: int) -> None:
        self._transitions += count
        self.check_transitions(self._transitions)
