"""The DWA's rollouts of a whole dynamic window at once (:mod:`rcr_sumo.planning.dwa`).

The samples are every pair of a few speeds and yaw rates. The rollouts here are computed
step major, (steps, samples), with the same terms summed in the same order as the
per-sample ``predict_trajectories`` and ``predict_braking`` of the DWA (the same bits;
tests/planning/test_dwa_exact.py checks it), and far cheaper: the headings depend on the
yaw rate alone, so their cosines and sines are taken once per yaw rate (22 columns, not
198), and the running sums over the steps add whole rows at a time (numpy's cumsum adds
one element at a time: on this machine's numpy, four times the whole DWA step's target).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from rcr_sumo.planning.dwa import DwaConfig, RobotState


def rollout_moves(
    state: RobotState, speeds: np.ndarray, yaw_rates: np.ndarray, config: DwaConfig
) -> tuple[np.ndarray, np.ndarray]:
    """Each step's move (dx, dy) of ``dwa.predict_trajectories``, (steps, 2, samples), for
    every pair of ``speeds`` x ``yaw_rates`` (speed major, as ``dwa.sample_window`` orders
    them), and the final yaw per yaw rate."""
    t = np.arange(1, config.steps + 1) * config.dt_s
    yaw = state.yaw_rad + t[:, None] * yaw_rates[None, :]
    yaw_start = yaw - yaw_rates[None, :] * config.dt_s
    return _moves(speeds[None, :], yaw_start, config.dt_s), yaw[-1]


def braking_moves(
    state: RobotState, speeds: np.ndarray, yaw_rates: np.ndarray, config: DwaConfig
) -> np.ndarray:
    """Each step's move of ``dwa.predict_braking``, (steps, 2, samples), for every pair of
    ``speeds`` x ``yaw_rates``: the speeds over the steps depend on the speed alone, the
    headings on the yaw rate."""
    v = np.concatenate([speeds[:, None], braking_speeds(speeds, config)], axis=1)
    w = np.concatenate([yaw_rates[:, None], braking_yaw_rates(yaw_rates, config)], axis=1)
    dt = config.dt_s
    yaw_start = state.yaw_rad + np.concatenate(
        [np.zeros((len(yaw_rates), 1)), np.cumsum(w[:, :-1] * dt, axis=1)], axis=1
    )
    return _moves(v.T, yaw_start.T, dt)


def _moves(speed: np.ndarray, yaw_start: np.ndarray, dt: float) -> np.ndarray:
    """speed * cos(yaw) * dt and speed * sin(yaw) * dt, (steps, 2, speeds * yaw rates), of
    every speed column (1 or steps, speeds) with every heading column (steps, yaw rates)."""
    steps = yaw_start.shape[0]
    moves = np.empty((steps, 2, speed.shape[1], yaw_start.shape[1]))
    moves[:, 0] = speed[:, :, None] * np.cos(yaw_start)[:, None, :] * dt
    moves[:, 1] = speed[:, :, None] * np.sin(yaw_start)[:, None, :] * dt
    return moves.reshape(steps, 2, -1)


def positions(state: RobotState, *moves: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x and y (steps, samples) along each run of ``moves`` (steps, 2, samples), one after
    the other along the steps: the robot's position plus the running sum of the moves, as
    ``state.x_m + np.cumsum(dx, axis=...)`` gives it, bit for bit."""
    sums = np.concatenate(moves)
    rows = list(sums)
    start = 0
    for run in moves:
        add = np.add
        for row, previous in zip(rows[start + 1 : start + len(run)], rows[start:], strict=False):
            add(row, previous, out=row)
        start += len(run)
    return state.x_m + sums[:, 0], state.y_m + sums[:, 1]


def _braking_steps(config: DwaConfig) -> np.ndarray:
    steps = int(math.ceil(config.max_speed_mps / (config.max_accel_mps2 * config.dt_s))) + 1
    return np.arange(1, steps + 1)[None, :]


def braking_speeds(speed_mps: np.ndarray, config: DwaConfig) -> np.ndarray:
    k = _braking_steps(config)
    return np.maximum(
        config.min_speed_mps, speed_mps[:, None] - config.max_accel_mps2 * config.dt_s * k
    )


def braking_yaw_rates(yaw_rate_radps: np.ndarray, config: DwaConfig) -> np.ndarray:
    dw = config.max_yaw_accel_radps2 * config.dt_s * _braking_steps(config)
    return np.sign(yaw_rate_radps)[:, None] * np.maximum(0.0, np.abs(yaw_rate_radps)[:, None] - dw)


def evenly_spaced(start: float, stop: float, num: int, extra_zeros: int = 0) -> np.ndarray:
    """``np.linspace(start, stop, num)`` (num >= 2) and ``extra_zeros`` zeros after it, by
    linspace's own arithmetic (numpy 2's), the same bits without its argument handling
    (which cost more than the rest of a DWA step's sampling; a test compares the two)."""
    div = num - 1
    delta = stop - start
    step = delta / div
    y = np.arange(num + extra_zeros, dtype=float)
    if step == 0:  # linspace's way around denormal steps
        y /= div
        y *= delta
    else:
        y *= step
    y += start
    y[div] = stop
    y[num:] = 0.0
    return y
