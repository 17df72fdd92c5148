"""Steps 4 and 5 of the translation: degeneralisation and simplification.

The generalized automaton is degeneralised with a counter into a state-based Büchi
automaton, which is then simplified until nothing changes: merge parallel edges, drop
unreachable and dead states (no accepting cycle reachable), merge bisimilar states (same
acceptance, same edges up to merging) and transient states into their twins.
"""

from __future__ import annotations

from collections.abc import Hashable
from dataclasses import dataclass

from rcr_sumo.ltl.budget import Meter
from rcr_sumo.ltl.gba import Gba
from rcr_sumo.ltl.graphs import cyclic_components, reachable_from
from rcr_sumo.ltl.guards import Cube, Guard


@dataclass
class RawBa:
    """Büchi automaton under construction: edges as {(source, target): [cubes]}."""

    initial: Hashable
    accepting: set
    edges: dict[tuple, list[Cube]]


def degeneralize(gba: Gba, meter: Meter) -> RawBa:
    """States (q, level): level counts acceptance sets seen in order; level == marks accepts."""
    marks = gba.marks
    start = (0, 0)
    seen = {start}
    stack = [start]
    edges: dict[tuple, list[Cube]] = {}
    while stack:
        state, level = node = stack.pop()
        base = 0 if level == marks else level
        for cube, target, transition_marks in gba.transitions[state]:
            reached = base
            while reached < marks and reached in transition_marks:
                reached += 1
            successor = (target, reached)
            edges.setdefault((node, successor), []).append(cube)
            if successor not in seen:
                seen.add(successor)
                stack.append(successor)
        meter.check_states(len(seen))
        meter.check_time()
    accepting = {node for node in seen if node[1] == marks}
    return RawBa(start, accepting, edges)


def simplify_ba(raw: RawBa, meter: Meter) -> tuple[Hashable, list, set, dict[tuple, Guard]]:
    """Merge parallel edges, drop unreachable/dead states, merge bisimilar states."""
    guards = {key: Guard.of(cubes) for key, cubes in raw.edges.items()}
    guards = {key: g for key, g in guards.items() if not g.is_false}
    initial, accepting = raw.initial, set(raw.accepting)
    while True:
        meter.check_time()
        before = len(guards)
        states, accepting, guards = _prune_states(initial, accepting, guards)
        states, initial, accepting, guards = _merge_bisimilar(states, initial, accepting, guards,
                                                              meter)
        states, initial, accepting, guards = _merge_transient(states, initial, accepting, guards)
        if len(guards) == before and len(states) == len(_states_of(initial, guards)):
            return initial, states, accepting, guards


def _states_of(initial: Hashable, guards: dict[tuple, Guard]) -> set:
    return {initial} | {s for s, _ in guards} | {t for _, t in guards}


def _successor_map(guards: dict[tuple, Guard]) -> dict:
    successors: dict = {}
    for source, target in guards:
        successors.setdefault(source, []).append(target)
    return successors


def _prune_states(initial, accepting: set, guards: dict) -> tuple[list, set, dict]:
    """Keep states reachable from ``initial`` that can reach an accepting cycle."""
    successors = _successor_map(guards)

    def succ(node):
        return successors.get(node, ())

    reachable = reachable_from([initial], succ)
    good_components = [
        c for c in cyclic_components(reachable, succ) if any(n in accepting for n in c)
    ]
    predecessors: dict = {}
    for source, target in guards:
        predecessors.setdefault(target, []).append(source)
    alive = set(reachable_from([n for c in good_components for n in c],
                           lambda n: predecessors.get(n, ())))
    reachable_set = set(reachable)
    keep = [n for n in reachable if n in alive]
    if initial not in alive:
        keep = [initial]  # empty language: a lone initial state without edges
    kept = set(keep) & reachable_set & alive
    return (keep, accepting & kept,
            {(s, t): g for (s, t), g in guards.items() if s in kept and t in kept})


def _merge_bisimilar(states: list, initial, accepting: set, guards: dict, meter: Meter):
    """Partition refinement: same acceptance, same guard into each block."""
    block = {state: int(state in accepting) for state in states}
    outgoing: dict = {state: [] for state in states}
    for (source, target), guard in guards.items():
        outgoing[source].append((target, guard))
    while True:
        meter.check_time()
        signatures: dict = {}
        new_block = {}
        for state in states:
            per_block: dict[int, list[Guard]] = {}
            for target, guard in outgoing[state]:
                per_block.setdefault(block[target], []).append(guard)
            signature = (block[state], frozenset(
                # One guard into a block is already simplified; only several need joining.
                (b, gs[0] if len(gs) == 1 else Guard.of(c for g in gs for c in g.cubes))
                for b, gs in per_block.items()
            ))
            new_block[state] = signatures.setdefault(signature, len(signatures))
        if len(signatures) == len(set(block.values())):
            break
        block = new_block
        if len(signatures) == len(states):
            break  # every state alone in its block: nothing left to split
    if len(set(block.values())) == len(states):
        return states, initial, accepting, guards  # no two states alike: nothing to merge
    representative: dict[int, Hashable] = {}
    for state in states:
        representative.setdefault(block[state], state)
    rep = {state: representative[block[state]] for state in states}
    return _quotient(states, initial, accepting, guards, rep)


def _merge_transient(states: list, initial, accepting: set, guards: dict):
    """Merge a state on no cycle into a state with the very same outgoing edges.

    A run visits a transient state at most once, so its acceptance does not matter; with
    the same edges it has the same future as the other state (``G(a -> F b)``'s initial
    state equals its accepting copy).
    """
    successors = _successor_map(guards)
    cyclic = {n for c in cyclic_components(states, lambda n: successors.get(n, ()))
              for n in c}
    if len(cyclic) == len(states):
        return states, initial, accepting, guards  # no transient state
    outgoing: dict = {state: set() for state in states}
    for (source, target), guard in guards.items():
        outgoing[source].add((target, guard))
    by_edges: dict[frozenset, Hashable] = {}
    for state in states:
        if state in cyclic:
            by_edges.setdefault(frozenset(outgoing[state]), state)
    rep = {}
    for state in states:
        twin = by_edges.get(frozenset(outgoing[state]))
        rep[state] = twin if state not in cyclic and twin is not None else state
    if all(rep[s] == s for s in states):
        return states, initial, accepting, guards
    return _quotient(states, initial, accepting, guards, rep)


def _quotient(states: list, initial, accepting: set, guards: dict, rep: dict):
    """The automaton with every state replaced by its representative ``rep[state]``.

    A merged state's edges are its representative's (the merges above only join states
    with the same future); edges of two merged states into one target get their guards
    joined.
    """
    joined: dict[tuple, list[Cube]] = {}
    for (source, target), guard in guards.items():
        if rep[source] == source:
            joined.setdefault((source, rep[target]), []).extend(guard.cubes)
    new_guards = {key: Guard.of(cubes) for key, cubes in joined.items()}
    new_states = [s for s in states if rep[s] == s]
    return new_states, rep[initial], {s for s in accepting if rep[s] == s}, new_guards
