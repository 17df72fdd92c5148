"""LTL -> state-based Büchi automaton, in the manner of Gastin & Oddoux (LTL2BA).

Pipeline (each step keeps the language):

1. negation normal form (:mod:`rcr_sumo.ltl.normal`);
2. very weak alternating automaton (VWAA): its states are sub-formulas, its transitions
   ``delta(f)`` are pairs (cube, set of successor sub-formulas) in disjunctive normal form;
   ``U`` sub-formulas are the co-Büchi ("must leave") states;
3. generalized Büchi automaton (GBA) with transition acceptance: its states are sets of
   VWAA states (a conjunction of obligations), one acceptance set per ``U`` sub-formula;
4. degeneralisation with a counter into a state-based Büchi automaton;
5. simplification: merge parallel edges, drop unreachable and dead states (no accepting
   cycle reachable), merge bisimilar states (same acceptance, same edges up to merging),
   repeated until nothing changes.

Dominated transitions are pruned at steps 2 and 3: a transition with a stronger guard, more
obligations and fewer acceptance marks than another one from the same state adds no word.

Some formulas have no small automaton at all: ``F p1 & ... & F pn`` needs 2^n states in any
Büchi automaton (after reading a subset S of the p_i, different S must lead to different
states, or a run could skip an eventuality) and ours has 3^n edges. Every translation
therefore runs under a :class:`TranslationBudget` (states, transitions, seconds) and stops
with an LtlError naming the budget as soon as it is exceeded.
"""

from __future__ import annotations

import gc
import math
import time
from collections.abc import Callable, Hashable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from functools import lru_cache

from rcr_sumo.errors import LtlError
from rcr_sumo.ltl.guards import TOP, Cube, Guard, cube_and, literal_cube
from rcr_sumo.ltl.normal import to_nnf
from rcr_sumo.ltl.syntax import Formula, parse

# A VWAA transition: (guard cube, successor obligations).
VTransition = tuple[Cube, frozenset[Formula]]
# A GBA transition: (guard cube, successor GBA state, acceptance marks).
GTransition = tuple[Cube, int, frozenset[int]]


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


class _Meter:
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


@dataclass(frozen=True)
class Edge:
    """``source --guard--> target``: readable from a letter satisfying ``guard``."""

    source: int
    guard: Guard
    target: int


@dataclass(frozen=True)
class BuchiAutomaton:
    """A state-based Büchi automaton over letters = sets of true propositions.

    A word is accepted iff some run from ``initial`` visits ``accepting`` states infinitely
    often; an edge is taken on a letter that satisfies its guard.
    """

    initial: int
    states: tuple[int, ...]
    accepting: frozenset[int]
    edges: tuple[Edge, ...]
    propositions: frozenset[str]
    formula: Formula | None = None
    _by_source: dict[int, tuple[Edge, ...]] = field(
        default=None, repr=False, compare=False, hash=False  # type: ignore[assignment]
    )

    def __post_init__(self) -> None:
        grouped: dict[int, list[Edge]] = {state: [] for state in self.states}
        for edge in self.edges:
            grouped[edge.source].append(edge)
        object.__setattr__(self, "_by_source", {s: tuple(e) for s, e in grouped.items()})

    def edges_from(self, state: int) -> tuple[Edge, ...]:
        """Outgoing edges of ``state`` (precomputed; cheap to call in a search loop)."""
        return self._by_source[state]

    def successors(self, state: int, true_props: Iterable[str]) -> tuple[int, ...]:
        """States reachable from ``state`` by reading the letter ``true_props``."""
        letter = true_props if isinstance(true_props, (set, frozenset)) else frozenset(true_props)
        return tuple(e.target for e in self._by_source[state] if e.guard.holds(letter))

    def accepts_lasso(
        self, prefix: Sequence[Iterable[str]], cycle: Sequence[Iterable[str]]
    ) -> bool:
        """Is the ultimately periodic word ``prefix · cycle^ω`` accepted?

        Searches the product of the automaton with the lasso's positions for a reachable
        cycle through an accepting state.
        """
        if not cycle:
            raise ValueError("the cycle of a lasso word must not be empty")
        letters = [frozenset(letter) for letter in (*prefix, *cycle)]
        loop_start = len(prefix)

        def next_position(position: int) -> int:
            return position + 1 if position + 1 < len(letters) else loop_start

        def successors(node: tuple[int, int]) -> list[tuple[int, int]]:
            state, position = node
            after = next_position(position)
            return [(target, after) for target in self.successors(state, letters[position])]

        reachable = _reachable([(self.initial, 0)], successors)
        return _has_accepting_cycle(reachable, successors, lambda n: n[0] in self.accepting)

    def to_hoa(self) -> str:
        """The automaton in Hanoi Omega-Automata format v1, state-based Büchi acceptance."""
        names = sorted(self.propositions)
        index = {name: i for i, name in enumerate(names)}
        title = str(self.formula) if self.formula is not None else "automaton"
        lines = [
            "HOA: v1",
            f"name: {_hoa_string(title)}",
            f"States: {len(self.states)}",
            f"Start: {self.initial}",
            " ".join([f"AP: {len(names)}", *(_hoa_string(n) for n in names)]),
            "acc-name: Buchi",
            "Acceptance: 1 Inf(0)",
            "properties: trans-labels explicit-labels state-acc",
            "--BODY--",
        ]
        for state in self.states:
            mark = " {0}" if state in self.accepting else ""
            lines.append(f"State: {state}{mark}")
            lines.extend(f"[{e.guard.to_hoa(index)}] {e.target}" for e in self.edges_from(state))
        lines.append("--END--")
        return "\n".join(lines) + "\n"

    def to_dot(self) -> str:
        """Graphviz text: accepting states drawn as double circles."""
        title = str(self.formula) if self.formula is not None else "automaton"
        lines = [
            "digraph buchi {",
            "  rankdir=LR;",
            f"  label={_dot_string(title)};",
            '  init [shape=point, label=""];',
        ]
        for state in self.states:
            shape = "doublecircle" if state in self.accepting else "circle"
            lines.append(f'  {state} [shape={shape}, label="{state}"];')
        lines.append(f"  init -> {self.initial};")
        for e in self.edges:
            lines.append(f"  {e.source} -> {e.target} [label={_dot_string(str(e.guard))}];")
        lines.append("}")
        return "\n".join(lines) + "\n"


