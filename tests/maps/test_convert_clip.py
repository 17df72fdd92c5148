"""Clipping a way's line to the extract's box: pieces inside, cut at the border."""

from __future__ import annotations

import pytest

from rcr_sumo.maps.convert_clip import LonLatBox, clip_line, segment_span

BOX = LonLatBox(west=0.0, south=0.0, east=1.0, north=1.0)


def numbered_border():
    """A border_node callback that numbers border points from 100 and remembers them."""
    points: dict[int, tuple[float, float]] = {}

    def border_node(lon: float, lat: float) -> int:
        node_id = 100 + len(points)
        points[node_id] = (lon, lat)
        return node_id

    return border_node, points


def test_a_line_inside_is_kept_whole():
    border_node, points = numbered_border()
    pieces = clip_line([1, 2, 3], [(0.1, 0.1), (0.5, 0.5), (0.9, 0.2)], BOX, border_node)
    assert pieces == [[1, 2, 3]] and points == {}


def test_a_far_node_is_replaced_by_the_border_point():
    border_node, points = numbered_border()
    # the last node lies 20 box widths east: the way now ends on the east side
    pieces = clip_line([1, 2, 3], [(0.2, 0.5), (0.6, 0.5), (20.6, 0.7)], BOX, border_node)
    assert pieces == [[1, 2, 100]]
    assert points[100] == pytest.approx((1.0, 0.504))


def test_leaving_and_coming_back_gives_two_pieces():
    border_node, points = numbered_border()
    refs = [1, 2, 3, 4]
    line = [(0.5, 0.5), (2.0, 0.5), (2.0, 0.8), (0.5, 0.8)]
    assert clip_line(refs, line, BOX, border_node) == [[1, 100], [101, 4]]
    assert points[100] == pytest.approx((1.0, 0.5)) and points[101] == pytest.approx((1.0, 0.8))


def test_a_segment_through_the_box_gets_two_border_nodes():
    border_node, points = numbered_border()
    assert clip_line([1, 2], [(-5.0, 0.5), (5.0, 0.5)], BOX, border_node) == [[100, 101]]
    assert points[100] == pytest.approx((0.0, 0.5)) and points[101] == pytest.approx((1.0, 0.5))


def test_lines_outside_or_missing_nodes_give_no_piece():
    border_node, _ = numbered_border()
    assert clip_line([1, 2], [(2.0, 2.0), (3.0, 0.5)], BOX, border_node) == []
    assert clip_line([1, 2], [(0.5, 0.5), None], BOX, border_node) == []
    assert segment_span((-1.0, 1.0), (1.0, 3.0), BOX) is None  # passes the corner outside
