"""The state-based Büchi automaton a translation produces, and its HOA and Graphviz text."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from rcr_sumo.ltl.graphs import has_accepting_cycle, reachable_from
from rcr_sumo.ltl.guards import Guard
from rcr_sumo.ltl.syntax import Formula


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

        reachable = reachable_from([(self.initial, 0)], successors)
        return has_accepting_cycle(reachable, successors, lambda n: n[0] in self.accepting)

    def to_hoa(self) -> str:
        """The automaton in Hanoi Omega-Automata format v1, state-based Büchi acceptance."""
        names = sorted(self.propositions)
        index = {name: i for i, name in enumerate(names)}
        title = str(self.formula) if self.formula is not None else "automaton"
        lines = [
            "HOA: v1",
            f"name: {_quoted(title)}",
            f"States: {len(self.states)}",
            f"Start: {self.initial}",
            " ".join([f"AP: {len(names)}", *(_quoted(n) for n in names)]),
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
            f"  label={_quoted(title)};",
            '  init [shape=point, label=""];',
        ]
        for state in self.states:
            shape = "doublecircle" if state in self.accepting else "circle"
            lines.append(f'  {state} [shape={shape}, label="{state}"];')
        lines.append(f"  init -> {self.initial};")
        for e in self.edges:
            lines.append(f"  {e.source} -> {e.target} [label={_quoted(str(e.guard))}];")
        lines.append("}")
        return "\n".join(lines) + "\n"


def _quoted(text: str) -> str:
    """A double-quoted string as HOA and Graphviz both read it (backslash escapes)."""
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'
