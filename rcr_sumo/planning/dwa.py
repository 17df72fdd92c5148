"""The local planner: Dynamic Window Approach (Fox, Burgard, Thrun 1997).

Each control step samples (v, omega) pairs from the dynamic window (the velocities reachable
within one step under the acceleration limits, clipped to the speed limits) and rolls each
out for ``predict_time_s`` at constant (v, omega), all samples at once with numpy.

A sample is *admissible* if its rollout keeps ``safety_margin_m`` from every moving
obstacle (predicted at constant velocity) and if, after this one step, braking as hard as
the limits allow keeps the robot inside the corridor (Fox et al.'s admissible velocities,
with the braking profile the fallback uses, so the robot never has to leave the corridor
to stop). Admissible rollouts that stay inside the corridor for the whole horizon are
preferred. The best one minimises a weighted sum of: distance of the rollout's end to a
look-ahead point on the global path, heading away from it, distance to the path, lack of
speed, corridor inflation (and points outside the corridor), and closeness to moving
obstacles.

No admissible sample: the robot brakes (:func:`brake_command`). Stopped with no way
forward (a corner of the corridor): it turns on the spot towards the free direction
closest to the path ahead.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from rcr_sumo.errors import require, require_integer, require_non_negative, require_positive
from rcr_sumo.planning.dwa_rollouts import (
    braking_moves,
    braking_speeds,
    braking_yaw_rates,
    evenly_spaced,
    positions,
    rollout_moves,
)
from rcr_sumo.planning.global_path import Corridor


@dataclass(frozen=True)
class DwaConfig:
    """Robot limits and the DWA's sampling and weights."""

    max_speed_mps: float = 1.4  # the robot's limits: speed ...
    min_speed_mps: float = 0.0  # no reversing on a sidewalk
    max_accel_mps2: float = 1.0  # ... acceleration ...
    max_yaw_rate_radps: float = 1.5  # ... turn rate ...
    max_yaw_accel_radps2: float = 3.0  # ... and its change
    dt_s: float = 0.1
    predict_time_s: float = 2.0  # each sampled command is rolled out this long
    robot_radius_m: float = 0.3  # the robot is a disc (its footprint everywhere)
    speed_samples: int = 9  # commands sampled across the dynamic window: speeds ...
    yaw_rate_samples: int = 21  # ... times turn rates
    lookahead_m: float = 3.0  # the target: this far along the path ahead
    safety_margin_m: float = 0.1  # rollouts passing a moving obstacle closer are inadmissible
    obstacle_influence_m: float = 1.5  # clearance below which closeness starts to cost
    obstacle_range_m: float = 15.0  # moving obstacles farther away are ignored
    weight_target: float = 1.0  # the score's weights: distance to the target ...
    weight_heading: float = 0.05  # per pi rad of final heading away from the target
    weight_path: float = 0.2  # ... the rollout's end off the path
    weight_speed: float = 0.6  # ... slowness (less near the path's end)
    weight_inflation: float = 0.3  # ... the cost map near the corridor's edges
    weight_obstacle: float = 1.5  # ... and closeness to moving obstacles

    def __post_init__(self) -> None:
        require_positive(
            self,
            "max_speed_mps",
            "max_accel_mps2",
            "max_yaw_rate_radps",
            "max_yaw_accel_radps2",
            "dt_s",
            "predict_time_s",
            "robot_radius_m",
            "lookahead_m",
            "obstacle_range_m",
            "obstacle_influence_m",
        )
        require_non_negative(
            self,
            "safety_margin_m",
            "weight_target",
            "weight_heading",
            "weight_path",
            "weight_speed",
            "weight_inflation",
            "weight_obstacle",
        )
        within = f"within 0 and max_speed_mps ({self.max_speed_mps})"
        require(self, "min_speed_mps", 0 <= self.min_speed_mps <= self.max_speed_mps, within)
        at_least = f"at least dt_s ({self.dt_s}, the step length)"
        require(self, "predict_time_s", self.predict_time_s >= self.dt_s, at_least)
        require_integer(self, "speed_samples", "yaw_rate_samples", minimum=2)

    @property
    def steps(self) -> int:
        return int(round(self.predict_time_s / self.dt_s))


