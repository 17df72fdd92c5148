"""What a world offers the navigator: the one boundary between planning and a simulator.

The navigator sees the world only through :class:`World`: the agent's pose and speed, the
clock, the moving obstacles near it, the ground truth its semantic sensor reads, and a way to
apply a velocity command and advance time. The pure-Python kinematic world
(:mod:`rcr_sumo.sim.kinematic`) implements it for tests; the SUMO bridge will implement it
with libsumo, and nothing above this floor will know the difference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from rcr_sumo.errors import SimulationError
from rcr_sumo.maps.semantic_map import SemanticMap


@dataclass(frozen=True)
class Pose:
    """Position [m] in the map's x/y frame and heading [rad], counter-clockwise from +x."""

    x_m: float
    y_m: float
    yaw_rad: float


@dataclass(frozen=True)
class MovingObstacle:
    """A vehicle, pedestrian or other mover as seen now.

    Either a circle (``radius_m``) or an oriented box (``length_m`` x ``width_m``, centred on
    (x, y), long side along ``heading_rad``). Velocity is its ground velocity [m/s].
    """

    obstacle_id: str
    x_m: float
    y_m: float
    vx_mps: float
    vy_mps: float
    heading_rad: float = 0.0
    length_m: float = 0.0
    width_m: float = 0.0
    radius_m: float = 0.0

    @property
    def speed_mps(self) -> float:
        return math.hypot(self.vx_mps, self.vy_mps)

    def covering_circles(self) -> list[tuple[float, float, float]]:
        """(x, y, r) circles whose union covers the obstacle (one for a circle)."""
        if self.length_m <= 0 or self.width_m <= 0:
            return [(self.x_m, self.y_m, self.radius_m)]
        count = max(1, math.ceil(self.length_m / self.width_m))
        piece_m = self.length_m / count
        radius = math.hypot(piece_m / 2, self.width_m / 2)
        ux, uy = math.cos(self.heading_rad), math.sin(self.heading_rad)
        offsets = [(-self.length_m / 2 + piece_m * (i + 0.5)) for i in range(count)]
        return [(self.x_m + ux * o, self.y_m + uy * o, radius) for o in offsets]


def unicycle_step(pose: Pose, speed_mps: float, yaw_rate_radps: float, dt_s: float) -> Pose:
    """One Euler step of the unicycle: the heading at the step's start carries the motion.

    Every world integrates the agent with this, the same discretisation as the DWA's
    rollouts, so what the local planner predicts is what a world does.
    """
    x = pose.x_m + speed_mps * math.cos(pose.yaw_rad) * dt_s
    y = pose.y_m + speed_mps * math.sin(pose.yaw_rad) * dt_s
    yaw = math.remainder(pose.yaw_rad + yaw_rate_radps * dt_s, math.tau)
    return Pose(x, y, yaw)


class UnicycleAgent:
    """The agent's body as every world keeps it: its pose, the last command, unicycle motion.

    A world sets ``_pose``, ``_command``, ``_speed_mps`` and ``_yaw_rate_radps`` when it
    starts; each step it computes :meth:`_commanded_pose`, puts the agent there, and calls
    :meth:`_moved_to`.
    """

    _pose: Pose
    _command: tuple[float, float]
    _speed_mps: float
    _yaw_rate_radps: float

    def agent_pose(self) -> Pose:
        return self._pose

    def agent_speed_mps(self) -> float:
        return self._speed_mps

    def agent_yaw_rate_radps(self) -> float:
        return self._yaw_rate_radps

    def apply_command(self, speed_mps: float, yaw_rate_radps: float) -> None:
        if not (math.isfinite(speed_mps) and math.isfinite(yaw_rate_radps)):
            raise SimulationError(f"command ({speed_mps}, {yaw_rate_radps}) is not finite")
        self._command = (float(speed_mps), float(yaw_rate_radps))

    def _commanded_pose(self, dt_s: float) -> Pose:
        speed, yaw_rate = self._command
        return unicycle_step(self._pose, speed, yaw_rate, dt_s)

    def _moved_to(self, pose: Pose) -> None:
        self._pose = pose
        self._speed_mps, self._yaw_rate_radps = self._command


@dataclass(frozen=True)
class PedestrianSignal:
    """The pedestrian light of the crossing the agent is on (distance 0) or heads into.

    ``state`` is ``green``, ``red``, ``yellow`` or ``off`` where the world knows it (empty
    otherwise); ``seconds_to_switch`` is the time until the light next changes and
    ``seconds_since_switch`` the time since it last did, None when the world cannot tell.
    ``clearance_s``: how long after a green ends the vehicles it held stay stopped (0 when
    the world cannot tell): an agent still on the crossing then is not yet in their way.
    """

    crossing_id: str
    green: bool
    distance_m: float
    seconds_to_switch: float | None = None
    state: str = ""
    seconds_since_switch: float | None = None
    clearance_s: float = 0.0


@dataclass(frozen=True)
class VehicleRoute:
    """Where a vehicle is going, and how fast it can get there.

    ``path_xy_m``: its front bumper's path from where it is now along the lanes it will take
    (through the junctions ahead, turns included), as far as it could drive within the
    horizon the world was asked about. Along that path it can go no faster than accelerating
    at ``max_accel_mps2`` up to ``max_speed_mps``; ``decel_mps2`` is how hard it brakes
    in comfort. ``stop_at_m``: an arc length it cannot pass for the next ``red_for_s``
    seconds (its light is red), or None. ``accel_mps2``: its acceleration now (negative:
    it is braking).
    """

    vehicle_id: str
    path_xy_m: np.ndarray  # (N, 2); path_xy_m[0] is the front bumper now
    speed_mps: float
    max_speed_mps: float
    max_accel_mps2: float
    length_m: float
    width_m: float
    decel_mps2: float = 4.5  # SUMO's default for passenger cars
    stop_at_m: float | None = None
    red_for_s: float = 0.0
    accel_mps2: float = 0.0


@runtime_checkable
class World(Protocol):
    """A simulated world with one agent in it."""

    @property
    def ground_map(self) -> SemanticMap:
        """The true semantic map; only the agent's sensor reads it."""
        ...

    @property
    def time_s(self) -> float: ...

    def agent_pose(self) -> Pose: ...

    def agent_speed_mps(self) -> float:
        """Current forward speed [m/s]."""
        ...

    def agent_yaw_rate_radps(self) -> float: ...

    def apply_command(self, speed_mps: float, yaw_rate_radps: float) -> None:
        """Velocities for the agent until the next command."""
        ...

    def step(self) -> None:
        """Advance time by one simulation step."""
        ...

    def nearby_obstacles(self, range_m: float) -> list[MovingObstacle]:
        """Moving obstacles whose centre is within ``range_m`` of the agent."""
        ...

    def pedestrian_signal_ahead(self) -> PedestrianSignal | None:
        """The crossing light ahead, or None (none near, or the world has no signals)."""
        ...

    # Optional (not part of the protocol, so existing worlds stay worlds):
    #     pedestrian_signal_at(x_m, y_m) -> PedestrianSignal | None
    # the light of the crossing at a point. The navigator prefers it, asking about the
    # point where its path enters a crosswalk, and falls back to pedestrian_signal_ahead.
    #     vehicle_routes(vehicle_ids, horizon_s) -> dict[str, VehicleRoute]
    # where those vehicles are going within horizon_s; the crossing guard predicts a vehicle
    # with a route along it, and one without along a straight line.
