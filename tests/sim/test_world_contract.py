"""The World contract: what every world promises the navigator, checked on every world.

One suite, parametrised over the worlds (HighwayEnv's ``check_env`` is the model): the
kinematic stand-in and the SUMO bridge must both pass it, and so must any world added
later. The promises are those of :mod:`rcr_sumo.sim.interface`: the agent starts at rest
at its start pose on a clock at 0; each step advances the clock by the world's step and
moves the agent as :func:`~rcr_sumo.sim.interface.unicycle_step` does with the command in
force; obstacles are those whose centre is within the range asked, with a ground velocity
in m/s; a vehicle's route starts at its front bumper and goes forward; a pedestrian light
is metres away and counts down to its switch in seconds; the optional queries
(``vehicle_routes``, ``pedestrian_signal_at``) agree with the rest; the same world walks
the same way twice; a world that holds a simulator closes idempotently.

Each world walks one scripted scene (:class:`Scene`): the agent walks towards a signalled
crossing beside a road, turns on the spot, and waits while vehicles pass and queue at a
red light; every check reads the same recorded steps, and asserts that the scene showed
what it checks (a check of nothing could not fail).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass, fields, replace
from pathlib import Path

import numpy as np
import pytest

from rcr_sumo.errors import SimulationError
from rcr_sumo.maps.semantic_map import SemanticMap
from rcr_sumo.sim.interface import (
    MovingObstacle,
    PedestrianSignal,
    Pose,
    VehicleRoute,
    World,
    unicycle_step,
)
from rcr_sumo.sim.kinematic import (
    KinematicConfig,
    KinematicWorld,
    PathMover,
    ScriptedMover,
    ScriptedSignal,
)
from tests.sim.towns import street_town

NEAR_M = 15.0  # two query ranges: the nearer answer must be the farther one, filtered
FAR_M = 40.0
ROUTE_HORIZON_S = 5.0
ROUTES_EVERY = 5  # steps between two vehicle_routes queries
NO_SUCH_VEHICLE = "no-such-vehicle"
SIGNAL_STATES = ("green", "red", "yellow", "off", "")  # PedestrianSignal.state
TIME_TOL_S = 1e-9
POSE_TOL = 1e-9
# A ground velocity in m/s moves an obstacle by about v * dt per step: SUMO's speed changes
# within a step (braking at 4.5 m/s^2: 0.045 m per 0.1 s step), so allow 0.1 m per step;
# a velocity in km/h, or with x and y swapped, is off by far more.
DISPLACEMENT_TOL_M = 0.1
# A SUMO vehicle's front comes from its lane position, its centre from its trail: on a bend
# the centre sits a little behind where the straight box would put it.
FRONT_TOL_M = 0.25


@dataclass(frozen=True)
class Scene:
    """A world to open and the commands its agent gets, one per step."""

    make_world: Callable[[], World]  # a new world, not started yet
    ground_map: SemanticMap
    start: Pose
    dt_s: float
    commands: tuple[tuple[float, float], ...]
    vehicles_stop_at_red: bool  # the scene has vehicles queue at a red light


def walk_turn_wait(dt_s: float, walk_s: float, wait_s: float) -> tuple[tuple[float, float], ...]:
    """Walk straight at 1 m/s, turn on the spot away and back, wait, walk on a curve."""
    def steps(seconds: float) -> int:
        return int(round(seconds / dt_s))

    return (
        ((1.0, 0.0),) * steps(walk_s)
        + ((0.0, 0.5),) * steps(1.0)
        + ((0.0, -0.5),) * steps(1.0)
        + ((0.0, 0.0),) * steps(wait_s)
        + ((0.4, 0.3),) * steps(1.0)
    )


def turn_north() -> tuple[tuple[float, float], ...]:
    """West along the road's north lane, a right turn of radius 8 m, north out of sight."""
    arc = [(38.0 - 8.0 * math.sin(a), 30.5 - 8.0 * math.cos(a))
           for a in np.linspace(0.0, math.pi / 2, 12)]
    return ((70.0, 22.5), *arc, (30.0, 75.0))


