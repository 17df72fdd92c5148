"""The local step: what the DWA is given (the obstacles, vehicles along their routes),
and what the agent does instead on a crossing it must hurry over or step back from.

The navigator (:mod:`rcr_sumo.navigator`) calls :func:`local_command` once the crossing
guard has said which path to follow; the agent's odometer lives here too.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from rcr_sumo.navigation.crossing_guard import CrossingGuard
from rcr_sumo.planning.crossing import CrossingConfig
from rcr_sumo.planning.dwa import (
    Circle,
    DwaCommand,
    DwaConfig,
    RobotState,
    dwa_control,
    lookahead_point,
    turn_on_the_spot,
)
from rcr_sumo.planning.global_path import Corridor
from rcr_sumo.planning.vehicle_prediction import route_circles
from rcr_sumo.sim.interface import MovingObstacle, Pose, World, unicycle_step


def local_command(
    state: RobotState,
    path_xy: np.ndarray,
    corridor: Corridor | None,
    circles: list[Circle],
    dwa: DwaConfig,
    guard: CrossingGuard,
    crossing: CrossingConfig,
) -> DwaCommand:
    """The DWA's command along ``path_xy``; hurrying over a crossing, with speed weighed
    ``crossing.hurry_weight_speed``; stepping back from one, turning on the spot first."""
    if guard.hurrying:
        dwa = replace(dwa, weight_speed=crossing.hurry_weight_speed)
    elif guard.stepping_back or guard.backing_off:
        turn = _turn_to_walk(state, path_xy, dwa)
        if turn is not None and _turn_keeps_inside(state, path_xy, corridor, dwa):
            return turn
    return dwa_control(state, path_xy, corridor, circles, dwa)


def dwa_circles(
    world: World, near: list[MovingObstacle], dwa: DwaConfig, along_routes: bool
) -> list[Circle]:
    """The obstacles as the DWA sees them: vehicles the world can route carried along
    their routes (turns included, ``along_routes``), the others along their velocities."""
    routes_of = getattr(world, "vehicle_routes", None)
    boxes = [o.obstacle_id for o in near if o.length_m > 0 and o.width_m > 0]
    if routes_of is None or not boxes or not along_routes:
        return _circles(near)
    routes = routes_of(boxes, dwa.predict_time_s)
    circles = []
    for o in near:
        route = routes.get(o.obstacle_id)
        if route is None:
            circles.extend(_circles([o]))
        else:
            circles.extend(route_circles(o, route, dwa.dt_s, dwa.steps))
    return circles


def _circles(obstacles: list[MovingObstacle]) -> list[Circle]:
    """The obstacles as the DWA sees them: moving circles covering each."""
    return [
        Circle(cx, cy, o.vx_mps, o.vy_mps, r)
        for o in obstacles
        for cx, cy, r in o.covering_circles()
    ]


def _turn_to_walk(state: RobotState, path_xy: np.ndarray, dwa: DwaConfig) -> DwaCommand | None:
    """Turning on the spot towards a path that starts behind the agent (stepping back off a
    crossing), or None once it faces the path within 30 degrees."""
    ahead = lookahead_point(path_xy, (state.x_m, state.y_m), 1.0)
    if math.hypot(ahead[0] - state.x_m, ahead[1] - state.y_m) < 0.3:
        return None  # at the end of the way back: no heading to turn to
    heading = math.atan2(ahead[1] - state.y_m, ahead[0] - state.x_m)
    if abs(math.remainder(heading - state.yaw_rad, math.tau)) <= math.radians(30.0):
        return None
    return turn_on_the_spot(state, heading, dwa)


def _turn_keeps_inside(
    state: RobotState, path_xy: np.ndarray, corridor: Corridor | None, dwa: DwaConfig
) -> bool:
    """Whether turning on the spot until the agent stands (it slides on as it brakes) keeps
    it inside its corridor, or it is outside already; else the DWA, which only takes arcs it
    can stop inside, turns it. On town10hd-known's pair 5 at ``9e12589`` the agent, a step
    onto a relaxed road at 1.35 m/s, turned to step back and slid 0.7 m on into a crosswalk
    its task forbade."""
    if corridor is None or corridor.blocked_at(state.x_m, state.y_m):
        return True
    pose = Pose(state.x_m, state.y_m, state.yaw_rad)
    speed_mps, yaw_rate_radps = state.speed_mps, state.yaw_rate_radps
    for _ in range(math.ceil(speed_mps / (dwa.max_accel_mps2 * dwa.dt_s)) + 1):  # to a stop
        now = RobotState(pose.x_m, pose.y_m, pose.yaw_rad, speed_mps, yaw_rate_radps)
        turn = _turn_to_walk(now, path_xy, dwa) or turn_on_the_spot(now, pose.yaw_rad, dwa)
        speed_mps, yaw_rate_radps = turn.speed_mps, turn.yaw_rate_radps
        pose = unicycle_step(pose, speed_mps, yaw_rate_radps, dwa.dt_s)
        if corridor.blocked_at(pose.x_m, pose.y_m):
            return False
        if speed_mps <= 0.0:
            break
    return True


class Odometer:
    """How far the agent has walked: the sum of its moves from step to step."""

    def __init__(self) -> None:
        self.walked_m = 0.0
        self._last_xy: tuple[float, float] | None = None

    def at(self, x_m: float, y_m: float) -> None:
        if self._last_xy is not None:
            self.walked_m += math.hypot(x_m - self._last_xy[0], y_m - self._last_xy[1])
        self._last_xy = (x_m, y_m)
