"""The differential corpus: random X-free formulas plus the navigation patterns.

Deterministic (a seeded ``random.Random``) so that the Spin comparison and the benchmark
see the same formulas on every run.
"""

from __future__ import annotations

import random

from rcr_sumo.ltl import FALSE, TRUE, Formula, parse, prop

RANDOM_FORMULAS = 200
SEED = 20261212
NAMES = ("a", "b", "c", "d")
UNARY = ("!", "F", "G")
BINARY = ("->", "<->", "U", "R", "W")


def avoid_all(count: int) -> str:
    return " & ".join(f"!c{i}" for i in range(1, count + 1))


def navigation_patterns() -> list[Formula]:
    """The constraint shapes the planner produces, including relaxation rewrites."""
    texts = [
        "F goal & G !c",
        "!c U goal",
        "F(a & F(b & F goal)) & G !c",
        "G F a & G F b",
        "G F a & G F b & G !c",
        "F goal & G(!road | road_12)",
        "F goal & G !road & G !crosswalk_3",
        "(!road U crosswalk_1) & F goal",
        "G(road -> F crosswalk_1) & F goal",
        "F goal & G(!c1 & !c2) & (!c3 U goal)",
        "F(a & F goal) & G(!c1 & !c2 & !c3)",
        "G(!c1 & !c2) U goal",
    ]
    for count in (2, 5, 10, 50, 100, 500):
        texts.append(f"F goal & G({avoid_all(count)})")
    formulas = [parse(text) for text in texts]
    # Relaxation: one region leaves the avoid-set (c3 -> false) or becomes enterable.
    five = parse(f"F goal & G({avoid_all(5)})")
    formulas.append(five.substitute({"c3": FALSE}))
    formulas.append(parse("F goal & G !road").substitute({"road": parse("road & !road_12")}))
    formulas.append(parse("F(a & F goal) & G !c").substitute({"c": "c & !c_2"}))
    return formulas


# Spin silently truncates guards longer than about 4000 characters, so formulas over more
# propositions than this are compared with the semantic oracle only.
SPIN_MAX_PROPOSITIONS = 100


def spin_comparable(formula: Formula) -> bool:
    return len(formula.propositions) <= SPIN_MAX_PROPOSITIONS


def random_formula(rng: random.Random, depth: int, names: tuple[str, ...]) -> Formula:
    """A random X-free formula (Spin rejects X)."""
    choice = rng.random()
    if depth == 0 or choice < 0.2:
        pick = rng.random()
        if pick < 0.08:
            return TRUE if rng.random() < 0.5 else FALSE
        return prop(rng.choice(names))
    if choice < 0.5:
        return Formula(rng.choice(UNARY), (random_formula(rng, depth - 1, names),))
    if choice < 0.75:
        return Formula(rng.choice(BINARY), (random_formula(rng, depth - 1, names),
                                            random_formula(rng, depth - 1, names)))
    count = rng.choice((2, 2, 3))
    return Formula(rng.choice(("&", "|")),
                   tuple(random_formula(rng, depth - 1, names) for _ in range(count)))


def random_formulas(count: int = RANDOM_FORMULAS, seed: int = SEED) -> list[Formula]:
    rng = random.Random(seed)
    result: list[Formula] = []
    while len(result) < count:
        names = NAMES[: rng.randint(1, 4)]
        formula = random_formula(rng, rng.randint(1, 4), names)
        if formula not in result:
            result.append(formula)
    return result


def corpus() -> list[Formula]:
    """Navigation patterns first, then the random formulas."""
    return navigation_patterns() + random_formulas()


def random_lassos(rng: random.Random, names: list[str], count: int) -> list[tuple[list, list]]:
    """Random words over ``names`` (each letter a random subset)."""
    def letter() -> frozenset[str]:
        return frozenset(n for n in names if rng.random() < 0.5)

    return [
        ([letter() for _ in range(rng.randint(0, 4))], [letter() for _ in range(rng.randint(1, 4))])
        for _ in range(count)
    ]


def short_id(formula: Formula) -> str:
    """A pytest id: the formula, cut short when it is long."""
    text = str(formula)
    return text if len(text) <= 50 else text[:47] + "..."