def kinematic_scene() -> Scene:
    # street_town: a road along x at y [18, 24), a crosswalk at x [28, 32), grass at
    # y [12, 15) and a sidewalk at y [15, 18) south of it; the agent walks north to the kerb
    ground_map = street_town()
    start = Pose(30.0, 12.5, math.pi / 2)
    dt_s = 0.1
    movers = [
        ScriptedMover("east", -30.0, 20.0, vx_mps=8.0, length_m=4.5, width_m=1.8),
        ScriptedMover("walker", 24.0, 16.5, vx_mps=0.6, radius_m=0.3),
        PathMover("turning", turn_north(), 6.0, start_s=2.0),
    ]
    signal = ScriptedSignal("crosswalk", 28.0, 32.0, 18.0, 24.0, green_s=8.0, red_s=6.0,
                            offset_s=3.0)

    def make_world():
        return KinematicWorld(ground_map, start, movers, KinematicConfig(dt_s=dt_s), [signal])

    return Scene(make_world, ground_map, start, dt_s,
                 walk_turn_wait(dt_s, walk_s=2.5, wait_s=30.0), vehicles_stop_at_red=False)


# A 3 x 3 grid of junctions 100 m apart with traffic lights, sidewalks and crossings.
SIGNAL_GRID_ARGUMENTS = (
    "--grid", "--grid.number", "3", "--grid.length", "100", "-L", "1", "--sidewalks.guess",
    "--crossings.guess", "--walkingareas", "--tls.guess", "--tls.guess.threshold", "0",
    "--seed", "1",
)
# Cars north along B0B1 past the agent, through junction B1 (a light) on to B1B2.
NORTHBOUND_FLOW = """<routes>
  <vType id="car" vClass="passenger"/>
  <route id="north" edges="B0B1 B1B2"/>
  <flow id="north" type="car" route="north" begin="0" end="60" period="6" departSpeed="max"/>
</routes>
"""


def sumo_scene(folder: Path) -> Scene:
    import sumolib

    from rcr_sumo.sim.sumo.config import SumoConfig
    from rcr_sumo.sim.sumo.traffic import TrafficFiles
    from rcr_sumo.sim.sumo.world import SumoWorld
    from rcr_sumo.sumo_tools import run_program

    net = folder / "signals.net.xml.gz"
    run_program(["netgenerate", *SIGNAL_GRID_ARGUMENTS, "-o", net], what="a signalled grid")
    routes = folder / "north.rou.xml"
    routes.write_text(NORTHBOUND_FLOW)
    # the crossing of B0B1 south of junction B1; the agent walks north on its east sidewalk
    crossing = next(
        edge for edge in sumolib.net.readNet(str(net), withInternal=True).getEdges()
        if edge.getFunction() == "crossing"
        and {e.getID() for e in edge.getCrossingEdges()} == {"B1B0", "B0B1"}
    )
    (x0, y), (x1, _) = crossing.getLanes()[0].getShape()
    start = Pose(max(x0, x1) - 1.5, y - 10.0, math.pi / 2)
    ground_map = SemanticMap(np.zeros((2, 2), np.uint8), 1.0, (0.0, 0.0))
    config = SumoConfig(step_length_s=0.1, seed=1)
    traffic = TrafficFiles(route_paths=(routes,))
    cache_dir = folder / "cache"

    def make_world():
        return SumoWorld(net, traffic, ground_map, start, config, cache_dir=cache_dir)

    return Scene(make_world, ground_map, start, config.step_length_s,
                 walk_turn_wait(config.step_length_s, walk_s=6.0, wait_s=50.0),
                 vehicles_stop_at_red=True)


