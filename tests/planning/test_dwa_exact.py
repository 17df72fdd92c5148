"""The DWA's fast step (rollouts on the sample grid, step major, obstacles that cannot come
near left out) chooses exactly what the plain per-sample form below chooses: the same
floating-point numbers, so the same walks. The reference is the DWA as it was at dc4c939."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rcr_sumo.maps.semantic_map import Label, SemanticMap
from rcr_sumo.planning.dwa import (
    Circle,
    DwaConfig,
    RobotState,
    closest_on_polyline,
    distance_to_polyline,
    lookahead_point,
    predict_braking,
    predict_trajectories,
    score_samples,
)
from rcr_sumo.planning.dwa_rollouts import braking_moves, evenly_spaced, positions, rollout_moves
from rcr_sumo.planning.global_path import CostMapConfig, build_corridor
from rcr_sumo.regions.growing import grow_regions


def _reference_scores(state, path_xy_m, corridor, obstacles, config):
    """dwa_control at dc4c939, one row per sample, up to its scores."""
    v_lo, v_hi, w_lo, w_hi = _window(state, config)
    speeds = np.linspace(v_lo, v_hi, config.speed_samples)
    yaw_rates = np.linspace(w_lo, w_hi, config.yaw_rate_samples)
    if w_lo < 0 < w_hi:
        yaw_rates = np.append(yaw_rates, 0.0)
    v, w = np.meshgrid(speeds, yaw_rates, indexing="ij")
    speeds, yaw_rates = v.ravel(), w.ravel()
    x, y, yaw = predict_trajectories(state, speeds, yaw_rates, config)
    nearby = [
        o
        for o in obstacles
        if math.hypot(o.x_m - state.x_m, o.y_m - state.y_m) - o.radius_m < config.obstacle_range_m
    ]
    clearance = _reference_clearance(x, y, nearby, config)
    admissible = clearance > config.safety_margin_m
    if corridor is not None:
        bx, by = predict_braking(state, speeds, yaw_rates, config)
        if not corridor.blocked_at(state.x_m, state.y_m):  # standing outside: all may
            admissible &= ~corridor.blocked_at(bx, by).any(axis=1)
        outside = corridor.blocked_at(x, y)
        inside = admissible & ~outside.any(axis=1)
        if inside.any():
            admissible = inside
        point_cost = np.where(outside, 5.0, corridor.cost_at(x, y) - 1.0)
        inflation = point_cost.mean(axis=1)
    else:
        inflation = np.zeros(x.shape[0])
    if not admissible.any():
        return x, y, admissible, None
    target = lookahead_point(path_xy_m, (state.x_m, state.y_m), config.lookahead_m)
    to_target = np.hypot(x[:, -1] - target[0], y[:, -1] - target[1])
    bearing = np.arctan2(target[1] - y[:, -1], target[0] - x[:, -1])
    off_heading = np.abs(np.angle(np.exp(1j * (bearing - yaw[:, -1])))) / np.pi
    to_path = distance_to_polyline(np.stack([x[:, -1], y[:, -1]], axis=1), path_xy_m)
    slowness = (config.max_speed_mps - speeds) / config.max_speed_mps
    closeness = np.clip(1.0 - clearance / config.obstacle_influence_m, 0.0, None)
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
    return x, y, admissible, np.where(admissible, score, np.inf)


def _window(state, config):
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


def _reference_clearance(x, y, obstacles, config):
    if not obstacles:
        return np.full(x.shape[0], np.inf)
    t = np.arange(1, config.steps + 1) * config.dt_s
    future_x = (
        np.array([o.x_m for o in obstacles])[None, :]
        + np.array([o.vx_mps for o in obstacles])[None, :] * t[:, None]
    )
    future_y = (
        np.array([o.y_m for o in obstacles])[None, :]
        + np.array([o.vy_mps for o in obstacles])[None, :] * t[:, None]
    )
    for i, o in enumerate(obstacles):
        if o.future_xy_m is not None:
            future_x[:, i], future_y[:, i] = o.future_xy_m[:, 0], o.future_xy_m[:, 1]
    gap = np.hypot(x[:, :, None] - future_x[None], y[:, :, None] - future_y[None])
    gap -= np.array([o.radius_m for o in obstacles])[None, None, :] + config.robot_radius_m
    return gap.min(axis=(1, 2))


def _yard() -> SemanticMap:
    """A 30 m square of sidewalk walled by buildings, with a block, a lawn and a grid of
    1 m pillars inside: corridor edges, inflated costs and tight corners everywhere."""
    n = 60
    labels = np.full((n, n), Label.SIDEWALK, np.uint8)
    labels[:2, :] = labels[-2:, :] = labels[:, :2] = labels[:, -2:] = Label.BUILDING
    labels[20:30, 15:22] = Label.BUILDING
    labels[8:14, 36:46] = Label.GRASS
    for row in range(6, 56, 9):
        for col in range(6, 56, 7):
            labels[row : row + 2, col : col + 2] = Label.BUILDING
    # at 0.1 m, so that the inflated costs near the edges take many values (their sums,
    # in the inflation term, then round differently when added in another order)
    fine = np.repeat(np.repeat(labels, 5, axis=0), 5, axis=1)
    return SemanticMap(fine, 0.1, (0.0, 0.0), {"net": "yard"})


def _yard_corridor():
    region_map = grow_regions(_yard())
    walkable = [i for i, r in enumerate(region_map.regions) if r.label is Label.SIDEWALK]
    return build_corridor(region_map, walkable, CostMapConfig())


_CORRIDOR = _yard_corridor()
_point = st.tuples(st.floats(0.5, 29.5), st.floats(0.5, 29.5))
# obstacles placed around the robot: some in the way, some just beyond what matters
_obstacle = st.tuples(
    st.floats(-7, 7), st.floats(-7, 7), st.floats(-4, 4), st.floats(-4, 4), st.floats(0.2, 1.5)
)


@settings(max_examples=200, deadline=None)
@given(
    start=_point,
    yaw=st.floats(-math.pi, math.pi),
    speed=st.floats(0, 1.4),
    yaw_rate=st.floats(-1.5, 1.5),
    path=st.lists(_point, min_size=1, max_size=12),
    obstacles=st.lists(_obstacle, max_size=8),
    turning=st.booleans(),
    with_corridor=st.booleans(),
    hurry=st.booleans(),
)
def test_the_fast_step_scores_exactly_as_the_reference_scores(
    start, yaw, speed, yaw_rate, path, obstacles, turning, with_corridor, hurry
):
    config = DwaConfig(weight_speed=2.0 if hurry else 0.6)
    state = RobotState(start[0], start[1], yaw, speed, yaw_rate)
    circles = []
    for dx, dy, vx, vy, radius in obstacles:
        x, y = start[0] + dx, start[1] + dy
        future = None
        if turning:  # a vehicle along its route: a known future instead of its velocity
            t = np.arange(1, config.steps + 1)[:, None] * config.dt_s
            future = np.column_stack([x + vx * t[:, 0], y + vy * np.sin(t[:, 0])])
        circles.append(Circle(x, y, vx, vy, radius, future))
    path_xy = np.array([start, *path], float)
    corridor = _CORRIDOR if with_corridor else None
    scored = score_samples(state, path_xy, corridor, circles, config)
    x, y, admissible, score = _reference_scores(state, path_xy, corridor, circles, config)
    assert np.array_equal(scored.x_m, x.T)
    assert np.array_equal(scored.y_m, y.T)
    assert np.array_equal(scored.admissible, admissible)
    if score is None:
        assert scored.score is None
    else:
        assert np.array_equal(scored.score, score)


@settings(max_examples=200, deadline=None)
@given(
    yaw=st.floats(-4, 4),
    v=st.tuples(st.floats(0, 1.4), st.floats(0, 1.4)),
    w=st.tuples(st.floats(-1.5, 1.5), st.floats(-1.5, 1.5)),
    num=st.integers(2, 30),
)
def test_rollouts_on_the_grid_are_the_per_sample_rollouts_bit_for_bit(yaw, v, w, num):
    config = DwaConfig(speed_samples=num)
    state = RobotState(123.25, -456.5, yaw, 0.7, 0.1)
    speed_axis = np.linspace(min(v), max(v), num)
    yaw_axis = np.linspace(min(w), max(w), 7)
    speeds, yaw_rates = np.repeat(speed_axis, 7), np.tile(yaw_axis, num)
    moves, end_yaw = rollout_moves(state, speed_axis, yaw_axis, config)
    braking = braking_moves(state, speed_axis, yaw_axis, config)
    all_x, all_y = positions(state, moves, braking)
    x, y, yaw_rollouts = predict_trajectories(state, speeds, yaw_rates, config)
    bx, by = predict_braking(state, speeds, yaw_rates, config)
    assert np.array_equal(all_x, np.concatenate([x.T, bx.T]))
    assert np.array_equal(all_y, np.concatenate([y.T, by.T]))
    assert np.array_equal(np.tile(end_yaw, num), yaw_rollouts[:, -1])


@given(start=st.floats(-2, 2), width=st.floats(0, 3), num=st.integers(2, 40))
def test_evenly_spaced_is_linspace_bit_for_bit(start, width, num):
    expected = np.linspace(start, start + width, num)
    assert np.array_equal(evenly_spaced(start, start + width, num), expected)
    assert np.array_equal(evenly_spaced(start, start + width, num, 1), np.append(expected, 0.0))


@given(path=st.lists(_point, min_size=2, max_size=10), point=_point)
def test_closest_on_polyline_is_its_vector_form_bit_for_bit(path, point):
    path, point = np.array(path, float), np.array(point, float)
    a, b = path[:-1], path[1:]
    ab = b - a
    length_sq = np.maximum((ab**2).sum(axis=1), 1e-12)
    fraction = np.clip(((point - a) * ab).sum(axis=1) / length_sq, 0.0, 1.0)
    closest = a + fraction[:, None] * ab
    i = int(np.argmin(((closest - point) ** 2).sum(axis=1)))
    assert closest_on_polyline(path, point) == (i, float(fraction[i]))


def test_an_obstacle_whose_future_is_not_a_number_is_not_left_out():
    config = DwaConfig()
    state = RobotState(15.0, 15.0, 0.0, 0.5, 0.0)
    unknown = np.full((config.steps, 2), np.nan)
    far = [Circle(25.0, 15.0, 0.0, 0.0, 0.5, unknown)]  # its bound cannot rule it out
    path_xy = np.array([[15.0, 15.0], [20.0, 15.0]])
    scored = score_samples(state, path_xy, None, far, config)
    _, _, admissible, _ = _reference_scores(state, path_xy, None, far, config)
    assert np.array_equal(scored.admissible, admissible)
    assert not admissible.any()


@given(
    path=st.lists(_point, min_size=2, max_size=14),
    points=st.lists(st.tuples(st.floats(-3, 3), st.floats(-3, 3)), min_size=1, max_size=30),
    centre=_point,
)
def test_distance_to_polyline_is_its_vector_form_bit_for_bit(path, points, centre):
    path = np.array(path, float)
    points = np.array(centre, float) + np.array(points, float)  # a cluster, as rollout ends
    a, b = path[:-1], path[1:]
    ab = b - a
    length_sq = np.maximum((ab**2).sum(axis=1), 1e-12)
    fraction = np.clip(((points[:, None] - a[None]) * ab[None]).sum(axis=2) / length_sq, 0, 1)
    closest = a[None] + fraction[:, :, None] * ab[None]
    expected = np.sqrt(((closest - points[:, None]) ** 2).sum(axis=2)).min(axis=1)
    assert np.array_equal(distance_to_polyline(points, path), expected)
