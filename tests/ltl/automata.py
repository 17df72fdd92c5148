"""A deliberately plain Büchi automaton for the tests, and its lasso acceptance check.

Automata rebuilt from Spin's never claims and from our HOA text end up here, and so does
a copy of every automaton under test, so that acceptance is decided by code that shares
nothing with ``rcr_sumo.ltl``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

Letter = frozenset[str]


@dataclass
class PlainBuchi:
    initial: object
    accepting: set = field(default_factory=set)
    # (source, predicate on letters, target)
    edges: list[tuple[object, Callable[[Letter], bool], object]] = field(default_factory=list)

    def states(self) -> set:
        return {self.initial} | {s for s, _, _ in self.edges} | {t for _, _, t in self.edges}

    def reachable_states(self) -> set:
        seen = {self.initial}
        frontier = [self.initial]
        while frontier:
            state = frontier.pop()
            for source, _, target in self.edges:
                if source == state and target not in seen:
                    seen.add(target)
                    frontier.append(target)
        return seen


def plain_accepts(automaton: PlainBuchi, prefix: Sequence[Letter], cycle: Sequence[Letter]) -> bool:
    """Accepted iff some reachable accepting product node lies on a cycle (naive search)."""
    letters = list(prefix) + list(cycle)
    loop_start = len(prefix)

    def successors(node):
        state, position = node
        after = position + 1 if position + 1 < len(letters) else loop_start
        return [(target, after) for source, predicate, target in automaton.edges
                if source == state and predicate(letters[position])]

    def reach(starts):
        seen = set(starts)
        frontier = list(starts)
        while frontier:
            for nxt in successors(frontier.pop()):
                if nxt not in seen:
                    seen.add(nxt)
                    frontier.append(nxt)
        return seen

    reachable = reach([(automaton.initial, 0)])
    for node in reachable:
        if node[0] in automaton.accepting and node in reach(successors(node)):
            return True
    return False


def from_rcr(ba) -> PlainBuchi:
    """Copy an rcr_sumo BuchiAutomaton, keeping only guard evaluation."""
    return PlainBuchi(
        ba.initial, set(ba.accepting), [(e.source, e.guard.holds, e.target) for e in ba.edges]
    )