def _hoa_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _dot_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


# ---------------------------------------------------------------------------------------
# Graph helpers (iterative: automata of big formulas must not hit the recursion limit)


def _reachable(starts: Iterable[Hashable], successors: Callable) -> list:
    seen = dict.fromkeys(starts)
    stack = list(seen)
    while stack:
        for nxt in successors(stack.pop()):
            if nxt not in seen:
                seen[nxt] = None
                stack.append(nxt)
    return list(seen)


def strongly_connected_components(nodes: Iterable, successors: Callable) -> list[list]:
    """Tarjan's algorithm, iterative. ``successors(n)`` may only yield nodes in ``nodes``."""
    index: dict = {}
    low: dict = {}
    on_stack: set = set()
    stack: list = []
    components: list[list] = []
    counter = 0
    for root in nodes:
        if root in index:
            continue
        work = [(root, iter(successors(root)))]
        index[root] = low[root] = counter
        counter += 1
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            advanced = False
            for child in children:
                if child not in index:
                    index[child] = low[child] = counter
                    counter += 1
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(successors(child))))
                    advanced = True
                    break
                if child in on_stack:
                    low[node] = min(low[node], index[child])
            if advanced:
                continue
            work.pop()
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                components.append(component)
    return components


def _cyclic_components(nodes: list, successors: Callable) -> list[list]:
    """Components that contain a cycle (more than one node, or a self-loop)."""
    return [
        component
        for component in strongly_connected_components(nodes, successors)
        if len(component) > 1 or component[0] in successors(component[0])
    ]


def _has_accepting_cycle(nodes: list, successors: Callable, accepting: Callable) -> bool:
    return any(
        any(accepting(node) for node in component)
        for component in _cyclic_components(nodes, successors)
    )


# ---------------------------------------------------------------------------------------
# Step 2: very weak alternating automaton


def _product(first: Iterable[VTransition], second: Iterable[VTransition],
             meter: _Meter) -> list[VTransition]:
    """Conjunction of two transition sets: both guards hold, both obligations follow."""
    result = []
    second = list(second)
    for cube_a, targets_a in first:
        for cube_b, targets_b in second:
            cube = cube_and(cube_a, cube_b)
            if cube is not None:
                result.append((cube, targets_a | targets_b))
        meter.check_transitions(meter.transitions + len(result))
    return result


