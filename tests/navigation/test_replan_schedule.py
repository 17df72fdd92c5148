"""The replan schedule on its own: what newly seen ground brings the next replan forward."""

import math

import numpy as np
import pytest

from rcr_sumo.maps.semantic_map import Label
from rcr_sumo.navigation.replan_schedule import ReplanSchedule
from rcr_sumo.navigator import NavigatorConfig
from rcr_sumo.planning.global_path import Corridor, GlobalPath
from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.perception import AgentMap, Observation
from tests.sim.towns import RESOLUTION_M, open_field

CONFIG = NavigatorConfig()
FREE = np.array([Label.SIDEWALK], np.uint8)  # as under "sidewalks only"
PLANNED_S = 10.0
Y_M = 50.0  # the path runs along y = 50 m from x = 5 to 95 m; the agent stands at x = 5


def _world(block: tuple[float, float] | None = None, label=Label.BUILDING):
    """A 100 m field, a schedule that planned at 10 s, a straight path across the field."""
    field = open_field(100.0)
    if block is not None:
        labels = field.labels.copy()
        row, col = (int(v) for v in field.cell_of(*block))
        labels[row, col] = label
        field = field.with_labels(labels, None)
    agent_map = AgentMap(field)
    schedule = ReplanSchedule(CONFIG, agent_map, field, FREE)
    schedule.planned(PLANNED_S)
    shape = field.shape
    corridor = Corridor(0, 0, np.ones(shape, bool), np.ones(shape), RESOLUTION_M, (0.0, 0.0))
    path = GlobalPath(True, smoothed_xy_m=np.array([[5.0, Y_M], [95.0, Y_M]]), corridor=corridor)
    return field, agent_map, schedule, path


def _see_all(field, agent_map) -> Observation:
    window = (slice(0, field.shape[0]), slice(0, field.shape[1]))
    return Observation(window, agent_map.reveal(np.ones(field.shape, bool), window))


def test_a_new_task_or_no_path_replans_at_once_and_a_plan_waits_for_news():
    field, agent_map, schedule, path = _world()
    assert not schedule.replan_due(PLANNED_S + 100.0, has_path=True)
    assert schedule.replan_due(PLANNED_S, has_path=False)
    schedule.new_task(FREE)
    assert schedule.replan_due(PLANNED_S, has_path=True)


def test_ground_that_confirms_the_path_waits_for_the_periodic_replan():
    field, agent_map, schedule, path = _world()
    schedule.note_new_ground(_see_all(field, agent_map), path, (5.0, Y_M))
    assert schedule.due_s == PLANNED_S + CONFIG.periodic_replan_s
    assert not schedule.replan_due(PLANNED_S + CONFIG.periodic_replan_s - 0.1, has_path=True)
    assert schedule.replan_due(PLANNED_S + CONFIG.periodic_replan_s, has_path=True)


@pytest.mark.parametrize(
    ("ahead_m", "wait_s"),
    [
        (3.0, -math.inf),  # within urgent_change_distance_m: at once
        (10.0, CONFIG.min_replan_interval_s),
        (30.0, CONFIG.far_replan_interval_s),  # beyond far_change_distance_m
    ],
)
def test_a_building_on_the_path_left_replans_the_sooner_the_closer(ahead_m, wait_s):
    field, agent_map, schedule, path = _world(block=(5.0 + ahead_m, Y_M))
    schedule.note_new_ground(_see_all(field, agent_map), path, (5.0, Y_M))
    assert schedule.due_s == pytest.approx(PLANNED_S + wait_s)


def test_a_building_off_the_path_or_behind_the_agent_does_not_hurry_the_replan():
    for block, agent_x in (((20.0, Y_M + 3.0), 5.0), ((20.0, Y_M), 40.0)):
        field, agent_map, schedule, path = _world(block=block)
        schedule.note_new_ground(_see_all(field, agent_map), path, (agent_x, Y_M))
        assert schedule.due_s == PLANNED_S + CONFIG.periodic_replan_s


