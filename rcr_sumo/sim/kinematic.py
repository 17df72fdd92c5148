"""A pure-Python world: a unicycle agent and scripted movers.

It stands in for SUMO in tests: exact kinematics, no traffic logic. Movers follow
straight lines at constant velocity (or stand still), or a polyline at constant speed
(:class:`PathMover`, a car turning through a junction), and the world tells their routes as
SUMO's does (``vehicle_routes``); the world records every step where the
agent's circle overlapped a mover, and the label of the cell under the agent, so tests can
check both safety and the task's constraints. Pedestrian lights are scripted boxes with a
fixed green/red cycle (:class:`ScriptedSignal`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from rcr_sumo.errors import SimulationError
from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.sim.interface import (
    MovingObstacle,
    PedestrianSignal,
    Pose,
    UnicycleAgent,
    VehicleRoute,
)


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

    def route(self, time_s: float, horizon_s: float) -> VehicleRoute | None:
        """Its straight line ahead over the horizon (a vehicle only: a box)."""
        if self.length_m <= 0 or self.width_m <= 0:
            return None
        now = self.at(time_s)
        speed = now.speed_mps
        ux, uy = math.cos(now.heading_rad), math.sin(now.heading_rad)
        front = (now.x_m + ux * self.length_m / 2, now.y_m + uy * self.length_m / 2)
        ahead_m = speed * horizon_s
        path = np.array([front, (front[0] + ux * ahead_m, front[1] + uy * ahead_m)])
        return VehicleRoute(self.obstacle_id, path, speed, speed, 0.0, self.length_m, self.width_m)


@dataclass
class PathMover:
    """A vehicle whose front bumper drives along ``path_xy_m`` at ``speed_mps`` from
    ``start_s`` on (standing at the path's start before), its box behind the front along
    the path; it stops at the path's end. Standing, its route says it may set off at
    ``max_accel_mps2``, though it jumps to its speed at ``start_s``: a test that needs the
    route to bound it lets it start before the agent decides."""

    obstacle_id: str
    path_xy_m: tuple[tuple[float, float], ...]
    speed_mps: float
    length_m: float = 5.0
    width_m: float = 1.8
    start_s: float = 0.0
    max_accel_mps2: float = 2.6

    def __post_init__(self) -> None:
        path = np.asarray(self.path_xy_m, float).reshape(-1, 2)
        if len(path) < 2 or not self.speed_mps >= 0:
            raise SimulationError(f"mover {self.obstacle_id!r} needs a path and a speed >= 0")
        self._path = path
        self._s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(path, axis=0).T))])

    def _front_s(self, time_s: float) -> float:
        return float(min(self._s[-1], self.speed_mps * max(0.0, time_s - self.start_s)))

    def _point(self, s_m: float) -> tuple[float, float]:
        return (
            float(np.interp(s_m, self._s, self._path[:, 0])),
            float(np.interp(s_m, self._s, self._path[:, 1])),
        )

    def _moving(self, time_s: float) -> bool:
        return time_s >= self.start_s and self._front_s(time_s) < self._s[-1]

    def at(self, time_s: float) -> MovingObstacle:
        front_s = self._front_s(time_s)
        front = self._point(front_s)
        rear = self._point(front_s - self.length_m)
        if front_s < self.length_m:  # the rear before the path's start: along its first leg
            ux, uy = self._path[1] - self._path[0]
            norm = math.hypot(ux, uy)
            rear = (front[0] - ux / norm * self.length_m, front[1] - uy / norm * self.length_m)
        heading = math.atan2(front[1] - rear[1], front[0] - rear[0])
        speed = self.speed_mps if self._moving(time_s) else 0.0
        return MovingObstacle(
            self.obstacle_id,
            (front[0] + rear[0]) / 2,
            (front[1] + rear[1]) / 2,
            speed * math.cos(heading),
            speed * math.sin(heading),
            heading_rad=heading,
            length_m=self.length_m,
            width_m=self.width_m,
        )

    def route(self, time_s: float, horizon_s: float) -> VehicleRoute:
        """The rest of its path, at its speed (it neither speeds up nor brakes)."""
        front_s = self._front_s(time_s)
        ahead = self._s > front_s
        path = np.vstack([self._point(front_s), self._path[ahead]])
        speed = self.speed_mps if self._moving(time_s) else 0.0
        return VehicleRoute(
            self.obstacle_id,
            path,
            speed,
            self.speed_mps,
            0.0 if self._moving(time_s) else self.max_accel_mps2,
            self.length_m,
            self.width_m,
        )


@dataclass(frozen=True)
class ScriptedSignal:
    """A pedestrian light over the box [x0, x1] x [y0, y1] [m] with a fixed cycle.

    The light is green for ``green_s``, then red for ``red_s``, and so on; ``offset_s``
    shifts the cycle (the light is ``offset_s`` into its cycle at time 0). The agent sees it
    while inside the box (distance 0) or while its heading ray meets the box within
    ``lookahead_m``, as the SUMO bridge reports a crossing's light.
    """

    crossing_id: str
    x0_m: float
    x1_m: float
    y0_m: float
    y1_m: float
    green_s: float
    red_s: float
    offset_s: float = 0.0
    lookahead_m: float = 5.0

    def __post_init__(self) -> None:
        if not (self.x0_m < self.x1_m and self.y0_m < self.y1_m):
            raise SimulationError(f"signal {self.crossing_id!r} needs x0 < x1 and y0 < y1")
        if not (self.green_s >= 0 and self.red_s >= 0 and self.green_s + self.red_s > 0):
            raise SimulationError(f"signal {self.crossing_id!r} needs a positive cycle")
        if not self.lookahead_m >= 0:
            raise SimulationError(f"signal {self.crossing_id!r} needs lookahead_m >= 0")

    def state_at(self, time_s: float) -> tuple[bool, float]:
        """(green, seconds to the next switch) at ``time_s``."""
        into = (time_s + self.offset_s) % (self.green_s + self.red_s)
        if into < self.green_s:
            return True, self.green_s - into
        return False, self.green_s + self.red_s - into

    def distance_ahead_m(self, pose: Pose) -> float | None:
        """0 inside the box; else where the heading ray enters it, if within the look-ahead."""
        x, y = pose.x_m, pose.y_m
        if self.x0_m <= x <= self.x1_m and self.y0_m <= y <= self.y1_m:
            return 0.0
        # slab intersection of the ray (x, y) + t (cos, sin), t in [0, lookahead]
        t_in, t_out = 0.0, self.lookahead_m
        for origin, direction, lo, hi in (
            (x, math.cos(pose.yaw_rad), self.x0_m, self.x1_m),
            (y, math.sin(pose.yaw_rad), self.y0_m, self.y1_m),
        ):
            if abs(direction) < 1e-12:
                if not lo <= origin <= hi:
                    return None
                continue
            t0, t1 = sorted(((lo - origin) / direction, (hi - origin) / direction))
            t_in, t_out = max(t_in, t0), min(t_out, t1)
        return t_in if t_in <= t_out else None


@dataclass
class KinematicWorld(UnicycleAgent):
    """A unicycle agent on a semantic map among scripted movers (implements ``World``)."""

    ground_map: SemanticMap
    start: Pose
    movers: list[ScriptedMover | PathMover] = field(default_factory=list)
    config: KinematicConfig = KinematicConfig()
    signals: list[ScriptedSignal] = field(default_factory=list)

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

    def step(self) -> None:
        """Euler step of the unicycle, same discretisation as the DWA's rollouts."""
        self._moved_to(self._commanded_pose(self.config.dt_s))
        self._time_s += self.config.dt_s
        self.visited_labels.append(self._label_under_agent())
        self.trace.append(self._pose)
        self._record_collisions()

    def nearby_obstacles(self, range_m: float) -> list[MovingObstacle]:
        here = self._pose
        seen = (mover.at(self._time_s) for mover in self.movers)
        return [o for o in seen if math.hypot(o.x_m - here.x_m, o.y_m - here.y_m) <= range_m]

    def vehicle_routes(self, vehicle_ids, horizon_s: float) -> dict[str, VehicleRoute]:
        """The movers' routes as the SUMO bridge tells them (movers that are vehicles)."""
        wanted = set(vehicle_ids)
        routes = {}
        for mover in self.movers:
            if mover.obstacle_id in wanted:
                route = mover.route(self._time_s, horizon_s)
                if route is not None:
                    routes[mover.obstacle_id] = route
        return routes

    def pedestrian_signal_ahead(self) -> PedestrianSignal | None:
        """The nearest scripted light the agent is in or heads into, or None."""
        best: PedestrianSignal | None = None
        for signal in self.signals:
            distance = signal.distance_ahead_m(self._pose)
            if distance is None or (best is not None and distance >= best.distance_m):
                continue
            green, to_switch = signal.state_at(self._time_s)
            state = "green" if green else "red"
            best = PedestrianSignal(signal.crossing_id, green, distance, to_switch, state)
        return best

    def pedestrian_signal_at(self, x_m: float, y_m: float) -> PedestrianSignal | None:
        """The scripted light whose box holds the point, or None."""
        for signal in self.signals:
            if signal.x0_m <= x_m <= signal.x1_m and signal.y0_m <= y_m <= signal.y1_m:
                green, to_switch = signal.state_at(self._time_s)
                distance_m = math.hypot(x_m - self._pose.x_m, y_m - self._pose.y_m)
                state = "green" if green else "red"
                return PedestrianSignal(signal.crossing_id, green, distance_m, to_switch, state)
        return None

    def signal_state(self, crossing_id: str) -> tuple[bool, float] | None:
        """(green, seconds to switch) of a scripted light now, wherever the agent is."""
        for signal in self.signals:
            if signal.crossing_id == crossing_id:
                return signal.state_at(self._time_s)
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
