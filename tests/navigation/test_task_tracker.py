"""The task tracker on its own: the Büchi run follows the agent region by region."""

from rcr_sumo.ltl import parse
from rcr_sumo.navigation.task_tracker import TaskTracker
from rcr_sumo.planning.task_plan import initial_buchi_states
from rcr_sumo.regions.growing import grow_regions
from rcr_sumo.regions.transition_system import build_transition_system
from tests.sim.towns import street_town

SNAP_M = 1.0
SOUTH_SIDEWALK, ROAD, NORTH_SIDEWALK = (5.0, 16.5), (10.0, 21.0), (5.0, 25.5)


def _ts():
    return build_transition_system(grow_regions(street_town()), goal_xy_m=(55.0, 25.5))


def test_entering_a_forbidden_region_breaks_the_task_and_names_it():
    ts = _ts()
    tracker = TaskTracker(parse("F goal & G !road"))
    tracker.start(ts, ts.region_at(*SOUTH_SIDEWALK))
    assert tracker.states
    assert tracker.walk_to(ts, *SOUTH_SIDEWALK, SNAP_M) is None  # same region: nothing new
    road = ts.region_at(*ROAD)
    assert tracker.walk_to(ts, *ROAD, SNAP_M) == road
    assert tracker.region == road and tracker.states == frozenset()


def test_progress_is_kept_across_replans_and_a_new_task_restarts_the_run():
    ts = _ts()
    road = ts.region_at(*ROAD)
    tracker = TaskTracker(parse(f"F({road} & F goal)"))
    tracker.start(ts, ts.region_at(*SOUTH_SIDEWALK))
    before = tracker.states
    assert tracker.walk_to(ts, *ROAD, SNAP_M) is None
    assert tracker.walk_to(ts, *NORTH_SIDEWALK, SNAP_M) is None
    after_road = tracker.states
    assert after_road != before  # the visit to the road counted
    tracker.start(ts, ts.region_at(*SOUTH_SIDEWALK))  # a replan: the run goes on
    assert tracker.states == after_road and tracker.region == ts.region_at(*NORTH_SIDEWALK)
    tracker.restart(parse("F goal & G !road"))
    assert tracker.states is None
    north = ts.region_at(*NORTH_SIDEWALK)
    tracker.start(ts, north)  # the next plan starts the new task's run where the agent is
    assert tracker.region == north
    assert tracker.states == initial_buchi_states(ts, tracker.buchi, north)
