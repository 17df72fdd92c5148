"""Bit-set bookkeeping that makes "does one transition dominate another?" cheap.

Literals, obligations and acceptance marks are numbered as bits, so that inclusion of one
set in another is ``a & ~b == 0``; pruning keeps the minimal sets under inclusion.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable

from rcr_sumo.ltl.guards import Cube


class MinimalSets:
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


class BitNames:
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