@dataclass(frozen=True)
class RobotState:
    """Pose [m, m, rad] and current velocities [m/s, rad/s]."""

    x_m: float
    y_m: float
    yaw_rad: float
    speed_mps: float
    yaw_rate_radps: float


@dataclass(frozen=True)
class Circle:
    """A moving obstacle as a circle with constant velocity (vehicles: several circles).

    ``future_xy_m``: where it will be at the rollouts' times (``DwaConfig.steps`` rows, one
    every ``dt_s`` from ``dt_s`` on), where that is known better than its velocity says (a
    vehicle driving its route through a turn); None: along its velocity.
    """

    x_m: float
    y_m: float
    vx_mps: float
    vy_mps: float
    radius_m: float
    future_xy_m: np.ndarray | None = field(default=None, compare=False)


@dataclass(frozen=True)
class DwaCommand:
    speed_mps: float
    yaw_rate_radps: float
    admissible_samples: int  # 0: no safe motion found, the robot brakes
    trajectory_xy_m: np.ndarray  # the chosen rollout, (steps, 2)


_OUTSIDE_COST = 5.0  # per-point cost of a rollout point outside the corridor
_RECOVERY_LOOKAHEAD_M = 1.0  # where a stopped robot turns to
_RECOVERY_PROBE_M = 0.6  # a free direction lets the robot move this far straight


def dynamic_window(state: RobotState, config: DwaConfig) -> tuple[float, float, float, float]:
    """(v_min, v_max, omega_min, omega_max) reachable within one dt_s."""
    dv = config.max_accel_mps2 * config.dt_s
    dw = config.max_yaw_accel_radps2 * config.dt_s
    v = min(max(state.speed_mps, config.min_speed_mps), config.max_speed_mps)
    w = min(max(state.yaw_rate_radps, -config.max_yaw_rate_radps), config.max_yaw_rate_radps)
    return (
        max(config.min_speed_mps, v - dv),
        min(config.max_speed_mps, v + dv),
        max(-config.max_yaw_rate_radps, w - dw),
        min(config.max_yaw_rate_radps, w + dw),
    )


def sample_window(state: RobotState, config: DwaConfig) -> tuple[np.ndarray, np.ndarray]:
    """Flat arrays of sampled (v, omega); always includes the current yaw rate clipped and 0."""
    speeds, yaw_rates = window_axes(state, config)
    v, w = np.meshgrid(speeds, yaw_rates, indexing="ij")
    return v.ravel(), w.ravel()


def window_axes(state: RobotState, config: DwaConfig) -> tuple[np.ndarray, np.ndarray]:
    """The sampled speeds and yaw rates: the samples are every pair of them, speed major."""
    v_lo, v_hi, w_lo, w_hi = dynamic_window(state, config)
    speeds = evenly_spaced(v_lo, v_hi, config.speed_samples)
    straight = w_lo < 0 < w_hi  # driving straight must be a candidate
    yaw_rates = evenly_spaced(w_lo, w_hi, config.yaw_rate_samples, extra_zeros=int(straight))
    return speeds, yaw_rates