class _MinimalSets:
    """Bit sets none of which contains another, with a fast "does a member fit inside x?".

    Up to ``SCAN_LIMIT`` members the question is a scan. Past it, an index answers:
    ``_holders[bit]`` has bit i set when member i contains ``bit``; a member is a subset of
    x iff it holds none of the bits x lacks, so the question costs one OR per such bit
    instead of one comparison per member (pruning 2^k transitions stays near-linear).
    """

    SCAN_LIMIT = 32

    def __init__(self) -> None:
        self._masks: list[int] = []
        self._holders: dict[int, int] | None = None  # built once there are many members
        self._members = 0  # bit i set for every member i
        self._union = 0  # every bit some member holds

    def has_subset_of(self, mask: int) -> bool:
        if self._holders is None:
            return any(not member & ~mask for member in self._masks)
        missing = self._union & ~mask
        spoiled = 0
        while missing:
            bit = missing & -missing
            spoiled |= self._holders[bit]
            missing ^= bit
        return spoiled != self._members

    def add(self, mask: int) -> None:
        self._masks.append(mask)
        if self._holders is None and len(self._masks) > self.SCAN_LIMIT:
            self._holders = {}
            for earlier in self._masks[:-1]:
                self._index(earlier)
        if self._holders is not None:
            self._index(mask)

    def _index(self, mask: int) -> None:
        assert self._holders is not None
        member = self._members + 1  # the lowest unused member bit (members are 0..i-1)
        self._members |= member
        self._union |= mask
        rest = mask
        while rest:
            bit = rest & -rest
            self._holders[bit] = self._holders.get(bit, 0) | member
            rest ^= bit


class _BitNames:
    """Numbers literals, obligations and marks as bits, so that inclusion is ``a & ~b == 0``.

    One per translation; the masks of cubes and obligation sets are memoised because the
    same ones recur in thousands of transitions.
    """

    def __init__(self) -> None:
        self._bits: dict[Hashable, int] = {}
        self._cubes: dict[Cube, int] = {}
        self._sets: dict[frozenset, int] = {}

    def mask(self, items: Iterable[Hashable]) -> int:
        result = 0
        for item in items:
            bit = self._bits.get(item)
            if bit is None:
                bit = self._bits[item] = 1 << len(self._bits)
            result |= bit
        return result

    def cube_mask(self, cube: Cube) -> int:
        result = self._cubes.get(cube)
        if result is None:
            result = self._cubes[cube] = self.mask(("+", name) for name in cube.pos) | \
                self.mask(("-", name) for name in cube.neg)
        return result

    def set_mask(self, items: frozenset) -> int:
        result = self._sets.get(items)
        if result is None:
            result = self._sets[items] = self.mask(items)
        return result

    def lacking_mask(self, marks: frozenset[int], mark_count: int) -> int:
        """The bits of the marks not in ``marks`` (fewer marks: a bigger set)."""
        return self.set_mask(frozenset(("lacks", i) for i in range(mark_count) if i not in marks))


def _vwaa_order(transition: VTransition) -> tuple[int, int]:
    """Fewest obligations, then fewest literals first: a dominating transition comes first."""
    cube, targets = transition
    return len(targets), len(cube.pos) + len(cube.neg)


def _prune_vwaa(transitions: Iterable[VTransition], names: _BitNames) -> tuple[VTransition, ...]:
    """Drop transitions implied by another: stronger guard and more obligations."""
    unique = sorted(set(transitions), key=_vwaa_order)
    kept: list[VTransition] = []
    minimal = _MinimalSets()
    for cube, targets in unique:
        # (c, t) implies (cube, targets) iff c's literals and t are among theirs.
        mask = names.cube_mask(cube) | names.set_mask(targets)
        if not minimal.has_subset_of(mask):
            minimal.add(mask)
            kept.append((cube, targets))
    return tuple(kept)