def opened(scene: Scene) -> contextlib.AbstractContextManager:
    """A new world of the scene, started: as its context manager if it is one (it holds a
    simulator to start and close), as it is otherwise."""
    world = scene.make_world()
    if hasattr(world, "__enter__"):
        return world
    return contextlib.nullcontext(world)


@pytest.fixture(
    scope="module",
    params=["kinematic", pytest.param("sumo", marks=pytest.mark.sumo)],
)
def scene(request, tmp_path_factory) -> Scene:
    if request.param == "sumo":
        return sumo_scene(tmp_path_factory.mktemp("world-contract"))
    return kinematic_scene()


# --- the recorded walk -----------------------------------------------------------------


@dataclass
class Sample:
    """What the world told after one step (or at the start, with no command yet)."""

    time_s: float
    pose: Pose
    speed_mps: float
    yaw_rate_radps: float
    command: tuple[float, float] | None
    near: list[MovingObstacle]
    far: list[MovingObstacle]
    signal_ahead: PedestrianSignal | None
    signal_at_entry: PedestrianSignal | None = None  # where the heading enters that crossing
    routes: dict[str, VehicleRoute] | None = None
    asked: tuple[str, ...] = ()  # the vehicles whose routes were asked


def _sample(world: World, command, step: int, start: Pose) -> Sample:
    pose = world.agent_pose()
    sample = Sample(world.time_s, pose, world.agent_speed_mps(), world.agent_yaw_rate_radps(),
                    command, world.nearby_obstacles(NEAR_M), world.nearby_obstacles(FAR_M),
                    world.pedestrian_signal_ahead())
    signal_at = getattr(world, "pedestrian_signal_at", None)
    if signal_at is not None and sample.signal_ahead is not None and _faces(pose, start):
        x_m, y_m = _entry_point(pose, sample.signal_ahead.distance_m)
        sample.signal_at_entry = signal_at(x_m, y_m)
    routes_of = getattr(world, "vehicle_routes", None)
    if routes_of is not None and step % ROUTES_EVERY == 0:
        sample.asked = (*(o.obstacle_id for o in sample.far if _is_box(o)), NO_SUCH_VEHICLE)
        sample.routes = routes_of(list(sample.asked), ROUTE_HORIZON_S)
    return sample


def _entry_point(pose: Pose, distance_m: float) -> tuple[float, float]:
    """Half a metre into the crossing ``distance_m`` ahead, for an agent facing it squarely
    (as both scenes start)."""
    reach_m = distance_m + 0.5
    return (pose.x_m + reach_m * math.cos(pose.yaw_rad),
            pose.y_m + reach_m * math.sin(pose.yaw_rad))


def _faces(pose: Pose, start: Pose) -> bool:
    """Is the agent heading as it started: squarely at the crossing, in both scenes?"""
    return abs(math.remainder(pose.yaw_rad - start.yaw_rad, math.tau)) < 1e-9


def _assert_pose(actual: Pose, expected: Pose) -> None:
    for name in ("x_m", "y_m", "yaw_rad"):
        assert getattr(actual, name) == pytest.approx(getattr(expected, name), abs=POSE_TOL), (
            name, actual, expected)


def _is_box(obstacle: MovingObstacle) -> bool:
    return obstacle.length_m > 0 and obstacle.width_m > 0


def record_walk(scene: Scene) -> list[Sample]:
    with opened(scene) as world:
        samples = [_sample(world, None, 0, scene.start)]
        for step, command in enumerate(scene.commands, start=1):
            world.apply_command(*command)
            world.step()
            samples.append(_sample(world, command, step, scene.start))
    return samples


@pytest.fixture(scope="module")
def walk(scene) -> list[Sample]:
    return record_walk(scene)


def _consecutive(walk: list[Sample]) -> Iterator[tuple[Sample, Sample]]:
    return zip(walk, walk[1:], strict=False)


