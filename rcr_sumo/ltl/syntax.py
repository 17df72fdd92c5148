"""LTL formulas: the immutable syntax tree, the parser and the printer.

The grammar is the paper's (``! & | X U`` with derived ``F G -> R``) plus ``<-> W`` and
Spin's spellings (``[] <> && || V /\\ \\/``). Precedence, tightest first:

    unary  ! X F G          (prefix)
    U R W V                 (right associative)
    &                       (n-ary chain)
    |                       (n-ary chain)
    ->                      (right associative)
    <->                     (left associative)

The tree is exactly what was written: ``a & b & c`` is one three-argument ``&`` node, but
``a & (b & c)`` keeps its parentheses as a nested node. The printer inserts only the
parentheses the precedence needs, so ``parse(str(f)) == f`` for every formula.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property

from rcr_sumo.errors import LtlError, LtlSyntaxError

# Deepest nesting the parser accepts (parentheses and operators). Everything downstream
# (printing, normal form, translation) recurses over the tree, so a bound here is what
# keeps `!!!!...` (100000 times) a clear error instead of a RecursionError.
MAX_NESTING = 128
# Deepest tree accepted (parsed or built in code). The parser checks it too, because a
# chain of the left-associative <-> deepens the tree without nesting.
MAX_TREE_DEPTH = MAX_NESTING + 8

PROPOSITION_PATTERN = re.compile(r"[a-z_][a-zA-Z0-9_]*\Z")

# Operator name -> number of arguments (None: n-ary, at least two).
ARITY: dict[str, int | None] = {
    "true": 0,
    "false": 0,
    "ap": 0,
    "!": 1,
    "X": 1,
    "F": 1,
    "G": 1,
    "&": None,
    "|": None,
    "->": 2,
    "<->": 2,
    "U": 2,
    "R": 2,
    "W": 2,
}
UNARY = frozenset({"!", "X", "F", "G"})
TEMPORAL_BINARY = frozenset({"U", "R", "W"})

# Binding powers (higher binds tighter) for the parser and the printer.
BP_IFF, BP_IMPLIES, BP_OR, BP_AND, BP_TEMPORAL, BP_UNARY, BP_ATOM = 10, 20, 30, 40, 50, 60, 70
BINDING_POWER = {
    "<->": BP_IFF,
    "->": BP_IMPLIES,
    "|": BP_OR,
    "&": BP_AND,
    "U": BP_TEMPORAL,
    "R": BP_TEMPORAL,
    "W": BP_TEMPORAL,
}
RIGHT_ASSOCIATIVE = frozenset({"->", "U", "R", "W"})


@dataclass(frozen=True, eq=True)
class Formula:
    """An LTL formula: immutable, hashable, equal by structure.

    ``op`` is one of ``ARITY``'s keys; ``args`` are the sub-formulas; ``name`` is the
    proposition's name when ``op == "ap"``. Build formulas with :func:`parse` or with the
    helper constructors below (``prop``, ``conj``, ``until``, ...).
    """

    op: str
    args: tuple[Formula, ...] = ()
    name: str = ""
    # Derived, cached at construction: the hash (trees are compared and hashed a lot as
    # dictionary keys during translation) and the depth (to bound recursion).
    _hash: int = field(init=False, repr=False, compare=False)
    depth: int = field(init=False, repr=False, compare=False)
    # Number of nodes counting shared sub-trees once per use: the length of the text,
    # roughly. Normal forms can grow exponentially (<-> chains); this lets them be bounded.
    size: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        self._check_shape()
        depth = 1 + max((arg.depth for arg in self.args), default=0)
        if depth > MAX_TREE_DEPTH:
            raise LtlError(f"formula is nested too deeply (more than {MAX_TREE_DEPTH} levels)")
        object.__setattr__(self, "depth", depth)
        object.__setattr__(self, "size", 1 + sum(arg.size for arg in self.args))
        object.__setattr__(self, "_hash", hash((self.op, self.args, self.name)))

    def _check_shape(self) -> None:
        if self.op not in ARITY:
            raise LtlError(f"unknown LTL operator {self.op!r}")
        arity = ARITY[self.op]
        count = len(self.args)
        if (arity is None and count < 2) or (arity is not None and count != arity):
            raise LtlError(f"operator {self.op!r} cannot take {count} arguments")
        if not all(isinstance(arg, Formula) for arg in self.args):
            raise LtlError(f"arguments of {self.op!r} must be formulas")
        if self.op == "ap":
            if not PROPOSITION_PATTERN.match(self.name) or self.name in ("true", "false"):
                raise LtlError(f"illegal proposition name {self.name!r}")
        elif self.name:
            raise LtlError("only propositions have a name")

    def __hash__(self) -> int:
        return self._hash

    def __str__(self) -> str:
        return self._text

    def __repr__(self) -> str:
        return f"parse({self._text!r})"

    @cached_property
    def _text(self) -> str:
        return format_formula(self)

    @cached_property
    def propositions(self) -> frozenset[str]:
        """Names of the propositions occurring in the formula."""
        if self.op == "ap":
            return frozenset((self.name,))
        names: set[str] = set()
        stack = list(self.args)
        while stack:  # iterative: no deep recursion through cached properties
            node = stack.pop()
            known = node.__dict__.get("propositions")
            if known is not None:
                names |= known
            elif node.op == "ap":
                names.add(node.name)
            else:
                stack.extend(node.args)
        return frozenset(names)

    def substitute(self, mapping: Mapping[str, Formula | str]) -> Formula:
        """Replace propositions by formulas (strings are parsed), e.g. for relaxation.

        ``parse("G !road").substitute({"road": "road & !road_12"})`` is
        ``G !(road & !road_12)``: entering region 12 is no longer forbidden.
        """
        replacements = {
            name: parse(value) if isinstance(value, str) else value
            for name, value in mapping.items()
        }
        for name, value in replacements.items():
            if not isinstance(value, Formula):
                raise LtlError(f"replacement for {name!r} is not a formula")
        return self._substitute(replacements)

    def _substitute(self, replacements: Mapping[str, Formula]) -> Formula:
        if self.op == "ap":
            return replacements.get(self.name, self)
        if not self.args or self.propositions.isdisjoint(replacements):
            return self
        return Formula(self.op, tuple(arg._substitute(replacements) for arg in self.args))

    @property
    def is_literal(self) -> bool:
        """A proposition or a negated proposition."""
        return self.op == "ap" or (self.op == "!" and self.args[0].op == "ap")


# ---------------------------------------------------------------------------------------
# Constructors: thin helpers that build exactly the node asked for (no simplification).

TRUE = Formula("true")
FALSE = Formula("false")


def prop(name: str) -> Formula:
    """The proposition ``name``."""
    return Formula("ap", (), name)


def neg(arg: Formula) -> Formula:
    return Formula("!", (arg,))


def conj(*args: Formula) -> Formula:
    """Conjunction; of one argument it is that argument, of none ``true``."""
    if not args:
        return TRUE
    return args[0] if len(args) == 1 else Formula("&", tuple(args))


def disj(*args: Formula) -> Formula:
    """Disjunction; of one argument it is that argument, of none ``false``."""
    if not args:
        return FALSE
    return args[0] if len(args) == 1 else Formula("|", tuple(args))


def implies(left: Formula, right: Formula) -> Formula:
    return Formula("->", (left, right))


def iff(left: Formula, right: Formula) -> Formula:
    return Formula("<->", (left, right))


def next_(arg: Formula) -> Formula:
    return Formula("X", (arg,))


def eventually(arg: Formula) -> Formula:
    return Formula("F", (arg,))


def always(arg: Formula) -> Formula:
    return Formula("G", (arg,))


def until(left: Formula, right: Formula) -> Formula:
    return Formula("U", (left, right))


def release(left: Formula, right: Formula) -> Formula:
    return Formula("R", (left, right))


def weak_until(left: Formula, right: Formula) -> Formula:
    return Formula("W", (left, right))


# ---------------------------------------------------------------------------------------
# Printer


def _binding_power(formula: Formula) -> int:
    if formula.op in UNARY:
        return BP_UNARY
    return BINDING_POWER.get(formula.op, BP_ATOM)


def format_formula(formula: Formula) -> str:
    """Text for ``formula`` in rcr-sumo's syntax, with only the needed parentheses.

    Iterative (post-order with an explicit stack), so printing never recurses deeply.
    """
    texts: dict[int, str] = {}
    stack: list[tuple[Formula, bool]] = [(formula, False)]
    while stack:
        node, children_done = stack.pop()
        if id(node) in texts:
            continue
        cached = node.__dict__.get("_text")
        if cached is not None:
            texts[id(node)] = cached
        elif children_done or not node.args:
            texts[id(node)] = _format_node(node, [texts[id(arg)] for arg in node.args])
        else:
            stack.append((node, True))
            stack.extend((arg, False) for arg in node.args)
    return texts[id(formula)]


def _format_node(node: Formula, arg_texts: list[str]) -> str:
    op = node.op
    if op == "ap":
        return node.name
    if op in ("true", "false"):
        return op
    operands = list(zip(node.args, arg_texts, strict=True))
    if op in UNARY:
        separator = "" if op == "!" else " "
        return f"{op}{separator}{_bracket(*operands[0], BP_UNARY)}"
    power = BINDING_POWER[op]
    if op in ("&", "|"):
        # A nested chain of the same operator was written with parentheses; keep them.
        return f" {op} ".join(_bracket(arg, text, power + 1) for arg, text in operands)
    (left, left_text), (right, right_text) = operands
    # The operand on the associative side may have the same binding power unbracketed.
    left_power, right_power = (power + 1, power) if op in RIGHT_ASSOCIATIVE else (power, power + 1)
    left_text = _bracket(left, left_text, left_power)
    return f"{left_text} {op} {_bracket(right, right_text, right_power)}"


def _bracket(operand: Formula, text: str, minimum_power: int) -> str:
    return text if _binding_power(operand) >= minimum_power else f"({text})"


# ---------------------------------------------------------------------------------------
# Lexer


@dataclass(frozen=True)
class Token:
    kind: str  # an operator ("&", "U", ...), "(", ")", "ap", "true", "false" or "end"
    text: str
    column: int  # 1-based


# Symbolic operators (alternatives longest first, so "<->" wins over "<>" and "&&" over
# "&"), or a word (proposition, keyword or operator letters); one regex finds both.
SYMBOL_KINDS = {
    "<->": "<->", "->": "->", "<>": "F", "[]": "G", "&&": "&", "||": "|", "/\\": "&",
    "\\/": "|", "&": "&", "|": "|", "!": "!", "(": "(", ")": ")",
}
TOKEN = re.compile(r"\s*(?:(<->|->|<>|\[\]|&&|\|\||/\\|\\/|[&|!()])|([A-Za-z0-9_]+))")
TRAILING_SPACE = re.compile(r"\s*\Z")
LETTER_OPERATORS = {"X": "X", "F": "F", "G": "G", "U": "U", "R": "R", "W": "W", "V": "R"}


def _syntax_error(problem: str, column: int, text: str) -> LtlSyntaxError:
    """An error naming the column; the formula is quoted when it is short enough."""
    where = f" in {text!r}" if len(text) <= 80 else ""
    error = LtlSyntaxError(f"{problem} at column {column}{where}")
    error.column = column  # type: ignore[attr-defined]
    return error


def tokenize(text: str) -> list[Token]:
    """Split ``text`` into tokens; the last one has kind ``"end"``."""
    tokens: list[Token] = []
    position = 0
    length = len(text)
    while position < length:
        match = TOKEN.match(text, position)
        if match is None:
            if TRAILING_SPACE.match(text, position):
                break
            offset = position + len(text[position:]) - len(text[position:].lstrip())
            raise _syntax_error(f"illegal character {text[offset]!r}", offset + 1, text)
        symbol, word = match.group(1), match.group(2)
        if symbol is not None:
            tokens.append(Token(SYMBOL_KINDS[symbol], symbol, match.start(1) + 1))
        else:
            tokens.extend(_word_tokens(word, match.start(2) + 1, text))
        position = match.end()
    tokens.append(Token("end", "", length + 1))
    return tokens


def _word_tokens(word: str, column: int, text: str) -> list[Token]:
    """A proposition, a keyword, an operator letter, or a run of unary letters (``GF``)."""
    if word in ("true", "false"):
        return [Token(word, word, column)]
    if PROPOSITION_PATTERN.match(word):
        return [Token("ap", word, column)]
    if word in LETTER_OPERATORS:
        return [Token(LETTER_OPERATORS[word], word, column)]
    if word[0].isupper() and all(letter in "XFG" for letter in word):
        return [Token(letter, letter, column + i) for i, letter in enumerate(word)]
    if word[0].isupper():
        raise _syntax_error(
            f"unknown operator {word!r} (operators are X F G U R W V; "
            "propositions start with a lowercase letter or '_')",
            column,
            text,
        )
    raise _syntax_error(
        f"illegal proposition {word!r} (a proposition starts with a lowercase letter or '_')",
        column,
        text,
    )


# ---------------------------------------------------------------------------------------
# Parser (Pratt / precedence climbing; recursion depth bounded by MAX_NESTING)


def _describe(token: Token) -> str:
    return "end of formula" if token.kind == "end" else repr(token.text)


class _Parser:
    """One parse of one text; holds the token cursor."""

    def __init__(self, text: str) -> None:
        self.text = text
        self.tokens = tokenize(text)
        self.index = 0

    def peek(self) -> Token:
        return self.tokens[self.index]

    def advance(self) -> Token:
        token = self.tokens[self.index]
        self.index += 1
        return token

    def error(self, problem: str, token: Token) -> LtlSyntaxError:
        return _syntax_error(problem, token.column, self.text)

    def parse_formula(self) -> Formula:
        if self.peek().kind == "end":
            raise self.error("empty formula: expected a proposition, 'true', 'false', "
                             "a unary operator or '('", self.peek())
        formula = self.parse_expression(0, 0)
        token = self.peek()
        if token.kind == ")":
            raise self.error("unbalanced ')': no matching '('", token)
        if token.kind != "end":
            raise self.error(f"expected a binary operator or end of formula but found "
                             f"{_describe(token)}", token)
        return formula

    def parse_expression(self, minimum_power: int, nesting: int) -> Formula:
        if nesting > MAX_NESTING:
            raise self.error(f"formula is nested too deeply (more than {MAX_NESTING} "
                             "levels of parentheses and operators)", self.peek())
        left = self.parse_prefix(nesting)
        while True:
            op = self.peek().kind
            power = BINDING_POWER.get(op)
            if power is None or power < minimum_power:
                return left
            if op in ("&", "|"):
                left = self.parse_chain(op, left, nesting)
                continue
            operator = self.advance()
            right_power = power if op in RIGHT_ASSOCIATIVE else power + 1
            right = self.parse_expression(right_power, nesting + 1)
            if max(left.depth, right.depth) >= MAX_TREE_DEPTH:
                raise self.error(f"formula is nested too deeply (more than {MAX_TREE_DEPTH} "
                                 "levels of operators)", operator)
            left = Formula(op, (left, right))

    def parse_chain(self, op: str, first: Formula, nesting: int) -> Formula:
        """``a & b & c`` as one n-ary node (a loop, not recursion)."""
        args = [first]
        while self.peek().kind == op:
            self.advance()
            args.append(self.parse_expression(BINDING_POWER[op] + 1, nesting + 1))
        return Formula(op, tuple(args))

    def parse_prefix(self, nesting: int) -> Formula:
        token = self.advance()
        kind = token.kind
        if kind == "ap":
            return prop(token.text)
        if kind == "true":
            return TRUE
        if kind == "false":
            return FALSE
        if kind in UNARY:
            operand = self.parse_expression(BP_UNARY, nesting + 1)
            return Formula(kind, (operand,))
        if kind == "(":
            inner = self.parse_expression(0, nesting + 1)
            closing = self.peek()
            if closing.kind != ")":
                raise self.error(f"expected ')' to close the '(' at column {token.column} "
                                 f"but found {_describe(closing)}", closing)
            self.advance()
            return inner
        raise self.error(f"expected a proposition, 'true', 'false', a unary operator or "
                         f"'(' but found {_describe(token)}", token)


def parse(text: str | Formula) -> Formula:
    """Parse an LTL formula; a Formula is returned unchanged.

    Raises LtlSyntaxError naming the column and what was expected.
    """
    if isinstance(text, Formula):
        return text
    if not isinstance(text, str):
        raise LtlError(f"an LTL formula must be a string, not {type(text).__name__}")
    return _Parser(text).parse_formula()


def to_spin(formula: Formula) -> str:
    """Fully parenthesised text in Spin's syntax (``W`` is expanded; Spin has no ``X``).

    Raises LtlError for ``X``, which ``spin -f`` rejects.
    """
    op = formula.op
    if op == "ap":
        return formula.name
    if op in ("true", "false"):
        return op
    args = [to_spin(arg) for arg in formula.args]
    if op == "X":
        raise LtlError("Spin does not accept the next operator X")
    if op == "!":
        return f"(!{args[0]})"
    if op == "F":
        return f"(<>{args[0]})"
    if op == "G":
        return f"([]{args[0]})"
    if op == "&":
        return "(" + " && ".join(args) + ")"
    if op == "|":
        return "(" + " || ".join(args) + ")"
    if op == "R":
        return f"({args[0]} V {args[1]})"
    if op == "W":
        return f"(({args[0]} U {args[1]}) || ([]{args[0]}))"
    return f"({args[0]} {op} {args[1]})"
