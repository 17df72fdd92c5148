"""Vehicles as the agent's planners see them: oriented boxes from SUMO's front bumpers.

SUMO reports a vehicle's front bumper and the lane's angle there; :func:`vehicle_obstacle`
turns that into a box, with its rear on the path the front took (:class:`VehicleTrails`).
The rest is where a vehicle is relative to the agent. No libsumo here.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from rcr_sumo.sim.interface import MovingObstacle, Pose


def sumo_angle_deg(yaw_rad: float) -> float:
    """SUMO's angle (degrees clockwise from north) of a yaw (radians ccw from +x)."""
    return (90.0 - math.degrees(yaw_rad)) % 360.0


def yaw_from_sumo_angle(angle_deg: float) -> float:
    return math.remainder(math.radians(90.0 - angle_deg), math.tau)


def vehicle_obstacle(
    vehicle_id: str, front_xy_m: tuple[float, float], angle_deg: float, speed_mps: float,
    length_m: float, width_m: float, rear_xy_m: tuple[float, float] | None = None,
) -> MovingObstacle:
    """A vehicle as an oriented box: SUMO's position is its front bumper's centre.

    Without ``rear_xy_m`` the box lies along SUMO's angle. With it (where the front was one
    length ago, see :class:`VehicleTrails`) the box spans front to rear: SUMO's angle is
    the lane's at the front bumper, so on a junction's tight turn a box along it swings the
    car's rear out over the kerb, where the real body cuts the turn's inside.
    """
    yaw = yaw_from_sumo_angle(angle_deg)
    ux, uy = math.cos(yaw), math.sin(yaw)
    heading = yaw
    if rear_xy_m is None:
        x = front_xy_m[0] - ux * length_m / 2
        y = front_xy_m[1] - uy * length_m / 2
    else:
        x = (front_xy_m[0] + rear_xy_m[0]) / 2
        y = (front_xy_m[1] + rear_xy_m[1]) / 2
        heading = math.atan2(front_xy_m[1] - rear_xy_m[1], front_xy_m[0] - rear_xy_m[0])
    return MovingObstacle(
        vehicle_id, x, y, speed_mps * ux, speed_mps * uy,
        heading_rad=heading, length_m=length_m, width_m=width_m,
    )


class VehicleTrails:
    """Where each vehicle's front bumper has been lately, to place its rear on its path."""

    def __init__(self, spacing_m: float = 0.25):
        self._spacing_m = spacing_m
        self._trails: dict[str, list[tuple[float, float]]] = {}  # newest last
        self._kept_m: dict[str, float] = {}  # the length each trail was last trimmed to

    def update(
        self,
        fronts: dict[str, tuple[float, float]],
        keep_m: dict[str, float],
        angles_deg: dict[str, float] | None = None,
    ) -> None:
        """Record this step's fronts; forget vehicles not seen now; keep ``keep_m`` of each.

        With ``angles_deg`` (SUMO's angles now), a vehicle seen for the first time starts
        its trail ``keep_m`` straight back along its angle: its body lies there before it
        moves, so turning in its first metres does not swing its rear sideways. Without it
        a car SUMO inserted at a lane's start beside a junction and that turned at once had
        its box laid along its new angle, across the agent 3 m behind it (village reactive
        15 at ``d01f041``, counted a collision). So does a vehicle whose front jumped
        sideways (SUMO changes lanes in one step): a trail across the jump put a car that
        had just changed lanes and stopped diagonally over the crosswalk in front of it
        (downtown reactive 92 at ``b7f4ff2``, counted a collision 1.2 m ahead of its bumper)."""
        trails = {}
        for vid, front in fronts.items():
            trail = self._trails.get(vid)
            if angles_deg is not None and (
                trail is None or _jumped(trail[-1], front, angles_deg[vid])
            ):
                trail = [_behind(front, angles_deg[vid], keep_m[vid])]
            elif trail is None:
                trail = []
            if not trail or math.dist(trail[-1], front) >= self._spacing_m:
                trail.append(front)
                _trim(trail, keep_m[vid])
            elif keep_m[vid] != self._kept_m.get(vid):
                _trim(trail, keep_m[vid])
            # (an unchanged trail of an unchanged length stays trimmed: most cars in range
            # stand or crawl, and trimming each of them every step was a tenth of the bridge)
            trails[vid] = trail
        self._trails = trails
        self._kept_m = dict(keep_m)

    def rear(self, vid: str, front: tuple[float, float], length_m: float):
        """The point ``length_m`` behind ``front`` along the trail; None if it is shorter."""
        walked_m, previous = 0.0, front
        for point in reversed(self._trails.get(vid, ())):
            step_m = math.dist(previous, point)
            if walked_m + step_m >= length_m and step_m > 0:
                t = (length_m - walked_m) / step_m
                return (
                    previous[0] + t * (point[0] - previous[0]),
                    previous[1] + t * (point[1] - previous[1]),
                )
            walked_m, previous = walked_m + step_m, point
        return None