class _Vwaa:
    """Transitions of the alternating automaton, computed on demand and memoised."""

    def __init__(self, meter: _Meter) -> None:
        self._meter = meter
        self.names = _BitNames()
        self._vocabulary: dict[Formula, int] = {}
        self._delta: dict[Formula, tuple[VTransition, ...]] = {}
        self._closure: dict[Formula, tuple[frozenset[Formula], ...]] = {}

    def delta(self, formula: Formula) -> tuple[VTransition, ...]:
        result = self._delta.get(formula)
        if result is None:
            result = _prune_vwaa(self._delta_uncached(formula), self.names)
            self._delta[formula] = result
        return result

    def _delta_uncached(self, formula: Formula) -> list[VTransition]:
        op, args = formula.op, formula.args
        nothing: frozenset[Formula] = frozenset()
        if op == "true":
            return [(TOP, nothing)]
        if op == "false":
            return []
        if op == "ap":
            return [(literal_cube(formula.name, True), nothing)]
        if op == "!":
            return [(literal_cube(args[0].name, False), nothing)]
        if op == "&":
            return self._conjunction(args)
        if op == "|":
            return [t for arg in args for t in self.delta(arg)]
        if op == "X":
            return [(TOP, targets) for targets in self.closure(args[0])]
        stay = [(TOP, frozenset((formula,)))]
        if op == "U":  # b now, or a now and a U b next
            return [*self.delta(args[1]), *_product(self.delta(args[0]), stay, self._meter)]
        if op == "R":  # b now, and (a now or a R b next)
            return _product(self.delta(args[1]), [*self.delta(args[0]), *stay], self._meter)
        raise AssertionError(f"not in negation normal form: {op}")

    def _conjunction(self, args: Sequence[Formula]) -> list[VTransition]:
        # A conjunction of literals is one cube; building it directly keeps
        # G(!c1 & ... & !c500) linear instead of quadratic.
        literals = [a for a in args if a.is_literal]
        pos = frozenset(a.name for a in literals if a.op == "ap")
        negs = frozenset(a.args[0].name for a in literals if a.op == "!")
        if not pos.isdisjoint(negs):
            return []
        result: list[VTransition] = [(Cube(pos, negs), frozenset())]
        others = [arg for arg in args if not arg.is_literal]
        deltas = [self.delta(arg) for arg in others]
        literal_names = self.names.mask(("name", n) for n in pos | negs)
        if self.independent(others) and not literal_names & self.vocabulary_of(others):
            # The product then has exactly this size (F p1 & ... & F p20: 2^20): refuse early.
            self._meter.check_transitions(self._meter.transitions
                                          + math.prod(len(d) for d in deltas))
        for delta in deltas:
            result = _product(result, delta, self._meter)
        return result

    def vocabulary(self, formula: Formula) -> int:
        """Bits of the propositions and successors in ``delta(formula)``."""
        result = self._vocabulary.get(formula)
        if result is None:
            result = 0
            for cube, targets in self.delta(formula):
                result |= self.names.mask(("name", n) for n in cube.pos | cube.neg)
                result |= self.names.set_mask(targets)
            self._vocabulary[formula] = result
        return result

    def vocabulary_of(self, formulas: Iterable[Formula]) -> int:
        result = 0
        for formula in formulas:
            result |= self.vocabulary(formula)
        return result

    def independent(self, formulas: Iterable[Formula]) -> bool:
        """No two of ``formulas`` share a proposition or a successor in their transitions."""
        seen = 0
        for formula in formulas:
            vocabulary = self.vocabulary(formula)
            if seen & vocabulary:
                return False
            seen |= vocabulary
        return True

    def closure(self, formula: Formula) -> tuple[frozenset[Formula], ...]:
        """The formula as a disjunction of obligation sets (``[[f]]`` in the paper)."""
        result = self._closure.get(formula)
        if result is None:
            result = self._closure_uncached(formula)
            self._closure[formula] = result
        return result

    def _closure_uncached(self, formula: Formula) -> tuple[frozenset[Formula], ...]:
        op = formula.op
        if op == "true":
            return (frozenset(),)
        if op == "false":
            return ()
        if op == "|":
            options = [s for arg in formula.args for s in self.closure(arg)]
        elif op == "&":
            options = [frozenset()]
            for arg in formula.args:
                options = [a | b for a in options for b in self.closure(arg)]
        else:
            return (frozenset((formula,)),)
        # A set containing another one is a stronger obligation: redundant in a disjunction.
        unique = sorted(set(options), key=len)
        kept: list[frozenset[Formula]] = []
        for option in unique:
            if not any(k <= option for k in kept):
                kept.append(option)
        return tuple(kept)


# ---------------------------------------------------------------------------------------
# Step 3: generalized Büchi automaton


@dataclass
class _Gba:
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


def _build_gba(formula: Formula, meter: _Meter) -> _Gba:
    vwaa = _Vwaa(meter)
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
    return _Gba(numbered, len(untils))


def _state_transitions(obligations: frozenset[Formula], vwaa: _Vwaa,
                       meter: _Meter) -> tuple[VTransition, ...]:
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
        combined = _product(combined, delta, meter)
    if independent:
        return tuple(sorted(set(combined), key=_vwaa_order))
    return _prune_vwaa(combined, vwaa.names)