# --- the agent and the clock -------------------------------------------------------------


def test_it_is_a_world_with_its_ground_map(scene):
    with opened(scene) as world:
        assert isinstance(world, World)
        assert world.ground_map is scene.ground_map


def test_the_agent_starts_at_rest_at_its_start_pose_at_time_zero(walk, scene):
    first = walk[0]
    assert first.pose == scene.start
    assert (first.time_s, first.speed_mps, first.yaw_rate_radps) == (0.0, 0.0, 0.0)


def test_a_command_alone_moves_nothing_and_a_step_applies_it(scene):
    with opened(scene) as world:
        world.apply_command(1.2, 0.4)
        assert world.agent_pose() == scene.start and world.time_s == 0.0
        assert world.agent_speed_mps() == 0.0
        world.step()
        _assert_pose(world.agent_pose(), unicycle_step(scene.start, 1.2, 0.4, scene.dt_s))
        assert (world.agent_speed_mps(), world.agent_yaw_rate_radps()) == (1.2, 0.4)


def test_each_step_advances_the_clock_by_one_step(walk, scene):
    for before, after in _consecutive(walk):
        assert after.time_s - before.time_s == pytest.approx(scene.dt_s, abs=TIME_TOL_S)
    assert walk[-1].time_s == pytest.approx(len(scene.commands) * scene.dt_s)


def test_the_agent_moves_as_the_unicycle_with_the_command_in_force(walk, scene):
    # the scene applies its command before every step: a world that dropped a command
    # after one step would also fail here
    for before, after in _consecutive(walk):
        speed, yaw_rate = after.command
        _assert_pose(after.pose, unicycle_step(before.pose, speed, yaw_rate, scene.dt_s))
        assert (after.speed_mps, after.yaw_rate_radps) == (speed, yaw_rate)
    assert any(s.command and s.command[1] for s in walk) and any(s.speed_mps for s in walk)


def test_a_command_that_is_not_finite_is_refused(scene):
    with opened(scene) as world:
        for command in ((math.nan, 0.0), (1.0, math.inf)):
            with pytest.raises(SimulationError):
                world.apply_command(*command)
        world.step()  # the refused commands left the agent standing
        _assert_pose(world.agent_pose(), scene.start)


# --- obstacles ---------------------------------------------------------------------------


def _centre_distance_m(obstacle: MovingObstacle, pose: Pose) -> float:
    return math.hypot(obstacle.x_m - pose.x_m, obstacle.y_m - pose.y_m)


def test_obstacles_are_those_within_the_range_by_centre(walk):
    filtered = 0
    for sample in walk:
        for obstacles, range_m in ((sample.near, NEAR_M), (sample.far, FAR_M)):
            assert all(_centre_distance_m(o, sample.pose) <= range_m for o in obstacles)
        within = [o.obstacle_id for o in sample.far
                  if _centre_distance_m(o, sample.pose) <= NEAR_M]
        assert sorted(o.obstacle_id for o in sample.near) == sorted(within), sample.time_s
        filtered += len(sample.far) - len(within)
    assert filtered > 0  # some obstacle was between the two ranges


def test_obstacles_are_well_formed_circles_or_boxes(walk):
    kinds = set()
    for sample in walk:
        ids = [o.obstacle_id for o in sample.far]
        assert len(ids) == len(set(ids)), sample.time_s
        for obstacle in sample.far:
            assert isinstance(obstacle, MovingObstacle) and isinstance(obstacle.obstacle_id, str)
            numbers = [getattr(obstacle, f.name) for f in fields(obstacle)][1:]
            assert all(isinstance(v, float | int) and math.isfinite(v) for v in numbers)
            assert min(obstacle.length_m, obstacle.width_m, obstacle.radius_m) >= 0
            assert _is_box(obstacle) or obstacle.radius_m > 0, obstacle
            kinds.add("box" if _is_box(obstacle) else "circle")
    assert "box" in kinds  # vehicles were seen


