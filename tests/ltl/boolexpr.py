"""A tiny parser for the boolean guard languages of Spin never claims and HOA labels.

Returns a predicate on letters (sets of true propositions). Spin: ``! && || ( ) 1 0 true
false name``; HOA: ``! & | ( ) t f <AP number>`` (numbers are mapped to names).
"""

from __future__ import annotations

import re
from collections.abc import Callable

Predicate = Callable[[frozenset[str]], bool]
TOKEN = re.compile(r"\s*(&&|\|\||[!&|()]|[A-Za-z_][A-Za-z0-9_]*|\d+)")


def parse_boolean(text: str, names: list[str] | None = None) -> Predicate:
    """Parse ``text``; with ``names`` (HOA), integers are AP indices and t/f constants."""
    tokens = []
    position = 0
    while position < len(text):
        if text[position:].strip() == "":
            break
        match = TOKEN.match(text, position)
        assert match, f"bad guard {text!r} at {position}"
        tokens.append(match.group(1))
        position = match.end()
    tokens.append("<end>")
    cursor = [0]

    def peek() -> str:
        return tokens[cursor[0]]

    def take() -> str:
        token = tokens[cursor[0]]
        cursor[0] += 1
        return token

    def disjunction() -> Predicate:
        parts = [conjunction()]
        while peek() in ("||", "|"):
            take()
            parts.append(conjunction())
        return parts[0] if len(parts) == 1 else (lambda w: any(p(w) for p in parts))

    def conjunction() -> Predicate:
        parts = [unary()]
        while peek() in ("&&", "&"):
            take()
            parts.append(unary())
        return parts[0] if len(parts) == 1 else (lambda w: all(p(w) for p in parts))

    def unary() -> Predicate:
        token = take()
        if token == "!":
            inner = unary()
            return lambda w: not inner(w)
        if token == "(":
            inner = disjunction()
            assert take() == ")", f"unbalanced guard {text!r}"
            return inner
        if names is not None:
            if token == "t":
                return lambda w: True
            if token == "f":
                return lambda w: False
            name = names[int(token)]
            return lambda w: name in w
        if token in ("1", "true"):
            return lambda w: True
        if token in ("0", "false"):
            return lambda w: False
        assert re.fullmatch(r"[a-z_][A-Za-z0-9_]*", token), f"bad token {token!r} in {text!r}"
        return lambda w: token in w

    predicate = disjunction()
    assert peek() == "<end>", f"trailing input in guard {text!r}"
    return predicate