def _fulfils(cube: Cube, targets: frozenset, fulfilling: list[VTransition]) -> bool:
    """Acceptance set of ``a U b`` kept although it stays: it is also fulfilled right now."""
    for guard, fulfil in fulfilling:  # a plain loop: this runs once per transition and U
        if guard.pos <= cube.pos and guard.neg <= cube.neg and fulfil <= targets:
            return True
    return False


def _order_gba_transitions(outgoing: list) -> list:
    """Fewest obligations first, then most marks (the order the later steps expect).

    No transition here dominates another (weaker guard, fewer obligations and more marks):
    they come out of ``_prune_vwaa``, which already keeps only the transitions that no
    other one has a weaker guard and fewer obligations than.
    """
    return sorted(set(outgoing), key=lambda t: (len(t[1]), -len(t[2])))


def _simplify_gba(gba: _Gba, meter: _Meter) -> _Gba:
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
    names = _BitNames()  # not the construction's: the marks were renumbered
    for state in range(count):
        new_state = remap[block[state]]
        if merged[new_state] is None:
            merged[new_state] = _prune_merged(
                [(c, remap[block[t]], m) for c, t, m in gba.transitions[state]], gba.marks, names
            )
    return _Gba([m or [] for m in merged], gba.marks)


def _prune_merged(outgoing: list[GTransition], mark_count: int,
                  names: _BitNames) -> list[GTransition]:
    """Drop a transition with a stronger guard and fewer marks to the same target."""
    unique = sorted(set(outgoing), key=lambda t: -len(t[2]))
    if len({target for _, target, _ in unique}) == len(unique):
        return unique  # one transition per target: none can dominate another
    minimal_by_target: dict[int, _MinimalSets] = {}
    kept: list[GTransition] = []
    for cube, target, marks in unique:
        mask = names.cube_mask(cube) | names.lacking_mask(marks, mark_count)
        minimal = minimal_by_target.setdefault(target, _MinimalSets())
        if not minimal.has_subset_of(mask):
            minimal.add(mask)
            kept.append((cube, target, marks))
    return kept


def _drop_trivial_marks(gba: _Gba) -> _Gba:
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
    return _Gba(transitions, len(renumber))


# ---------------------------------------------------------------------------------------
# Step 4: degeneralisation


@dataclass
class _RawBa:
    """Büchi automaton under construction: edges as {(source, target): [cubes]}."""

    initial: Hashable
    accepting: set
    edges: dict[tuple, list[Cube]]


def _degeneralize(gba: _Gba, meter: _Meter) -> _RawBa:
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
    return _RawBa(start, accepting, edges)


# ---------------------------------------------------------------------------------------
# Step 5: simplification of the Büchi automaton


def _simplify_ba(raw: _RawBa, meter: _Meter) -> tuple[Hashable, list, set, dict[tuple, Guard]]:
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

    reachable = _reachable([initial], succ)
    good_components = [
        c for c in _cyclic_components(reachable, succ) if any(n in accepting for n in c)
    ]
    predecessors: dict = {}
    for source, target in guards:
        predecessors.setdefault(target, []).append(source)
    alive = set(_reachable([n for c in good_components for n in c],
                           lambda n: predecessors.get(n, ())))
    reachable_set = set(reachable)
    keep = [n for n in reachable if n in alive]
    if initial not in alive:
        keep = [initial]  # empty language: a lone initial state without edges
    kept = set(keep) & reachable_set & alive
    return (keep, accepting & kept,
            {(s, t): g for (s, t), g in guards.items() if s in kept and t in kept})


def _merge_bisimilar(states: list, initial, accepting: set, guards: dict, meter: _Meter):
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
    merged: dict[tuple, list[Cube]] = {}
    for (source, target), guard in guards.items():
        if rep[source] == source:
            merged.setdefault((source, rep[target]), []).extend(guard.cubes)
    new_guards = {key: Guard.of(cubes) for key, cubes in merged.items()}
    new_states = [s for s in states if rep[s] == s]
    return new_states, rep[initial], {s for s in accepting if rep[s] == s}, new_guards