def test_obstacles_move_by_their_ground_velocity_in_metres_per_second(walk, scene):
    compared = 0
    for before, after in _consecutive(walk):
        then = {o.obstacle_id: o for o in before.far}
        for now in after.far:
            previous = then.get(now.obstacle_id)
            if previous is None:
                continue
            moved = np.array([now.x_m - previous.x_m, now.y_m - previous.y_m])
            errors = [np.hypot(*(moved - scene.dt_s * np.array([o.vx_mps, o.vy_mps])))
                      for o in (previous, now)]
            assert min(errors) <= DISPLACEMENT_TOL_M, (now, previous)
            compared += now.speed_mps > 1.0
    assert compared > 10  # moving obstacles were followed from step to step


# --- vehicle routes (optional) -----------------------------------------------------------


def _with_routes(walk: list[Sample]) -> list[Sample]:
    asked = [s for s in walk if s.routes is not None]
    if not asked:
        pytest.skip("this world tells no vehicle routes (vehicle_routes is optional)")
    return asked


def test_vehicle_routes_answer_for_the_vehicles_asked_about(walk):
    told = 0
    for sample in _with_routes(walk):
        assert set(sample.routes) <= set(sample.asked) - {NO_SUCH_VEHICLE}
        assert all(route.vehicle_id == vid for vid, route in sample.routes.items())
        told += len(sample.routes)
    assert told > 0


def test_vehicle_routes_start_at_the_front_bumper_and_go_forward(walk):
    forward = 0
    for sample in _with_routes(walk):
        seen = {o.obstacle_id: o for o in sample.far}
        for vid, route in sample.routes.items():
            path = np.asarray(route.path_xy_m)
            assert path.ndim == 2 and path.shape[1] == 2 and len(path) >= 1
            assert np.isfinite(path).all()
            vehicle = seen[vid]
            heading = np.array([math.cos(vehicle.heading_rad), math.sin(vehicle.heading_rad)])
            front = np.array([vehicle.x_m, vehicle.y_m]) + heading * vehicle.length_m / 2
            assert np.hypot(*(path[0] - front)) <= FRONT_TOL_M, (sample.time_s, vid)
            steps = np.diff(path, axis=0)
            if len(steps) and np.hypot(*steps[0]) > 0:
                assert steps[0] @ heading > 0, (sample.time_s, vid)  # not backwards
                forward += 1
    assert forward > 0


def test_vehicle_routes_tell_speeds_limits_and_red_lights_in_their_units(walk, scene):
    held = 0
    for sample in _with_routes(walk):
        seen = {o.obstacle_id: o for o in sample.far}
        for vid, route in sample.routes.items():
            vehicle = seen[vid]
            assert route.speed_mps == pytest.approx(vehicle.speed_mps, abs=1e-6)
            assert 0 <= route.speed_mps <= route.max_speed_mps
            assert route.max_accel_mps2 >= 0 and route.decel_mps2 > 0
            assert (route.length_m, route.width_m) == pytest.approx(
                (vehicle.length_m, vehicle.width_m))
            assert math.isfinite(route.red_for_s) and route.red_for_s >= 0
            if route.stop_at_m is None:
                assert route.red_for_s == 0
            else:
                assert math.isfinite(route.stop_at_m) and route.stop_at_m >= 0
                held += 1
    assert held > 0 or not scene.vehicles_stop_at_red


# --- pedestrian lights ---------------------------------------------------------------------


def _signals(walk: list[Sample]) -> list[PedestrianSignal]:
    return [s.signal_ahead for s in walk if s.signal_ahead is not None]


