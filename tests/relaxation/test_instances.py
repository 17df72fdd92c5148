"""A relaxation frees a region's instance: every piece the raster or the sensor cut it into.

On village at ``3c1f5f0`` (pair 11, the map sensed as the agent walks) the agent relaxed
``road_857814``, crossed it, and was stopped for a task violation one step later in
``road_857814_1``: the same street in the same tile, seen in two parts.
"""

from __future__ import annotations

import pytest

from rcr_sumo.ltl import parse, to_buchi
from rcr_sumo.maps.semantic_map import Label
from rcr_sumo.planning.global_path import CostMapConfig
from rcr_sumo.planning.task_plan import advance_buchi_states, initial_buchi_states
from rcr_sumo.regions.growing import grow_regions
from rcr_sumo.regions.transition_system import build_transition_system
from rcr_sumo.relaxation.config import RelaxationConfig
from rcr_sumo.relaxation.policies import RelaxationPolicy
from rcr_sumo.relaxation.rewrite import relax_regions
from tests.relaxation.towns import SOUTH_Y_M, street

TASK = parse("F goal & G(!road & !crosswalk & !grass)")


@pytest.fixture(scope="module")
def seen_in_parts():
    """A 40 m street (one road segment, one tile) whose carriageway is unseen at x [18, 22)."""
    truth = street(40.0, [])
    cell_m = truth.resolution_m
    unseen = (slice(int(18 / cell_m), int(24 / cell_m)), slice(int(18 / cell_m), int(22 / cell_m)))
    labels, segments = truth.labels.copy(), truth.segments.copy()
    labels[unseen], segments[unseen] = Label.UNKNOWN, -1
    known = labels != Label.UNKNOWN
    sensed = grow_regions(truth.with_labels(labels, segments), known=known)
    ts = build_transition_system(sensed, goal_xy_m=(35.0, SOUTH_Y_M))
    roads = [r for r in ts.region_map.regions if r.label is Label.ROAD]
    return ts, roads


def test_the_pieces_of_one_street_share_their_instance_name(seen_in_parts):
    ts, roads = seen_in_parts
    assert len(roads) == 2 and roads[0].number == roads[1].number  # one key, two pieces
    instance = roads[0].instance_name
    assert {r.name for r in roads} == {instance, instance + "_1"}
    for road in roads:
        assert instance in ts.props(road.name)
    # the planner's per-letter symbols agree with L(s) for a task naming the instance
    mentioned = frozenset({"road", "goal", instance})
    symbols = ts.symbols(mentioned)
    for i, region in enumerate(ts.region_map.regions):
        assert symbols[i] == ts.props(region.name) & mentioned


def _walk(ts, task, regions):
    """The Büchi states after walking through ``regions`` (empty: the walk broke the task)."""
    buchi = to_buchi(task)
    states = initial_buchi_states(ts, buchi, regions[0])
    for region in regions[1:]:
        states = advance_buchi_states(ts, buchi, states, region)
    return states


def test_relaxing_the_instance_lets_the_agent_into_every_piece(seen_in_parts):
    ts, roads = seen_in_parts
    sidewalk = ts.region_at(30.0, SOUTH_Y_M)
    first, second = sorted(roads, key=lambda r: r.piece)
    relaxed = relax_regions(TASK, {"road": [first.instance_name]})
    assert _walk(ts, relaxed, [sidewalk, first.name, second.name, sidewalk])
    assert _walk(ts, relaxed, [sidewalk, second.name])
    # a piece named on its own frees that piece alone
    only_second = relax_regions(TASK, {"road": [second.name]})
    assert _walk(ts, only_second, [sidewalk, second.name])
    assert not _walk(ts, only_second, [sidewalk, first.name])


def test_a_street_seen_in_parts_is_one_candidate_centred_on_all_its_cells(seen_in_parts):
    ts, roads = seen_in_parts
    policy = RelaxationPolicy(RelaxationConfig(method="reactive"), TASK, 40.0, CostMapConfig())
    candidates = [c for c in policy._candidates(ts) if c.label == "road"]
    assert [c.region for c in candidates] == [roads[0].instance_name]
    area_m2 = sum(r.area_m2 for r in roads)
    x_m = sum(r.area_m2 * r.centre_xy_m[0] for r in roads) / area_m2
    assert candidates[0].centre_xy_m == pytest.approx((x_m, 21.0), abs=1e-9)
