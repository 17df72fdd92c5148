"""Clipping a way's line to a lon/lat box: the pieces inside, cut at the box's border.

An OSM extract keeps whole ways whose nodes lie far outside its bounds (a road leaving
town keeps its node 20 km away). Converted as they are, those nodes stretch the town's net;
clipped, a street ends where the extract ends.

Pure geometry on (lon, lat) pairs, so the OSM plumbing (:mod:`rcr_sumo.maps.convert_osm`)
stays apart. A segment is interpolated linearly in degrees: across one segment the error
against a metric projection is far below a lane's width for any town-sized box.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from rcr_sumo.errors import InputError


@dataclass(frozen=True)
class LonLatBox:
    """A crop box in WGS84 degrees."""

    west: float
    south: float
    east: float
    north: float

    @staticmethod
    def parse(text: str) -> LonLatBox:
        """Parse ``WEST,SOUTH,EAST,NORTH`` (degrees); raise :class:`InputError` if malformed."""
        values = _four_numbers(text, "--bbox")
        box = LonLatBox(*values)
        if not (-180 <= box.west < box.east <= 180 and -90 <= box.south < box.north <= 90):
            raise InputError(
                f"--bbox {text!r} is not WEST,SOUTH,EAST,NORTH in degrees with WEST < EAST and "
                "SOUTH < NORTH (e.g. 14.24,51.43,14.26,51.44)"
            )
        return box

    def as_option(self) -> str:
        """The box as netconvert's ``--keep-edges.in-geo-boundary`` value."""
        return f"{self.west!r},{self.south!r},{self.east!r},{self.north!r}"

    def contains(self, lon: float, lat: float) -> bool:
        return self.west <= lon <= self.east and self.south <= lat <= self.north


def _four_numbers(text: str, option: str) -> tuple[float, float, float, float]:
    parts = text.split(",")
    try:
        values = tuple(float(part) for part in parts)
    except ValueError:
        values = ()
    if len(values) != 4:
        raise InputError(
            f"{option} {text!r} must be four comma-separated numbers WEST,SOUTH,EAST,NORTH"
        )
    return values  # type: ignore[return-value]


def segment_span(a: tuple[float, float], b: tuple[float, float], box: LonLatBox):
    """The part ``(t0, t1)`` of segment a->b inside ``box`` (0 <= t0 <= t1 <= 1), or None.

    Liang-Barsky: each side of the box bounds the line's parameter from one side.
    """
    (ax, ay), (bx, by) = a, b
    dx, dy = bx - ax, by - ay
    t0, t1 = 0.0, 1.0
    for p, q in (
        (-dx, ax - box.west),
        (dx, box.east - ax),
        (-dy, ay - box.south),
        (dy, box.north - ay),
    ):
        if p == 0:
            if q < 0:  # parallel to this side and outside it
                return None
            continue
        t = q / p
        if p < 0:
            t0 = max(t0, t)
        else:
            t1 = min(t1, t)
        if t0 > t1:
            return None
    return t0, t1


def clip_line(
    refs: Sequence[int],
    points: Sequence[tuple[float, float] | None],
    box: LonLatBox,
    border_node: Callable[[float, float], int],
) -> list[list[int]]:
    """Pieces of the line through ``points`` (node ids ``refs``) that lie inside ``box``.

    A piece starts and ends at an original node inside the box or at a border point, whose
    node id ``border_node(lon, lat)`` supplies. A point of ``None`` (a node missing from the
    file) breaks the line there. Pieces of fewer than two nodes are dropped.
    """
    pieces: list[list[int]] = []
    current: list[int] = []

    def finish() -> None:
        nonlocal current
        if len(current) >= 2:
            pieces.append(current)
        current = []

    for index in range(len(refs) - 1):
        a, b = points[index], points[index + 1]
        span = None if a is None or b is None else segment_span(a, b, box)
        if span is None or (span[0] == span[1] and a != b):  # misses, or only grazes a corner
            finish()
            continue
        t0, t1 = span
        if not current:
            current.append(refs[index] if t0 == 0.0 else border_node(*_along(a, b, t0)))
        if t1 == 1.0:
            current.append(refs[index + 1])
        else:  # leaves the box inside this segment
            current.append(border_node(*_along(a, b, t1)))
            finish()
    finish()
    return pieces


def _along(a: tuple[float, float], b: tuple[float, float], t: float) -> tuple[float, float]:
    return a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])
