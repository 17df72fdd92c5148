"""A pure-Python world: a unicycle agent and scripted constant-velocity movers.

It stands in for SUMO in tests: exact kinematics, no traffic logic. Movers follow
straight lines at constant velocity (or stand still); the world records every step where the
agent's circle overlapped a mover, and the label of the cell under the agent, so tests can
check both safety and the task's constraints.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from rcr_sumo.errors import SimulationError
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.sim.interface import MovingObstacle, PedestrianSignal, Pose


@dataclass(frozen=True)
class KinematicConfig:
    dt_s: float = 0.1
    agent_radius_m: float = 0.3

    def __post_init__(self) -> None:
        if not (self.dt_s > 0 and math.isfinite(self.dt_s)):
            raise SimulationError(f"dt_s must be positive, got {self.dt_s}")
        if not self.agent_radius_m > 0:
            raise SimulationError(f"agent_radius_m must be positive, got {self.agent_radius_m}")


@dataclass
class ScriptedMover:
    """A mover at (x, y) at time 0, moving with constant velocity (vx, vy)."""

    obstacle_id: str
    x_m: float
    y_m: float
    vx_mps: float = 0.0
    vy_mps: float = 0.0
    radius_m: float = 0.5
    length_m: float = 0.0
    width_m: float = 0.0

    def at(self, time_s: float) -> MovingObstacle:
        heading = math.atan2(self.vy_mps, self.vx_mps) if (self.vx_mps or self.vy_mps) else 0.0
        return MovingObstacle(
            self.obstacle_id,
            self.x_m + self.vx_mps * time_s,
            self.y_m + self.vy_mps * time_s,
            self.vx_mps,
            self.vy_mps,
            heading_rad=heading,
            length_m=self.length_m,
            width_m=self.width_m,
            radius_m=self.radius_m,
        )


@dataclass
class KinematicWorld:
    """A unicycle agent on a semantic map among scripted movers (implements ``World``)."""

    ground_map: SemanticMap
    start: Pose
    movers: list[ScriptedMover] = field(default_factory=list)
    config: KinematicConfig = KinematicConfig()

    def __post_init__(self) -> None:
        self._pose = self.start
        self._speed_mps = 0.0
        self._yaw_rate_radps = 0.0
        self._command = (0.0, 0.0)
        self._time_s = 0.0
        self.collisions: list[tuple[float, str]] = []  # (time_s, mover id)
        self.visited_labels: list[Label] = [self._label_under_agent()]
        self.trace: list[Pose] = [self._pose]

    @property
    def time_s(self) -> float:
        return self._time_s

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

    def step(self) -> None:
        """Euler step of the unicycle, same discretisation as the DWA's rollouts."""
        dt = self.config.dt_s
        speed, yaw_rate = self._command
        pose = self._pose
        x = pose.x_m + speed * math.cos(pose.yaw_rad) * dt
        y = pose.y_m + speed * math.sin(pose.yaw_rad) * dt
        yaw = math.remainder(pose.yaw_rad + yaw_rate * dt, math.tau)
        self._pose = Pose(x, y, yaw)
        self._speed_mps, self._yaw_rate_radps = speed, yaw_rate
        self._time_s += dt
        self.visited_labels.append(self._label_under_agent())
        self.trace.append(self._pose)
        self._record_collisions()

    def nearby_obstacles(self, range_m: float) -> list[MovingObstacle]:
        here = self._pose
        seen = (mover.at(self._time_s) for mover in self.movers)
        return [o for o in seen if math.hypot(o.x_m - here.x_m, o.y_m - here.y_m) <= range_m]

    def pedestrian_signal_ahead(self) -> PedestrianSignal | None:
        return None

    def _label_under_agent(self) -> Label:
        return self.ground_map.label_at(self._pose.x_m, self._pose.y_m)

    def _record_collisions(self) -> None:
        here = self._pose
        for mover in self.movers:
            for cx, cy, radius in mover.at(self._time_s).covering_circles():
                if math.hypot(cx - here.x_m, cy - here.y_m) < radius + self.config.agent_radius_m:
                    self.collisions.append((self._time_s, mover.obstacle_id))
                    break