def test_the_light_ahead_is_well_formed(walk):
    signals = _signals(walk)
    for signal in signals:
        assert isinstance(signal, PedestrianSignal)
        assert math.isfinite(signal.distance_m) and signal.distance_m >= 0
        assert signal.state in SIGNAL_STATES
        if signal.state:
            assert signal.green == (signal.state == "green"), signal
        for seconds in (signal.seconds_to_switch, signal.seconds_since_switch):
            assert seconds is None or (math.isfinite(seconds) and seconds >= 0)
        assert math.isfinite(signal.clearance_s) and signal.clearance_s >= 0
    assert {"green", "red"} <= {signal.state for signal in signals}
    assert walk[0].signal_ahead is None  # the scene starts out of the light's sight


def test_the_light_ahead_counts_down_in_seconds_and_switches_when_due(walk, scene):
    counted = switched = 0
    for before, after in _consecutive(walk):
        a, b = before.signal_ahead, after.signal_ahead
        if a is None or b is None or a.crossing_id != b.crossing_id:
            continue
        if a.seconds_to_switch is None or b.seconds_to_switch is None:
            continue
        if a.state == b.state:
            assert a.seconds_to_switch - b.seconds_to_switch == pytest.approx(scene.dt_s,
                                                                              abs=1e-6)
            counted += 1
        else:
            assert a.seconds_to_switch <= scene.dt_s + 1e-6, (a, b)  # it was due
            switched += 1
    assert counted > 0 and switched > 0


def test_the_light_ahead_is_metres_away(walk, scene):
    # Both scenes walk straight at the crossing, facing it squarely: the distance to it,
    # along the heading or the shortest, shrinks by what the agent walks.
    walked = 0
    for before, after in _consecutive(walk):
        a, b = before.signal_ahead, after.signal_ahead
        if a is None or b is None or a.crossing_id != b.crossing_id or b.distance_m == 0:
            continue
        speed, yaw_rate = after.command
        if yaw_rate == 0 and _faces(after.pose, scene.start):
            assert a.distance_m - b.distance_m == pytest.approx(speed * scene.dt_s, abs=1e-6)
            walked += speed > 0
    assert walked > 0


def test_the_light_at_a_point_is_the_light_of_the_crossing_there(walk, scene):
    if not hasattr(scene.make_world(), "pedestrian_signal_at"):
        pytest.skip("this world tells no light at a point (pedestrian_signal_at is optional)")
    squarely = [s for s in walk if s.signal_ahead is not None and _faces(s.pose, scene.start)]
    assert squarely
    for sample in squarely:
        ahead, there = sample.signal_ahead, sample.signal_at_entry
        assert there is not None, sample.time_s  # the entry point lies in that crossing
        assert (there.crossing_id, there.green, there.state, there.seconds_to_switch) == (
            ahead.crossing_id, ahead.green, ahead.state, ahead.seconds_to_switch)
        x_m, y_m = _entry_point(sample.pose, ahead.distance_m)
        distance_m = math.hypot(x_m - sample.pose.x_m, y_m - sample.pose.y_m)
        assert there.distance_m == pytest.approx(distance_m, abs=1e-6)


# --- lifetime ------------------------------------------------------------------------------


def _comparable(sample: Sample) -> tuple:
    routes = sample.routes or {}
    paths = {vid: route.path_xy_m.tolist() for vid, route in routes.items()}
    others = {vid: replace(route, path_xy_m=None) for vid, route in routes.items()}
    return (replace(sample, routes=None), paths, others)


def test_the_same_scene_walks_the_same_way_twice(walk, scene):
    again = record_walk(scene)
    assert [_comparable(s) for s in again] == [_comparable(s) for s in walk]


def test_a_world_that_holds_a_simulator_closes_once_and_then_refuses_to_step(scene):
    world = scene.make_world()
    if not hasattr(world, "close"):
        pytest.skip("this world holds no simulator: nothing to close")
    with world:
        world.step()
    world.close()  # again: nothing happens
    with pytest.raises(SimulationError):
        world.step()
    with pytest.raises(SimulationError):
        world.nearby_obstacles(NEAR_M)
