"""Task plan and grid path together, as a relaxation trial asks for them."""

from rcr_sumo.ltl import parse, to_buchi
from rcr_sumo.maps.semantic_map import Label
from rcr_sumo.planning.global_path import CostMapConfig
from rcr_sumo.planning.route import plan_route
from rcr_sumo.regions.growing import grow_regions
from rcr_sumo.regions.transition_system import build_transition_system
from rcr_sumo.relaxation.rewrite import relax_regions
from tests.sim.towns import street_town

SIDEWALKS_ONLY = parse("F goal & G(!road & !crosswalk & !grass)")
START_XY = (5.0, 16.5)  # south sidewalk, beside the grass strip


def _trial(goal_xy, label, region_xy):
    ts = build_transition_system(grow_regions(street_town()), goal_xy_m=goal_xy)
    region = ts.region_at(*region_xy)
    assert ts.region_map.region(region).label is label
    task = relax_regions(SIDEWALKS_ONLY, {label.name.lower(): [region]})
    start = ts.region_at(*START_XY)
    args = (ts, to_buchi(task), start, START_XY, goal_xy, CostMapConfig())
    return region, plan_route(*args), plan_route(*args, through_region=region)


def test_a_trial_through_the_relaxed_region_gets_its_grid_path():
    crosswalk, (plan, path), (_, through) = _trial((55.0, 25.5), Label.CROSSWALK, (30.0, 21.0))
    assert crosswalk in plan.regions
    assert path.found and through.found
    assert through.length_m == path.length_m


def test_a_trial_whose_plan_avoids_the_relaxed_region_gets_no_grid_path():
    # The goal is along the same sidewalk: allowing the grass beside it changes no plan.
    beside_start = (START_XY[0], 13.5)
    grass, (plan, path), (same_plan, through) = _trial((55.0, 16.5), Label.GRASS, beside_start)
    assert plan.found and grass not in plan.regions
    assert path is not None and path.found  # asked without through_region, it is planned
    assert same_plan.regions == plan.regions and through is None
