"""Step 3 of the translation: the generalized Büchi automaton (GBA) with transition acceptance.

Its states are sets of VWAA states (a conjunction of obligations), one acceptance set per
``U`` sub-formula. A transition with a stronger guard, more obligations and fewer acceptance
marks than another one from the same state adds no word and is pruned; bisimilar states
are merged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rcr_sumo.ltl.bitsets import BitNames, MinimalSets
from rcr_sumo.ltl.budget import Meter
from rcr_sumo.ltl.guards import TOP, Cube
from rcr_sumo.ltl.syntax import Formula
from rcr_sumo.ltl.vwaa import VTransition, Vwaa, product, prune_vwaa, vwaa_order

# A GBA transition: (guard cube, successor GBA state, acceptance marks).
GTransition = tuple[Cube, int, frozenset[int]]


@dataclass
class Gba:
    """States 0..n-1 (0 initial); transitions per state; ``marks`` acceptance sets."""

    transitions: list[list[GTransition]]
    marks: int


def _until_subformulas(formula: Formula) -> list[Formula]:
    found: dict[Formula, None] = {}
    stack = [formula]
    while stack:
        current = stack.pop()
        if current.op == "U":
            found[current] = None
        stack.extend(current.args)
    return sorted(found, key=str)


def build_gba(formula: Formula, meter: Meter) -> Gba:
    vwaa = Vwaa(meter)
    untils = _until_subformulas(formula)
    # Per U sub-formula, the transitions of delta(a U b) that fulfil it now (drop it).
    fulfilling = {
        until: [(guard, fulfil) for guard, fulfil in vwaa.delta(until) if until not in fulfil]
        for until in untils
    }
    until_index = {until: i for i, until in enumerate(untils)}
    all_marks = frozenset(range(len(untils)))
    states: dict[frozenset[Formula], int] = {frozenset((formula,)): 0}
    order: list[frozenset[Formula]] = [frozenset((formula,))]
    transitions: list[list[GTransition]] = []
    position = 0
    while position < len(order):
        meter.check_time()
        obligations = order[position]
        position += 1
        outgoing = []
        for cube, targets in _state_transitions(obligations, vwaa, meter):
            # Every acceptance set but those of the U obligations that stay unfulfilled.
            unfulfilled = [
                until_index[f] for f in targets
                if f in until_index and not _fulfils(cube, targets, fulfilling[f])
            ]
            marks = all_marks.difference(unfulfilled) if unfulfilled else all_marks
            known = states.get(targets)
            if known is None:
                meter.check_states(len(order) + 1)
                states[targets] = len(order)
                order.append(targets)
            else:
                targets = order[known]  # the stored set itself: later lookups match by identity
            outgoing.append((cube, targets, marks))
        kept = _order_gba_transitions(outgoing)
        meter.add_transitions(len(kept))
        transitions.append(kept)
    numbered = [
        [(cube, states[targets], marks) for cube, targets, marks in outgoing]
        for outgoing in transitions
    ]
    return Gba(numbered, len(untils))


def _state_transitions(obligations: frozenset[Formula], vwaa: Vwaa,
                       meter: Meter) -> tuple[VTransition, ...]:
    """The pruned conjunction of the obligations' transitions.

    When no two obligations share a proposition or a successor (``F goal & F p1 & G !c``),
    no product transition can imply another: pruning would keep them all, at a cost
    quadratic-ish in their 2^k number, so it is skipped (the order is the pruning's).
    """
    ordered = sorted(obligations, key=str)
    deltas = [vwaa.delta(obligation) for obligation in ordered]
    independent = vwaa.independent(ordered)
    if independent:  # the product then has exactly this size: refuse before building it
        meter.check_transitions(meter.transitions + math.prod(len(d) for d in deltas))
    combined: list[VTransition] = [(TOP, frozenset())]
    for delta in deltas:
        combined = product(combined, delta, meter)
    if independent:
        return tuple(sorted(set(combined), key=vwaa_order))
    return prune_vwaa(combined, vwaa.names)


def _fulfils(cube: Cube, targets: frozenset, fulfilling: list[VTransition]) -> bool:
    """Acceptance set of ``a U b`` kept although it stays: it is also fulfilled right now."""
    for guard, fulfil in fulfilling:  # a plain loop: this runs once per transition and U
        if guard.pos <= cube.pos and guard.neg <= cube.neg and fulfil <= targets:
            return True
    return False


def _order_gba_transitions(outgoing: list) -> list:
    """Fewest obligations first, then most marks (the order the later steps expect).

    No transition here dominates another (weaker guard, fewer obligations and more marks):
    they come out of ``prune_vwaa``, which already keeps only the transitions that no
    other one has a weaker guard and fewer obligations than.
    """
    return sorted(set(outgoing), key=lambda t: (len(t[1]), -len(t[2])))


def simplify_gba(gba: Gba, meter: Meter) -> Gba:
    """Drop trivial acceptance sets, then merge bisimilar states."""
    gba = _drop_trivial_marks(gba)
    count = len(gba.transitions)
    block = [0] * count
    while True:
        meter.check_time()
        signatures: dict[tuple, int] = {}
        new_block = []
        for state in range(count):
            signature = (block[state], frozenset(
                (cube, block[target], marks) for cube, target, marks in gba.transitions[state]
            ))
            new_block.append(signatures.setdefault(signature, len(signatures)))
        if len(signatures) == len(set(block)) or len(signatures) == count:
            break  # stable, or every state alone in its block (nothing left to split)
        block = new_block
    block = new_block
    # Renumber so that the initial state's block is 0.
    remap: dict[int, int] = {}
    for b in [block[0], *block]:
        remap.setdefault(b, len(remap))
    merged: list[list[GTransition] | None] = [None] * len(remap)
    names = BitNames()  # not the construction's: the marks were renumbered
    for state in range(count):
        new_state = remap[block[state]]
        if merged[new_state] is None:
            merged[new_state] = _prune_merged(
                [(c, remap[block[t]], m) for c, t, m in gba.transitions[state]], gba.marks, names
            )
    return Gba([m or [] for m in merged], gba.marks)


def _prune_merged(outgoing: list[GTransition], mark_count: int,
                  names: BitNames) -> list[GTransition]:
    """Drop a transition with a stronger guard and fewer marks to the same target."""
    unique = sorted(set(outgoing), key=lambda t: -len(t[2]))
    if len({target for _, target, _ in unique}) == len(unique):
        return unique  # one transition per target: none can dominate another
    minimal_by_target: dict[int, MinimalSets] = {}
    kept: list[GTransition] = []
    for cube, target, marks in unique:
        mask = names.cube_mask(cube) | names.lacking_mask(marks, mark_count)
        minimal = minimal_by_target.setdefault(target, MinimalSets())
        if not minimal.has_subset_of(mask):
            minimal.add(mask)
            kept.append((cube, target, marks))
    return kept


def _drop_trivial_marks(gba: Gba) -> Gba:
    """An acceptance set containing every transition constrains nothing; equal ones merge."""
    all_transitions = [t for outgoing in gba.transitions for t in outgoing]
    holders: list[list[int]] = [[] for _ in range(gba.marks)]
    for i, (_cube, _target, marks) in enumerate(all_transitions):
        for mark in marks:
            holders[mark].append(i)
    members: dict[tuple[int, ...], int] = {}
    for mark in range(gba.marks):
        if len(holders[mark]) < len(all_transitions):
            members.setdefault(tuple(holders[mark]), mark)
    renumber = {mark: i for i, mark in enumerate(sorted(members.values()))}
    if all(renumber.get(mark) == mark for mark in range(gba.marks)):
        return gba  # every acceptance set matters, numbered as before
    renumbered: dict[frozenset[int], frozenset[int]] = {}
    for marks in {marks for _, _, marks in all_transitions}:
        renumbered[marks] = frozenset(renumber[m] for m in marks if m in renumber)
    transitions = [[(c, t, renumbered[marks]) for c, t, marks in out] for out in gba.transitions]
    return Gba(transitions, len(renumber))