@pytest.mark.parametrize(
    ("free", "wait_s"),
    [
        ((Label.SIDEWALK,), CONFIG.min_replan_interval_s),  # "G !grass": grass contradicts
        ((Label.SIDEWALK, Label.GRASS), CONFIG.periodic_replan_s),  # grass allowed
    ],
)
def test_grass_on_the_path_contradicts_it_only_when_the_task_constrains_grass(free, wait_s):
    field, agent_map, schedule, path = _world(block=(15.0, Y_M), label=Label.GRASS)
    schedule.new_task(np.array(free, np.uint8))
    schedule.planned(PLANNED_S)
    schedule.note_new_ground(_see_all(field, agent_map), path, (5.0, Y_M))
    assert schedule.due_s == pytest.approx(PLANNED_S + wait_s)


def test_the_policy_sees_the_plan_every_trigger_interval_while_there_is_a_path():
    _, _, schedule, path = _world()
    interval_s = CONFIG.trigger_check_interval_s
    assert schedule.trigger_due(0.0, path)  # never checked yet
    schedule.trigger_checked(PLANNED_S)
    assert not schedule.trigger_due(PLANNED_S + interval_s - 0.01, path)
    # a clock summed from dt steps lands a hair below the multiple: still due
    assert schedule.trigger_due(PLANNED_S + interval_s - 1e-9, path)
    assert not schedule.trigger_due(PLANNED_S + 2 * interval_s, None)
    assert not schedule.trigger_due(PLANNED_S + 2 * interval_s, GlobalPath(False, "blocked"))


def _stand(schedule, poses, held=False, start_s=PLANNED_S, dt_s=0.1):
    """Feed the schedule one pose a step; the times at which a replan fell due."""
    due_at = []
    for step, (x_m, y_m) in enumerate(poses):
        time_s = start_s + step * dt_s
        schedule.note_progress(time_s, Pose(x_m, y_m, 0.0), held)
        if schedule.replan_due(time_s, has_path=True):
            due_at.append(round(time_s, 1))
            schedule.planned(time_s)
    return due_at


def test_an_agent_circling_on_the_spot_unheld_replans_every_stuck_replan_s():
    _, _, schedule, _ = _world()
    # circling 0.1 m round a point for 25 s (the DWA before a crosswalk's mouth)
    angles = np.arange(250) * 0.15
    poses = np.stack([5.0 + 0.1 * np.cos(angles), Y_M + 0.1 * np.sin(angles)], axis=1)
    assert _stand(schedule, poses) == [
        pytest.approx(PLANNED_S + CONFIG.stuck_replan_s),
        pytest.approx(PLANNED_S + 2 * CONFIG.stuck_replan_s),
    ]


def test_an_agent_held_at_a_kerb_or_walking_does_not_replan_for_standing_still():
    _, _, schedule, _ = _world()
    still = [(5.0, Y_M)] * 250
    assert _stand(schedule, still, held=True) == []
    walking = [(5.0 + 0.14 * step, Y_M) for step in range(250)]
    assert _stand(schedule, walking, start_s=PLANNED_S + 30.0) == []


def test_entering_a_region_outside_the_corridor_replans_once():
    field, _, schedule, _ = _world()
    allowed = np.zeros(field.shape, bool)
    allowed[int((Y_M - 2.0) / RESOLUTION_M) : int((Y_M + 2.0) / RESOLUTION_M), :] = True
    corridor = Corridor(0, 0, allowed, np.ones(field.shape), RESOLUTION_M, (0.0, 0.0))
    path = GlobalPath(True, smoothed_xy_m=np.array([[5.0, Y_M], [95.0, Y_M]]), corridor=corridor)
    inside, outside = Pose(5.0, Y_M, 0.0), Pose(5.0, Y_M - 3.0, 0.0)
    schedule.note_region("sidewalk_1", inside, path)
    assert not schedule.replan_due(PLANNED_S + 0.1, has_path=True)  # in a corridor region
    schedule.note_region("sidewalk_1", outside, path)
    assert not schedule.replan_due(PLANNED_S + 0.2, has_path=True)  # the same region: no news
    schedule.note_region("sidewalk_2", outside, path)
    assert schedule.replan_due(PLANNED_S + 0.3, has_path=True)  # a new region, off the corridor
    schedule.planned(PLANNED_S + 0.3)
    schedule.note_region("sidewalk_2", outside, path)
    assert not schedule.replan_due(PLANNED_S + 0.4, has_path=True)  # once per entry