# A front that moved this far since the trail's last point, in a direction this far off its
# heading, jumped (a lane change) rather than drove there: its trail starts again.
JUMP_M = 1.0
JUMP_ANGLE_DEG = 45.0


def _jumped(last: tuple[float, float], front: tuple[float, float], angle_deg: float) -> bool:
    moved_m = math.dist(last, front)
    if moved_m <= JUMP_M:
        return False
    direction = math.atan2(front[1] - last[1], front[0] - last[0])
    off_rad = abs(math.remainder(direction - yaw_from_sumo_angle(angle_deg), math.tau))
    return off_rad > math.radians(JUMP_ANGLE_DEG)


def _behind(front: tuple[float, float], angle_deg: float, distance_m: float) -> tuple[float, float]:
    """The point ``distance_m`` straight back from ``front`` against SUMO's angle."""
    yaw = yaw_from_sumo_angle(angle_deg)
    return (front[0] - distance_m * math.cos(yaw), front[1] - distance_m * math.sin(yaw))


def _trim(trail: list[tuple[float, float]], keep_m: float) -> None:
    """Drop the oldest points beyond the first one ``keep_m`` behind the newest."""
    walked_m = 0.0
    for i in range(len(trail) - 1, 0, -1):
        walked_m += math.dist(trail[i], trail[i - 1])
        if walked_m >= keep_m:
            del trail[: i - 1]
            return


def has_passed(vehicle: MovingObstacle, pose: Pose) -> bool:
    """Whether the agent is behind the vehicle's front (it drives away from the agent)."""
    front_x = vehicle.x_m + math.cos(vehicle.heading_rad) * vehicle.length_m / 2
    front_y = vehicle.y_m + math.sin(vehicle.heading_rad) * vehicle.length_m / 2
    along = (pose.x_m - front_x) * math.cos(vehicle.heading_rad) + (
        pose.y_m - front_y
    ) * math.sin(vehicle.heading_rad)
    return along < 0.0


def ahead_of_rear_m(vehicle: MovingObstacle, pose: Pose) -> float:
    """How far the agent is ahead of the vehicle's rear, along the vehicle."""
    return (
        (pose.x_m - vehicle.x_m) * math.cos(vehicle.heading_rad)
        + (pose.y_m - vehicle.y_m) * math.sin(vehicle.heading_rad)
        + vehicle.length_m / 2
    )


def within(obstacles: Sequence[MovingObstacle], pose: Pose, range_m: float) -> list[MovingObstacle]:
    """The obstacles whose centre is within ``range_m`` of the agent."""
    # a plain loop: a handful of vehicles is cheaper than numpy's call overhead
    x, y = pose.x_m, pose.y_m
    return [o for o in obstacles if math.hypot(o.x_m - x, o.y_m - y) <= range_m]
