"""A small reader for the HOA v1 text that ``BuchiAutomaton.to_hoa`` writes."""

from __future__ import annotations

import re

from tests.ltl.automata import PlainBuchi
from tests.ltl.boolexpr import parse_boolean

QUOTED = re.compile(r'"((?:[^"\\]|\\.)*)"')
EDGE = re.compile(r"^\[(.*)\]\s+(\d+)$")
STATE = re.compile(r"^State:\s+(\d+)(?:\s+\{([\d\s]*)\})?$")


def parse_hoa(text: str) -> tuple[dict[str, str], PlainBuchi]:
    """(header fields, automaton); asserts the format is state-based Büchi."""
    lines = [line.strip() for line in text.strip().splitlines()]
    assert lines[0] == "HOA: v1", lines[0]
    body_start = lines.index("--BODY--")
    assert lines[-1] == "--END--"
    header: dict[str, str] = {}
    for line in lines[:body_start]:
        key, _, value = line.partition(":")
        assert key and value, f"bad header line {line!r}"
        header[key.strip()] = value.strip()
    assert header["acc-name"] == "Buchi"
    assert header["Acceptance"] == "1 Inf(0)"
    assert "state-acc" in header["properties"].split()
    count_text, _, names_text = header["AP"].partition(" ")
    names = [n.encode().decode("unicode_escape") for n in QUOTED.findall(names_text)]
    assert len(names) == int(count_text)
    automaton = PlainBuchi(int(header["Start"]))
    declared = int(header["States"])
    seen_states = []
    current = None
    for line in lines[body_start + 1:-1]:
        state = STATE.match(line)
        if state:
            current = int(state.group(1))
            seen_states.append(current)
            if state.group(2) is not None and "0" in state.group(2).split():
                automaton.accepting.add(current)
            continue
        edge = EDGE.match(line)
        assert edge and current is not None, f"bad body line {line!r}"
        target = int(edge.group(2))
        assert 0 <= target < declared
        automaton.edges.append((current, parse_boolean(edge.group(1), names), target))
    assert sorted(seen_states) == list(range(declared))
    return header, automaton
