"""The local step while stepping back off a crossing: never out of the corridor on the way."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from rcr_sumo.navigation.local_control import local_command
from rcr_sumo.planning.crossing import CrossingConfig
from rcr_sumo.planning.dwa import DwaConfig, RobotState, turn_on_the_spot
from rcr_sumo.planning.global_path import Corridor
from rcr_sumo.sim.interface import Pose, unicycle_step

DWA = DwaConfig()
CELL_M = 0.1
EDGE_Y_M = 5.3  # the sidewalk and a relaxed road end here to the west of EDGE_X_M (beyond: a
EDGE_X_M = 9.9  # crosswalk the task forbids); east of EDGE_X_M the relaxed road goes on


def _corridor() -> Corridor:
    """20 m x 20 m from the origin, allowed at y >= EDGE_Y_M or x >= EDGE_X_M."""
    n = int(20 / CELL_M)
    allowed = np.zeros((n, n), bool)
    allowed[round(EDGE_Y_M / CELL_M) :, :] = True
    allowed[:, round(EDGE_X_M / CELL_M) :] = True
    return Corridor(0, 0, allowed, np.where(allowed, 1.0, np.inf), CELL_M, (0.0, 0.0))


def _forbidden(xs, ys) -> np.ndarray:
    return (np.asarray(ys) < EDGE_Y_M) & (np.asarray(xs) < EDGE_X_M)


STEPPING_BACK = SimpleNamespace(hurrying=False, stepping_back=True, backing_off=False)
# a step onto the road at walking speed, heading south past the crosswalk's corner 0.75 m
# ahead; the way back runs north-west to the kerb it came from
START = RobotState(10.0, 6.05, -1.41, 1.35, 0.15)
WAY_BACK = np.array([[10.0, 6.05], [7.0, 8.05]])


def _walk(command_of, steps=60):
    """The agent's positions under ``command_of(state)``, and where it ends."""
    state, xy = START, []
    for _ in range(steps):
        command = command_of(state)
        pose = unicycle_step(
            Pose(state.x_m, state.y_m, state.yaw_rad),
            command.speed_mps,
            command.yaw_rate_radps,
            DWA.dt_s,
        )
        state = RobotState(
            pose.x_m, pose.y_m, pose.yaw_rad, command.speed_mps, command.yaw_rate_radps
        )
        xy.append((pose.x_m, pose.y_m))
    return state, np.array(xy)


def test_stepping_back_at_speed_turns_without_sliding_into_what_the_corridor_leaves_out():
    corridor = _corridor()
    # turning on the spot towards the way back (the short way, over the west) slides on
    # over the edge while it brakes
    heading = math.atan2(*(WAY_BACK[1] - WAY_BACK[0])[::-1])
    _, turning = _walk(lambda s: turn_on_the_spot(s, heading, DWA))
    assert _forbidden(*turning.T).any()
    # the step back keeps to the corridor: the DWA turns it on an arc it can stop inside
    state, walked = _walk(
        lambda s: local_command(s, WAY_BACK, corridor, [], DWA, STEPPING_BACK, CrossingConfig())
    )
    assert not _forbidden(*walked.T).any()
    assert state.y_m > START.y_m  # and it does go back


def test_a_turn_that_stays_inside_is_still_made_on_the_spot():
    start_far = RobotState(10.0, 7.5, -1.41, 1.35, 0.15)  # 2.2 m from the edge
    way_back = np.array([[10.0, 7.5], [7.0, 9.5]])
    heading = math.atan2(*(way_back[1] - way_back[0])[::-1])
    command = local_command(
        start_far, way_back, _corridor(), [], DWA, STEPPING_BACK, CrossingConfig()
    )
    turn = turn_on_the_spot(start_far, heading, DWA)
    assert (command.speed_mps, command.yaw_rate_radps) == (turn.speed_mps, turn.yaw_rate_radps)