def predict_trajectories(
    state: RobotState, speeds: np.ndarray, yaw_rates: np.ndarray, config: DwaConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rollouts (x, y, yaw), each (samples, steps), at constant (v, omega), Euler steps."""
    t = np.arange(1, config.steps + 1) * config.dt_s
    yaw = state.yaw_rad + yaw_rates[:, None] * t[None, :]
    # The heading used on step k is the one at its start (yaw at t - dt).
    yaw_start = yaw - yaw_rates[:, None] * config.dt_s
    x = state.x_m + np.cumsum(speeds[:, None] * np.cos(yaw_start) * config.dt_s, axis=1)
    y = state.y_m + np.cumsum(speeds[:, None] * np.sin(yaw_start) * config.dt_s, axis=1)
    return x, y, yaw


def braking_profile(
    speed_mps: np.ndarray, yaw_rate_radps: np.ndarray, config: DwaConfig
) -> tuple[np.ndarray, np.ndarray]:
    """(v, omega) per step, (samples, steps), of braking as hard as the limits allow.

    Speed falls by ``max_accel * dt`` and the yaw rate by ``max_yaw_accel * dt`` towards 0
    per step; the first column is the first braking step. The fallback brake of
    :func:`dwa_control` (and the navigator's stop) follow exactly this profile.
    """
    return braking_speeds(speed_mps, config), braking_yaw_rates(yaw_rate_radps, config)


def predict_braking(
    state: RobotState, speeds: np.ndarray, yaw_rates: np.ndarray, config: DwaConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Positions (x, y), (samples, steps), of one step at (v, omega) and then braking."""
    v_brake, w_brake = braking_profile(speeds, yaw_rates, config)
    v = np.concatenate([speeds[:, None], v_brake], axis=1)
    w = np.concatenate([yaw_rates[:, None], w_brake], axis=1)
    dt = config.dt_s
    yaw_start = state.yaw_rad + np.concatenate(
        [np.zeros((len(speeds), 1)), np.cumsum(w[:, :-1] * dt, axis=1)], axis=1
    )
    x = state.x_m + np.cumsum(v * np.cos(yaw_start) * dt, axis=1)
    y = state.y_m + np.cumsum(v * np.sin(yaw_start) * dt, axis=1)
    return x, y


def moving_obstacle_clearance(
    x: np.ndarray, y: np.ndarray, obstacles: Sequence[Circle], config: DwaConfig
) -> np.ndarray:
    """Per rollout (x, y: samples, steps), the smallest gap [m] between the robot's and any
    obstacle's circle."""
    if not obstacles:
        return np.full(x.shape[0], np.inf)
    return _clearance(x.T, y.T, *_obstacle_futures(obstacles, config), config)


def _obstacle_futures(obstacles: Sequence[Circle], config: DwaConfig):
    """Where each obstacle is at the rollouts' times, x and y (steps, obstacles), and radii."""
    ox = np.array([o.x_m for o in obstacles])
    oy = np.array([o.y_m for o in obstacles])
    ovx = np.array([o.vx_mps for o in obstacles])
    ovy = np.array([o.vy_mps for o in obstacles])
    radius = np.array([o.radius_m for o in obstacles])
    t = np.arange(1, config.steps + 1) * config.dt_s
    future_x = ox[None, :] + ovx[None, :] * t[:, None]  # (steps, obstacles)
    future_y = oy[None, :] + ovy[None, :] * t[:, None]
    for i, o in enumerate(obstacles):
        if o.future_xy_m is not None:
            future_x[:, i], future_y[:, i] = o.future_xy_m[:, 0], o.future_xy_m[:, 1]
    return future_x, future_y, radius


def _clearance(x, y, future_x, future_y, radius, config: DwaConfig) -> np.ndarray:
    """Per rollout (x, y: steps, samples), the smallest gap [m] to any obstacle. The
    nearest approach of each obstacle is taken before its radii are subtracted: rounding
    keeps the order of numbers, so this is the same minimum as subtracting first."""
    if future_x.shape[1] == 0:
        return np.full(x.shape[1], np.inf)
    centres = np.hypot(x[:, :, None] - future_x[:, None, :], y[:, :, None] - future_y[:, None, :])
    return (centres.min(axis=0) - (radius[None, :] + config.robot_radius_m)).min(axis=1)


def _may_matter(state: RobotState, top_speed_mps: float, futures, config: DwaConfig):
    """Per obstacle, False where no rollout can come within what the DWA looks at (the
    safety margin, the obstacle influence) at any step: the robot is then at most
    ``top_speed * t`` from where it stands. Such an obstacle changes no clearance that
    counts (the clearance only enters through ``> safety_margin`` and through closeness,
    which is 0 beyond the influence), so it is left out; 1 mm spare covers rounding. An
    obstacle whose future is not a number is kept (its gaps make every sample inadmissible,
    as before)."""
    future_x, future_y, radius = futures
    reach_m = np.arange(1, config.steps + 1) * config.dt_s * top_speed_mps
    apart_m = np.hypot(future_x - state.x_m, future_y - state.y_m) - reach_m[:, None]
    lowest_gap_m = apart_m.min(axis=0) - radius - config.robot_radius_m
    return ~(lowest_gap_m > max(config.safety_margin_m, config.obstacle_influence_m) + 1e-3)


@dataclass(frozen=True)
class ScoredSamples:
    """One DWA step's sampled commands, every pair of ``speed_axis`` x ``yaw_rate_axis``
    (speed major, as :func:`sample_window` orders them), and what the step made of them."""

    speed_axis: np.ndarray
    yaw_rate_axis: np.ndarray
    x_m: np.ndarray  # the rollouts, (steps, samples)
    y_m: np.ndarray
    admissible: np.ndarray  # (samples,) bool
    score: np.ndarray | None  # (samples,), inf where not admissible; None: none is

    @property
    def speeds(self) -> np.ndarray:
        return np.repeat(self.speed_axis, len(self.yaw_rate_axis))

    @property
    def yaw_rates(self) -> np.ndarray:
        return np.tile(self.yaw_rate_axis, len(self.speed_axis))


def dwa_control(
    state: RobotState,
    path_xy_m: np.ndarray,
    corridor: Corridor | None,
    obstacles: Sequence[Circle],
    config: DwaConfig,
) -> DwaCommand:
    """One DWA step: the (v, omega) to apply now, following ``path_xy_m`` (N x 2, N >= 1)."""
    scored = score_samples(state, path_xy_m, corridor, obstacles, config)
    if scored.score is None:
        return brake_command(state, config)
    best = int(np.argmin(scored.score))
    speeds = scored.speeds
    if speeds[best] <= 1e-9 and state.speed_mps <= config.max_accel_mps2 * config.dt_s:
        # Stopped (e.g. facing the corridor's edge in a corner, where every rollout towards
        # the look-ahead point leaves it): turn towards the free direction closest to the
        # path ahead, so that moving forward becomes admissible again, instead of waiting
        # (or spinning) forever.
        near = lookahead_point(path_xy_m, (state.x_m, state.y_m), _RECOVERY_LOOKAHEAD_M)
        heading = math.atan2(near[1] - state.y_m, near[0] - state.x_m)
        if corridor is not None:
            heading = _free_heading(corridor, state, heading)
        # Turn as fast as the window allows (the rollouts' 2 s end headings would make a
        # small turn look like none at all), then drive once a forward sample is admissible.
        wanted_rate = float(np.angle(np.exp(1j * (heading - state.yaw_rad)))) / config.dt_s
        turn = np.abs(scored.yaw_rates - wanted_rate)
        slowness = (config.max_speed_mps - speeds) / config.max_speed_mps
        best = int(np.argmin(np.where(scored.admissible, turn + slowness, np.inf)))
    return DwaCommand(
        float(speeds[best]),
        float(scored.yaw_rate_axis[best % len(scored.yaw_rate_axis)]),
        int(scored.admissible.sum()),
        np.stack([scored.x_m[:, best], scored.y_m[:, best]], axis=1),
    )


def score_samples(
    state: RobotState,
    path_xy_m: np.ndarray,
    corridor: Corridor | None,
    obstacles: Sequence[Circle],
    config: DwaConfig,
) -> ScoredSamples:
    """The dynamic window's samples, their rollouts, which are admissible, their scores."""
    speed_axis, yaw_rate_axis = window_axes(state, config)
    speeds = np.repeat(speed_axis, len(yaw_rate_axis))  # the samples, as sample_window's
    moves, end_yaw = rollout_moves(state, speed_axis, yaw_rate_axis, config)
    if corridor is not None:  # and the braking runs, for the corridor's check
        braking = braking_moves(state, speed_axis, yaw_rate_axis, config)
        all_x, all_y = positions(state, moves, braking)
    else:
        all_x, all_y = positions(state, moves)
    x, y = all_x[: config.steps], all_y[: config.steps]
    nearby = _nearby(state, obstacles, config.obstacle_range_m)
    if nearby:
        futures = _obstacle_futures(nearby, config)
        keep = _may_matter(state, float(speed_axis[-1]), futures, config)
        clearance = _clearance(x, y, *(f[..., keep] for f in futures), config)
    else:
        clearance = np.full(len(speeds), np.inf)
    admissible = clearance > config.safety_margin_m
    if corridor is not None:
        # A robot standing outside its corridor (the plan changed under it and snapped its
        # start to the nearest free cell) cannot brake to a stop inside it whatever it
        # does: then every sample may be used, and the cost of each point outside steers it
        # back in. Otherwise it stood there for the rest of the episode (town10hd reactive
        # 79 at 04c1889: 0.95 m from its path's start, 290 s).
        inside_now = not bool(corridor.blocked_at(state.x_m, state.y_m))
        admissible, inflation = _corridor_terms(
            all_x, all_y, config.steps, corridor, admissible, inside_now
        )
    else:
        inflation = np.zeros(len(speeds))
    if not admissible.any():
        return ScoredSamples(speed_axis, yaw_rate_axis, x, y, admissible, None)

    target = lookahead_point(path_xy_m, (state.x_m, state.y_m), config.lookahead_m)
    to_target = np.hypot(x[-1] - target[0], y[-1] - target[1])
    # The heading term breaks the tie between rollouts that barely move (turning on the
    # spot): without it a stopped robot can spin in place forever.
    bearing = np.arctan2(target[1] - y[-1], target[0] - x[-1])
    heading_error = (bearing.reshape(len(speed_axis), -1) - end_yaw[None, :]).ravel()
    off_heading = np.abs(np.angle(np.exp(1j * heading_error))) / np.pi
    to_path = distance_to_polyline(np.stack([x[-1], y[-1]], axis=1), path_xy_m)
    slowness = (config.max_speed_mps - speeds) / config.max_speed_mps
    closeness = np.clip(1.0 - clearance / config.obstacle_influence_m, 0.0, None)
    # Near the end of the path, speed is not a virtue: the robot should stop on its goal.
    remaining_m = math.hypot(path_xy_m[-1][0] - state.x_m, path_xy_m[-1][1] - state.y_m)
    speed_weight = config.weight_speed * min(1.0, remaining_m / config.lookahead_m)
    score = (
        config.weight_target * to_target
        + config.weight_heading * off_heading
        + config.weight_path * to_path
        + speed_weight * slowness
        + config.weight_inflation * inflation
        + config.weight_obstacle * closeness
    )
    score = np.where(admissible, score, np.inf)
    return ScoredSamples(speed_axis, yaw_rate_axis, x, y, admissible, score)


def _corridor_terms(
    all_x, all_y, steps: int, corridor: Corridor, admissible: np.ndarray, inside_now: bool
):
    """The corridor's say: the admissible samples (after this step the robot can still brake
    to a stop inside the corridor, Fox et al., along exactly the profile the fallback brake
    uses; those whose rollout stays inside preferred; with the robot outside it now
    (``inside_now`` false), every sample) and each rollout's inflation cost.
    ``all_x``, ``all_y``: (steps, samples), the rollouts' ``steps`` first, then the braking
    runs', looked up in the corridor in one go."""
    row, col, on_window = corridor.window_cells(all_x, all_y)
    # Corridor.blocked_at and cost_at, read through flat indices: numpy gathers with one
    # index array six times faster than with two (the window is clipped into range)
    cell = row * corridor.allowed.shape[1] + col
    allowed = on_window & _flat(corridor.allowed).take(cell)
    if inside_now:
        admissible = admissible & allowed[steps:].all(axis=0)
    outside = ~allowed[:steps]
    # Rollouts that stay inside the corridor are preferred; the others are only used when
    # there is no such rollout (a tight corner), and cost for every point outside.
    inside = admissible & ~outside.any(axis=0)
    if inside.any():
        admissible = inside
    point_cost = np.where(outside, _OUTSIDE_COST, _flat(corridor.cost).take(cell[:steps]) - 1.0)
    # the mean over the steps of the rows of the (samples, steps) layout, which numpy sums
    # pairwise, as it did before (the same bits)
    return admissible, np.ascontiguousarray(point_cost.T).mean(axis=1)


def _flat(grid: np.ndarray) -> np.ndarray:
    """A 2-D array as 1-D, a view when it is C-ordered (a corridor's always is)."""
    return grid.reshape(-1)


def _nearby(state: RobotState, obstacles: Sequence[Circle], range_m: float) -> list[Circle]:
    return [
        o
        for o in obstacles
        if math.hypot(o.x_m - state.x_m, o.y_m - state.y_m) - o.radius_m < range_m
    ]


def brake_command(state: RobotState, config: DwaConfig) -> DwaCommand:
    """The first step of :func:`braking_profile`: what every admissible command relied on."""
    speed = min(max(state.speed_mps, config.min_speed_mps), config.max_speed_mps)
    yaw_rate = min(max(state.yaw_rate_radps, -config.max_yaw_rate_radps), config.max_yaw_rate_radps)
    v, w = braking_profile(np.array([speed]), np.array([yaw_rate]), config)
    return DwaCommand(float(v[0, 0]), float(w[0, 0]), 0, np.array([[state.x_m, state.y_m]]))


def _free_heading(corridor: Corridor, state: RobotState, wanted_rad: float) -> float:
    """The heading closest to ``wanted_rad`` along which a short straight move stays inside."""
    headings = wanted_rad + np.linspace(-np.pi, np.pi, 72, endpoint=False)
    # Probe from a millimetre on: a stopped robot's first step is tiny.
    reach = np.concatenate([[0.001, 0.005], np.linspace(0.02, _RECOVERY_PROBE_M, 12)])
    x = state.x_m + np.cos(headings)[:, None] * reach[None, :]
    y = state.y_m + np.sin(headings)[:, None] * reach[None, :]
    free = ~corridor.blocked_at(x, y).any(axis=1)
    if not free.any():
        return wanted_rad
    off = np.abs(np.angle(np.exp(1j * (headings - wanted_rad))))
    return float(headings[np.argmin(np.where(free, off, np.inf))])


def lookahead_point(
    path_xy_m: np.ndarray,
    xy_m,
    lookahead_m: float,
    sharp_turn_rad: float = math.radians(60.0),
    corner_reach_m: float = 0.75,
) -> np.ndarray:
    """The point ``lookahead_m`` along the path beyond the path point closest to ``xy_m``.

    The look-ahead stops at a sharp corner of the path (turning more than
    ``sharp_turn_rad``) until the robot is within ``corner_reach_m`` of it: aiming past a
    corner makes the robot cut it, and where the corridor forbids that, circle in front of it.
    """
    path = np.asarray(path_xy_m, float)
    if len(path) == 1:
        return path[0]
    point = np.asarray(xy_m, float)
    start, along = closest_on_polyline(path, point)
    seg = np.diff(path, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    heading = np.arctan2(seg[:, 1], seg[:, 0])
    remaining = lookahead_m + along * seg_len[start]
    for i in range(start, len(seg)):
        if remaining <= seg_len[i] or i == len(seg) - 1:
            fraction = min(1.0, remaining / seg_len[i]) if seg_len[i] > 0 else 1.0
            return path[i] + fraction * seg[i]
        turn = abs(math.remainder(heading[i + 1] - heading[i], math.tau))
        corner = path[i + 1]
        if turn > sharp_turn_rad and math.dist(corner, point) > corner_reach_m:
            return corner
        remaining -= seg_len[i]
    return path[-1]


def closest_on_polyline(path: np.ndarray, point: np.ndarray) -> tuple[int, float]:
    """Segment index and fraction along it of the polyline point closest to ``point``."""
    # In x and y components, the operations in the order of the vector form (see
    # _segment_distances): every step of the navigator calls this two or three times.
    ax, ay = path[:-1, 0], path[:-1, 1]
    abx, aby = path[1:, 0] - ax, path[1:, 1] - ay
    px, py = float(point[0]), float(point[1])
    length_sq = np.maximum(abx**2 + aby**2, 1e-12)
    fraction = np.clip(((px - ax) * abx + (py - ay) * aby) / length_sq, 0.0, 1.0)
    i = int(np.argmin((ax + fraction * abx - px) ** 2 + (ay + fraction * aby - py) ** 2))
    return i, float(fraction[i])


def distance_to_polyline(points: np.ndarray, path: np.ndarray) -> np.ndarray:
    """Distance of each point (M x 2) to the polyline (N x 2)."""
    if len(path) == 1:
        return np.hypot(points[:, 0] - path[0, 0], points[:, 1] - path[0, 1])
    a, b = path[:-1], path[1:]
    if len(points) > 1 and len(a) > _PRUNE_FROM_SEGMENTS:
        a, b = _segments_that_can_be_closest(points, a, b)
    return _segment_distances(points, a, b).min(axis=0)


# Point sets (DWA rollouts' ends: a couple of metres across) against a path of many
# segments: only the segments near the points are measured. Exact: a segment farther from
# the points' centre than the nearest segment plus twice their spread is never the nearest.
_PRUNE_FROM_SEGMENTS = 8


def _segments_that_can_be_closest(points: np.ndarray, a: np.ndarray, b: np.ndarray):
    centre = points.mean(axis=0)
    spread_m = float(np.sqrt(((points - centre) ** 2).sum(axis=1)).max())
    from_centre = _segment_distances(centre[None], a, b)[:, 0]
    keep = from_centre <= from_centre.min() + 2 * spread_m + 1e-6
    return a[keep], b[keep]


def _segment_distances(points: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(K, M) distances of M points to K segments from a[k] to b[k].

    In x and y components (numpy's sums over an axis of two cost more than the arithmetic),
    with the operations in the order of the vector form, so the results are the same bits.
    Segments along the first axis: the nearest over them is then a minimum of whole rows
    (over the last axis, numpy loops over the M short rows: three times slower at 8).
    """
    ax, ay = a[:, 0][:, None], a[:, 1][:, None]
    abx, aby = (b[:, 0] - a[:, 0])[:, None], (b[:, 1] - a[:, 1])[:, None]
    px, py = points[:, 0][None], points[:, 1][None]
    length_sq = np.maximum(abx * abx + aby * aby, 1e-12)
    fraction = np.clip(((px - ax) * abx + (py - ay) * aby) / length_sq, 0, 1)
    ex = ax + fraction * abx - px
    ey = ay + fraction * aby - py
    return np.sqrt(ex * ex + ey * ey)


def remaining_path(path_xy_m: np.ndarray, xy_m) -> np.ndarray:
    """The polyline from its point closest to ``xy_m`` on (that point first)."""
    path = np.asarray(path_xy_m, float)
    if len(path) < 2:
        return path
    i, fraction = closest_on_polyline(path, np.asarray(xy_m, float))
    start = path[i] + fraction * (path[i + 1] - path[i])
    return np.vstack([start[None], path[i + 1 :]])


def turn_on_the_spot(state: RobotState, heading_rad: float, config: DwaConfig) -> DwaCommand:
    """Brake and turn towards ``heading_rad`` as fast as the dynamic window allows: a
    unicycle turning while it walks sweeps an arc forward, which on a road may be into the
    lane it is turning away from."""
    v_lo, _, w_lo, w_hi = dynamic_window(state, config)
    left_rad = math.remainder(heading_rad - state.yaw_rad, math.tau)
    # no faster than it can still stop turning at the heading (else it spins past it)
    rate = min(
        config.max_yaw_rate_radps, math.sqrt(2 * config.max_yaw_accel_radps2 * abs(left_rad))
    )
    wanted_radps = math.copysign(min(rate, abs(left_rad) / config.dt_s), left_rad)
    yaw_rate = min(max(wanted_radps, w_lo), w_hi)
    return DwaCommand(v_lo, yaw_rate, 0, np.array([[state.x_m, state.y_m]]))
