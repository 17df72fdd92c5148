"""Issue 15's scripted crossings in SUMO: the navigator on the grid with one car, the car's
behaviour read from SUMO's speeds. The agent walks north on the west sidewalk of the road
B1-B0 and crosses it on :B1_c2 (x 96.8 -> 103.2 at y = 94.8), on its green (B1's east-west
phase, from SUMO's 45 s; the agent appears at 45 s), to the east sidewalk.

The late yellow crosses :B1_c0 (north of B1, y = 105.2) westwards on its green, which
begins at SUMO's 45 s as B0B1's light turns red.

The other checks of the issue live beside the bridge: a car following the agent in its
lane onto the crosswalk (test_person.py, near a crossing's end), a car inserted just behind
the agent (test_departures.py).
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

import rcr_sumo.sim.sumo.vehicle_routes as vehicle_routes
from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.sumo.config import SumoConfig
from tests.sim.sumo.crossing_runs import CONFIG, NoRoutesWorld, grid_ground, navigate, one_vehicle

pytestmark = [pytest.mark.sumo, pytest.mark.slow]

START, GOAL = Pose(95.75, 82.75, math.pi / 2), (104.25, 82.75)
ON_GREEN = SumoConfig(warmup_s=44.0)
# the guard without the routes SUMO knows (straight lines) and without the watch on the
# crossing, which would otherwise rescue it
STRAIGHT_LINES = replace(CONFIG, crossing=replace(CONFIG.crossing, watch_on_crossing=False))
# a car turning through B1 onto B1B0 never drives slower than this on its own (SUMO's
# speeds with no agent in its way: 5.7 m/s turning right, 6.2 m/s turning left)
OWN_TURN_SPEED_MPS = 5.0


@pytest.fixture(scope="module")
def ground():
    return grid_ground()


def _crossed_after_the_car(run, within_s=5.0, gone=lambda car: car[1] < 90.0):
    """The agent stepped onto the street once, after the car had left the crosswalk
    (``gone``; by default southwards), and within ``within_s`` of it (no waiting forever)."""
    (entry,) = run.entries()
    gone = next(i for i, car in enumerate(run.car) if car is not None and gone(car))
    assert gone <= entry
    assert run.times_s[entry] - run.times_s[gone] < within_s


def test_a_car_turning_right_into_the_crosswalk(ground, cache_dir, tmp_path):
    # from A1B1 (eastbound), right onto B1B0 over :B1_c2 as the agent reaches the kerb;
    # its heading points along A1B1, past the crosswalk, until it turns
    traffic = one_vehicle(tmp_path, "A1B1 B1B0", depart_s=46.0)
    run = navigate(ground, traffic, START, GOAL, cache_dir, sumo=ON_GREEN)
    assert run.status.name == "REACHED" and not run.collided
    assert "vehicle approaching" in run.waiting
    _crossed_after_the_car(run)
    assert min(run.car_speeds()) > OWN_TURN_SPEED_MPS  # it never had to brake for the agent
    # predicted along straight lines, the agent stepped out in front of it: it had to brake
    run = navigate(ground, traffic, START, GOAL, cache_dir, sumo=ON_GREEN,
                   world_type=NoRoutesWorld, config=STRAIGHT_LINES)
    assert min(run.car_speeds()) < OWN_TURN_SPEED_MPS - 1.0


def test_a_car_already_inside_the_junction(ground, cache_dir, tmp_path):
    # from C1B1 (westbound), left through B1 onto B1B0: inside the junction, heading west,
    # as the agent reaches the kerb; it leaves over :B1_c2
    traffic = one_vehicle(tmp_path, "C1B1 B1B0", depart_s=44.0)
    run = navigate(ground, traffic, START, GOAL, cache_dir, sumo=ON_GREEN)
    assert run.status.name == "REACHED" and not run.collided
    in_junction = [i for i, car in enumerate(run.car)
                   if car is not None and 92.8 < car[0] < 107.2 and 92.8 < car[1] < 107.2]
    assert any(run.waiting[i] == "vehicle approaching" for i in in_junction)
    _crossed_after_the_car(run)
    assert min(run.car_speeds()) > OWN_TURN_SPEED_MPS
    # along straight lines it looked bound west, past the crosswalk: the agent stepped on
    # and the car stopped dead inside the junction
    run = navigate(ground, traffic, START, GOAL, cache_dir, sumo=ON_GREEN,
                   world_type=NoRoutesWorld, config=STRAIGHT_LINES)
    assert min(run.car_speeds()) < 0.5


def test_stopped_at_the_edge_the_agent_backs_off_and_the_car_goes(ground, cache_dir, tmp_path):
    # the left turner of the test above, 3 s later: it comes into the guard's range (50 m)
    # as the agent steps onto the crosswalk; the agent stops at its very edge, where SUMO
    # has it on the crossing, in the car's way
    traffic = one_vehicle(tmp_path, "C1B1 B1B0", depart_s=47.0)
    run = navigate(ground, traffic, START, GOAL, cache_dir, sumo=ON_GREEN, max_s=60.0)
    assert run.status.name == "REACHED" and not run.collided
    _crossed_after_the_car(run, within_s=8.0)  # it turns round twice
    assert min(run.car_speeds()) > OWN_TURN_SPEED_MPS  # the agent was out of its way
    # waiting where it stopped, the car waited inside the junction for the agent and the
    # agent for the car, to the end
    stay = replace(CONFIG, crossing=replace(CONFIG.crossing, back_off_m=0.0))
    run = navigate(ground, traffic, START, GOAL, cache_dir, sumo=ON_GREEN, max_s=60.0,
                   config=stay)
    assert run.status.name == "RUNNING" and not run.entries()
    assert run.car_speeds()[-300:] == [0.0] * 300  # standing for the last 30 s


def test_a_car_running_a_late_yellow(ground, cache_dir, tmp_path, monkeypatch):
    # northbound on B0B1 at 15 m/s through B1 and over :B1_c0, 1.5-2.5 s after its light
    # turned red (a driver who keeps going after a late yellow: SUMO's jmDriveAfterRedTime);
    # the agent waits on the east sidewalk of B1B2 for the green that begins as it turns red
    traffic = one_vehicle(tmp_path, "B0B1 B1B2", depart_s=43.5, speed="max", red_running_s=3.0)
    start, goal = Pose(104.25, 116.0, -math.pi / 2), (95.75, 116.0)
    late = SumoConfig(warmup_s=33.0)
    run = navigate(ground, traffic, start, goal, cache_dir, sumo=late)
    assert run.status.name == "REACHED" and not run.collided
    # it waited from the moment the car could no longer stop at its red in comfort
    waits = [i for i, w in enumerate(run.waiting) if w == "vehicle approaching"]
    assert waits and run.car[waits[0]][1] < 92.8 - 20.0  # 20 m before its stop line
    _crossed_after_the_car(run, gone=lambda car: car[1] > 110.0)
    assert min(run.car_speeds()) > 15.0  # it never braked
    # trusting the red light, the agent stepped out in front of it and it had to brake
    monkeypatch.setattr(vehicle_routes, "RED_RUNNING_SLACK_M", math.inf)
    run = navigate(ground, traffic, start, goal, cache_dir, sumo=late)
    assert min(run.car_speeds()) < 12.0
