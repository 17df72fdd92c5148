"""Run ``spin -f`` and read its never claim as a state-based Büchi automaton.

A never claim is a list of labelled states (consecutive labels name one state; a label
starting with ``accept`` makes it accepting) with ``:: guard -> goto label`` options.
``:: atomic { guard -> assert(!guard) }`` means "the rest is accepted": we model it as a
move to ``accept_all``, an accepting state looping on true (which ``skip`` also means).
"""

from __future__ import annotations

import re
import shutil
import subprocess

from tests.ltl.automata import PlainBuchi
from tests.ltl.boolexpr import parse_boolean

ACCEPT_ALL = "accept_all"
LABEL = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*):\s*$")
GOTO = re.compile(r"^::\s*(.*?)\s*->\s*goto\s+([A-Za-z_][A-Za-z0-9_]*)\s*$")
ATOMIC = re.compile(r"^::\s*atomic\s*\{\s*(.*?)\s*->\s*assert\(.*\)\s*\}\s*$")


def find_spin() -> str | None:
    """Spin on PATH, or None. PATH alone decides, so a PATH without it simulates "no spin"."""
    return shutil.which("spin")


def spin_path() -> str:
    path = find_spin()
    if path is None:
        raise RuntimeError("spin is required for the differential tests (apt-get install spin)")
    return path


def spin_never_claim(spin_formula: str) -> str:
    """Spin's never claim for a formula in Spin syntax (argument list, no shell)."""
    completed = subprocess.run(
        [spin_path(), "-f", spin_formula], capture_output=True, text=True, timeout=60, check=False
    )
    if completed.returncode != 0 or "never" not in completed.stdout:
        raise RuntimeError(f"spin -f failed (exit {completed.returncode}) for "
                           f"{spin_formula[:200]!r}: {completed.stderr.strip()[:500]}")
    return completed.stdout


def parse_never_claim(text: str) -> PlainBuchi:
    """The automaton of a never claim; the first state is initial."""
    state_of_label: dict[str, str] = {}
    accepting: set[str] = set()
    pending_labels: list[str] = []
    current: str | None = None
    raw_edges: list[tuple[str, str, str]] = []  # (state, guard text, target label)
    initial: str | None = None
    for raw_line in text.splitlines():
        line = raw_line.strip()
        if not line or line.startswith("never") or line in ("}", "do", "od;", "if", "fi;"):
            continue
        label = LABEL.match(line)
        if label:
            pending_labels.append(label.group(1))
            continue
        if pending_labels:  # the first statement after labels opens that state
            current = pending_labels[0]
            for name in pending_labels:
                state_of_label[name] = current
                if name.startswith("accept"):
                    accepting.add(current)
            initial = initial or current
            pending_labels = []
        assert current is not None, f"statement before any label: {line!r}"
        if line == "skip":
            raw_edges.append((current, "1", current))
        elif line in ("false;", ":: false", ":: (false)"):  # no move at all
            pass
        elif (atomic := ATOMIC.match(line)) is not None:
            raw_edges.append((current, atomic.group(1), ACCEPT_ALL))
        elif (goto := GOTO.match(line)) is not None:
            raw_edges.append((current, goto.group(1), goto.group(2)))
        else:
            raise AssertionError(f"unexpected never-claim line {line!r}")
    assert initial is not None, "never claim without states"
    automaton = PlainBuchi(initial)
    automaton.accepting = set(accepting)
    if ACCEPT_ALL not in state_of_label and any(t == ACCEPT_ALL for _, _, t in raw_edges):
        state_of_label[ACCEPT_ALL] = ACCEPT_ALL
        automaton.accepting.add(ACCEPT_ALL)
        raw_edges.append((ACCEPT_ALL, "1", ACCEPT_ALL))
    for source, guard, target in raw_edges:
        automaton.edges.append((source, parse_boolean(guard), state_of_label[target]))
    return automaton


def spin_automaton(spin_formula: str) -> PlainBuchi:
    return parse_never_claim(spin_never_claim(spin_formula))


def spin_state_count(automaton: PlainBuchi) -> int:
    """States of Spin's claim reachable from its initial state."""
    return len(automaton.reachable_states())
