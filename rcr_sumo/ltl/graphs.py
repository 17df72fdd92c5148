"""Graph searches the translation and the automaton share.

Iterative: automata of big formulas must not hit the recursion limit.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable


def reachable_from(starts: Iterable[Hashable], successors: Callable) -> list:
    """The nodes reachable from ``starts`` (themselves included), in the order found."""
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


def cyclic_components(nodes: list, successors: Callable) -> list[list]:
    """Components that contain a cycle (more than one node, or a self-loop)."""
    return [
        component
        for component in strongly_connected_components(nodes, successors)
        if len(component) > 1 or component[0] in successors(component[0])
    ]


def has_accepting_cycle(nodes: list, successors: Callable, accepting: Callable) -> bool:
    return any(
        any(accepting(node) for node in component)
        for component in cyclic_components(nodes, successors)
    )