def _merge_transient(states: list, initial, accepting: set, guards: dict):
    """Merge a state on no cycle into a state with the very same outgoing edges.

    A run visits a transient state at most once, so its acceptance does not matter; with
    the same edges it has the same future as the other state (``G(a -> F b)``'s initial
    state equals its accepting copy).
    """
    successors = _successor_map(guards)
    cyclic = {n for c in _cyclic_components(states, lambda n: successors.get(n, ()))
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
    # Edges of two merged states into one target need their guards joined.
    joined: dict[tuple, list[Cube]] = {}
    for (source, target), guard in guards.items():
        if rep[source] == source:
            joined.setdefault((source, rep[target]), []).extend(guard.cubes)
    new_guards = {key: Guard.of(cubes) for key, cubes in joined.items()}
    new_states = [s for s in states if rep[s] == s]
    return new_states, rep[initial], {s for s in accepting if rep[s] == s}, new_guards


def _guard_key(guard: Guard) -> tuple:
    """A cheap total order on guards, for a deterministic state numbering."""
    return tuple((len(c.pos) + len(c.neg), sorted(c.pos), sorted(c.neg)) for c in guard.cubes)


def _number_states(initial, accepting: set, guards: dict) -> tuple:
    """Breadth-first numbering from the initial state (0), edges in a stable order."""
    successors: dict = {}
    for (source, target), guard in guards.items():
        successors.setdefault(source, []).append((target, guard))
    keys: dict[Guard, tuple] = {}

    def key_of(target_guard: tuple) -> tuple:
        guard = target_guard[1]
        key = keys.get(guard)
        if key is None:
            key = keys[guard] = _guard_key(guard)
        return key

    number = {initial: 0}
    queue = [initial]
    position = 0
    while position < len(queue):
        node = queue[position]
        position += 1
        for target, _ in sorted(successors.get(node, []), key=key_of):
            if target not in number:
                number[target] = len(number)
                queue.append(target)
    edges = sorted(
        (Edge(number[s], g, number[t]) for (s, t), g in guards.items()),
        key=lambda e: (e.source, e.target),
    )
    return tuple(range(len(number))), frozenset(number[s] for s in accepting), tuple(edges)


# ---------------------------------------------------------------------------------------
# Entry points


def translate(formula: Formula | str,
              budget: TranslationBudget = DEFAULT_BUDGET) -> BuchiAutomaton:
    """The Büchi automaton of ``formula`` computed afresh, bypassing the cache (benchmarks).

    Raises LtlError as soon as the translation exceeds ``budget``.
    """
    formula = parse(formula)
    automaton = _translate_normal_form.__wrapped__(to_nnf(formula), budget)
    return replace(automaton, formula=formula,
                   propositions=automaton.propositions | formula.propositions)


@contextmanager
def _cyclic_gc_paused() -> Iterator[None]:
    """Pause Python's cycle collector, restoring it afterwards (also on an error).

    A big translation allocates hundreds of thousands of tuples and sets, none of them in a
    reference cycle, and the collector would rescan them over and over: two thirds of the
    time of ``F p1 & ... & F p10``. Memory is still freed by reference counting.
    """
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()


@lru_cache(maxsize=512)
def _translate_normal_form(normal: Formula, budget: TranslationBudget) -> BuchiAutomaton:
    meter = _Meter(budget)
    with _cyclic_gc_paused():
        gba = _simplify_gba(_build_gba(normal, meter), meter)
        initial, _states, accepting, guards = _simplify_ba(_degeneralize(gba, meter), meter)
        states, accepting_numbers, edges = _number_states(initial, accepting, guards)
    names: set[str] = set(normal.propositions)
    for edge in edges:
        names |= edge.guard.propositions
    return BuchiAutomaton(0, states, accepting_numbers, edges, frozenset(names), normal)


@lru_cache(maxsize=512)
def _translate_formula(formula: Formula, budget: TranslationBudget) -> BuchiAutomaton:
    automaton = _translate_normal_form(to_nnf(formula), budget)
    return replace(automaton, formula=formula,
                   propositions=automaton.propositions | formula.propositions)


def to_buchi(formula: Formula | str,
             budget: TranslationBudget = DEFAULT_BUDGET) -> BuchiAutomaton:
    """The state-based Büchi automaton of an LTL formula (a Formula or its text).

    Cached on the formula, its normal form and the budget. ``ba.propositions`` are the
    formula's propositions (even those simplification made irrelevant, e.g. in ``a | !a``).
    Raises LtlError, naming the budget, when the automaton would exceed ``budget``
    (see TranslationBudget: ``F p1 & ... & F pn`` needs 2^n states, so some formulas must).
    """
    return _translate_formula(parse(formula), budget)
