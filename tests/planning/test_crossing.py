"""The crossing guard's pure rules: the stretch ahead, lights, vehicle gaps, the kerb."""

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rcr_sumo.errors import ConfigError, SimulationError
from rcr_sumo.maps.semantic_map import Label
from rcr_sumo.planning import vehicle_conflicts
from rcr_sumo.planning.crossing import (
    RED_SIGNAL,
    SIGNAL_ENDING,
    VEHICLE_APPROACHING,
    CrossingConfig,
    PathSamples,
    decide_crossing,
    find_stretch,
    stopping_distance_m,
    vehicle_conflict,
)
from rcr_sumo.planning.crossing_watch import HOLD, HURRY, STEP_BACK, entered_m, watch_crossing
from rcr_sumo.planning.dwa import DwaConfig, RobotState, brake_command, remaining_path
from rcr_sumo.sim.interface import MovingObstacle, PedestrianSignal, Pose, VehicleRoute
from rcr_sumo.sim.kinematic import ScriptedSignal
from tests.sim.towns import street_town

CONFIG = CrossingConfig()
TOWN = street_town()  # crosswalk x [28, 32), road y [18, 24), sidewalks either side
ACROSS = np.array([[30.0, 16.0], [30.0, 26.0]])  # straight over the crosswalk


def _stretch(path=ACROSS, agent=None):
    agent = tuple(path[0]) if agent is None else agent
    samples = PathSamples.of(path, CONFIG.sample_step_m)
    return find_stretch(samples, samples.locate(agent), agent, TOWN.label_at, CONFIG)


def _car(x, y, vx, vy=0.0, name="car"):
    heading = math.atan2(vy, vx) if (vx or vy) else 0.0
    return MovingObstacle(name, x, y, vx, vy, heading, length_m=4.5, width_m=1.8)


def _green(seconds_left=30.0):
    return PedestrianSignal("cw", True, 1.0, seconds_left, "green")


RED = PedestrianSignal("cw", False, 1.0, 10.0, "red")


@pytest.mark.parametrize(
    "field, value",
    [
        ("min_gap_s", -1.0),
        ("clearance_m", 0.0),
        ("walk_speed_mps", 0.0),
        ("lookahead_m", math.nan),
        ("kerb_margin_m", -0.1),
        ("vehicle_range_m", math.inf),
    ],
)
def test_bad_config_is_refused(field, value):
    with pytest.raises(ConfigError, match=rf"CrossingConfig\.{field} = "):
        CrossingConfig(**{field: value})


def test_the_stretch_ahead_is_the_crosswalk_with_its_edges_along_the_path():
    stretch = _stretch()
    assert not stretch.on_crossing and stretch.crosswalk
    assert stretch.entry_m == pytest.approx(2.0, abs=CONFIG.sample_step_m)
    assert stretch.exit_m == pytest.approx(8.0, abs=CONFIG.sample_step_m)
    labels = TOWN.label_at(stretch.line_xy_m[:-1, 0], stretch.line_xy_m[:-1, 1])
    assert set(labels.tolist()) == {Label.CROSSWALK}


def test_no_stretch_along_the_sidewalk_or_beyond_the_lookahead():
    along = np.array([[5.0, 16.5], [55.0, 16.5]])
    assert _stretch(along) is None
    far = np.array([[30.0, 17.5 - CONFIG.lookahead_m - 0.5], [30.0, 26.0]])
    assert _stretch(far) is None
    assert _stretch(far, agent=(30.0, 17.5 - CONFIG.lookahead_m + 0.5)) is not None


def test_an_agent_on_the_crosswalk_is_on_the_crossing():
    stretch = _stretch(agent=(30.0, 20.0))
    assert stretch.on_crossing and stretch.entry_m == 0.0
    assert stretch.exit_m == pytest.approx(4.0, abs=CONFIG.sample_step_m)


def test_red_waits_green_goes_and_a_short_green_waits():
    stretch = _stretch()
    assert decide_crossing(stretch, 0.0, [], RED, CONFIG).reason == RED_SIGNAL
    assert not decide_crossing(stretch, 0.0, [], _green(), CONFIG).wait
    assert not decide_crossing(stretch, 0.0, [], None, CONFIG).wait  # unsignalled
    needed_s = stretch.exit_m / CONFIG.walk_speed_mps + CONFIG.signal_margin_s
    short = decide_crossing(stretch, 0.0, [], _green(needed_s - 0.5), CONFIG)
    assert short.wait and short.reason == SIGNAL_ENDING
    assert not decide_crossing(stretch, 0.0, [], _green(needed_s + 0.5), CONFIG).wait
    # the crossing traffic stays stopped a while after the green: that time counts too
    held = replace(_green(needed_s - 3.0), clearance_s=3.5)
    assert not decide_crossing(stretch, 0.0, [], held, CONFIG).wait
    released = replace(_green(needed_s - 3.0), clearance_s=2.5)
    assert decide_crossing(stretch, 0.0, [], released, CONFIG).reason == SIGNAL_ENDING
    # a green too short for the walk even from its start: go at its start, not later
    # (the window includes the walk from the hold point to the kerb: an agent that set off
    # must not stop at the kerb)
    window_s = CONFIG.fresh_green_s + CONFIG.kerb_margin_m / CONFIG.walk_speed_mps
    assert CONFIG.fresh_green_window_s == pytest.approx(window_s)
    begun = replace(released, seconds_since_switch=window_s)
    assert not decide_crossing(stretch, 0.0, [], begun, CONFIG).wait
    later = replace(released, seconds_since_switch=window_s + 0.1)
    assert decide_crossing(stretch, 0.0, [], later, CONFIG).reason == SIGNAL_ENDING
    # ... and never on red, nor into an approaching car
    assert decide_crossing(stretch, 0.0, [], replace(RED, seconds_since_switch=0.5), CONFIG).wait
    car = _car(0.0, 21.0, 10.0)
    assert decide_crossing(stretch, 0.0, [car], begun, CONFIG).reason == VEHICLE_APPROACHING


def test_on_the_crossing_or_unable_to_stop_the_agent_keeps_going_on_red():
    assert not decide_crossing(_stretch(agent=(30.0, 20.0)), 0.0, [], RED, CONFIG).wait
    stretch = _stretch()
    assert not decide_crossing(stretch, stretch.entry_m + 0.1, [], RED, CONFIG).wait
    assert decide_crossing(stretch, stretch.entry_m - 0.1, [], RED, CONFIG).wait


def test_an_approaching_vehicle_makes_the_agent_wait():
    stretch = _stretch()
    approaching = _car(0.0, 21.0, 10.0)  # at the line in 3 s, the crossing takes 8 s
    decision = decide_crossing(stretch, 0.0, [approaching], _green(), CONFIG)
    assert decision.wait and decision.reason == VEHICLE_APPROACHING
    assert decision.vehicle_id == "car"
    # on the line now, and standing on it: both in the way
    assert vehicle_conflict(stretch.line_xy_m, [_car(30.0, 21.0, 0.0)], 5.0, CONFIG)


@pytest.mark.parametrize(
    "car",
    [
        _car(36.0, 21.0, 10.0),  # past the crossing, driving away
        _car(-200.0, 21.0, 10.0),  # 23 s away: after the crossing and the gap
        _car(10.0, 21.0, 0.0),  # parked 20 m down the road
        _car(30.0, 40.0, 0.0, 10.0),  # driving north, away from the street
    ],
    ids=["away", "far", "parked", "elsewhere"],
)
def test_vehicles_that_cannot_reach_the_crossing_in_time_are_ignored(car):
    assert not decide_crossing(_stretch(), 0.0, [car], None, CONFIG).wait


def test_the_gap_covers_the_crossing_time_plus_min_gap():
    stretch = _stretch()
    horizon_s = stretch.exit_m / CONFIG.walk_speed_mps + CONFIG.min_gap_s
    # the car's front circle reaches within clearance of the line just inside or outside
    reach_m = 2.25 - 0.75 + math.hypot(0.75, 0.9) + CONFIG.clearance_m
    for margin_s, waits in ((-0.3, True), (0.3, False)):
        x0 = 30.0 - reach_m - 10.0 * (horizon_s + margin_s)
        decision = decide_crossing(stretch, 0.0, [_car(x0, 21.0, 10.0)], None, CONFIG)
        assert decision.wait is waits, margin_s


@settings(max_examples=150, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), cars=st.integers(1, 12), horizon_s=st.floats(0.5, 30.0))
def test_skipping_vehicles_whose_sweep_misses_the_line_changes_no_verdict(seed, cars, horizon_s):
    # The cut is only for speed: every verdict (and the vehicle named) is the one of
    # sampling every vehicle's prediction.
    rng = np.random.default_rng(seed)
    line = np.array([[30.0, 16.0], [30.0, 26.0]]) + rng.normal(0.0, 3.0, 2)
    vehicles = []
    for i in range(cars):  # each passes a few metres from the line at some time, or later
        velocity = rng.normal(0.0, 8.0, 2)
        passing = line[0] + rng.uniform(0, 1) * (line[1] - line[0]) + rng.normal(0.0, 3.0, 2)
        start = passing - velocity * rng.uniform(0.0, 1.5 * horizon_s)
        vehicles.append(_car(*start, *velocity, name=f"car{i}"))
    found = vehicle_conflict(line, vehicles, horizon_s, CONFIG)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(vehicle_conflicts, "_sweep_may_touch", lambda *args: True)
        sampled = vehicle_conflict(line, vehicles, horizon_s, CONFIG)
    assert (found and found.obstacle_id) == (sampled and sampled.obstacle_id)


def test_path_samples_locate_and_cut_the_path():
    path = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]])
    samples = PathSamples.of(path, 0.25)
    assert samples.s_m[-1] == pytest.approx(7.0) and np.diff(samples.s_m).max() <= 0.25
    assert samples.locate((3.2, 1.0)) == pytest.approx(4.0)
    cut = samples.between(1.0, 5.0)
    np.testing.assert_allclose(cut, [[1.0, 0.0], [3.0, 0.0], [3.0, 2.0]])
    np.testing.assert_allclose(samples.between(1.0, 1.0), [[1.0, 0.0]])
    assert remaining_path(path, (3.2, 1.0))[0] == pytest.approx([3.0, 1.0])


@pytest.mark.parametrize("speed", [0.0, 0.35, 1.0, 1.4])
def test_stopping_distance_is_what_the_brake_command_rolls(speed):
    dwa = DwaConfig()
    rolled, state = 0.0, RobotState(0.0, 0.0, 0.0, speed, 0.0)
    while state.speed_mps > 0:
        command = brake_command(state, dwa)
        rolled += command.speed_mps * dwa.dt_s
        state = RobotState(0.0, 0.0, 0.0, command.speed_mps, 0.0)
    assert stopping_distance_m(speed, dwa) == pytest.approx(rolled)


def test_scripted_signal_cycle_and_sight():
    signal = ScriptedSignal("cw", 28.0, 32.0, 18.0, 24.0, green_s=10.0, red_s=20.0, offset_s=5.0)
    assert signal.state_at(0.0) == (True, pytest.approx(5.0))
    assert signal.state_at(5.0) == (False, pytest.approx(20.0))
    assert signal.state_at(25.0) == (True, pytest.approx(10.0))
    assert signal.distance_ahead_m(Pose(30.0, 20.0, 0.0)) == 0.0
    assert signal.distance_ahead_m(Pose(30.0, 16.0, math.pi / 2)) == pytest.approx(2.0)
    assert signal.distance_ahead_m(Pose(30.0, 16.0, 0.0)) is None  # looking along the kerb
    assert signal.distance_ahead_m(Pose(30.0, 10.0, math.pi / 2)) is None  # 8 m: too far
    with pytest.raises(SimulationError):
        ScriptedSignal("bad", 1.0, 0.0, 0.0, 1.0, 10.0, 10.0)


# --- on the crossing: hurry or step back -----------------------------------------------
DWA = DwaConfig()


def _westbound(front_x_m, speed_mps, decel_mps2=0.0, lane_y_m=22.5):
    """A car in the far (westbound) lane and its route straight on along the lane."""
    car = MovingObstacle(
        "west", front_x_m + 2.25, lane_y_m, -speed_mps, 0.0, math.pi, length_m=4.5, width_m=1.8
    )
    route = VehicleRoute(
        "west", np.array([[front_x_m, lane_y_m], [0.0, lane_y_m]]), speed_mps, 14.0, 2.6,
        4.5, 1.8, decel_mps2,
    )
    return car, route


def _watch(agent_y_m, car_and_route, speed_mps=1.0, config=CONFIG, path=ACROSS):
    samples = PathSamples.of(path, config.sample_step_m)
    agent = (float(path[-1][0]), agent_y_m)
    agent_s = samples.locate(agent)
    stretch = find_stretch(samples, agent_s, agent, TOWN.label_at, config)
    back_m = entered_m(samples, agent_s, TOWN.label_at, config)
    cars = [car_and_route[0]] if car_and_route else []
    routes = {car_and_route[0].obstacle_id: car_and_route[1]} if car_and_route else {}
    return watch_crossing(
        samples, agent_s, math.pi / 2, speed_mps, stretch, back_m, cars,
        lambda horizon_s: routes, config, DWA,
    )


def test_how_far_the_agent_is_onto_the_crossing():
    samples = PathSamples.of(ACROSS, CONFIG.sample_step_m)
    for y_m in (18.5, 20.0, 23.0):
        s = samples.locate((30.0, y_m))
        assert entered_m(samples, s, TOWN.label_at, CONFIG) == pytest.approx(
            y_m - 18.0, abs=CONFIG.sample_step_m
        )


def test_just_onto_the_crosswalk_before_a_car_that_cannot_stop_the_agent_steps_back():
    escape = _watch(18.5, _westbound(40.0, 14.0))
    assert escape is not None and escape.move == STEP_BACK and escape.vehicle_id == "west"
    # back to the sidewalk, kerb_clearance_m behind the kerb
    assert escape.back_to_s_m == pytest.approx(
        2.0 - CONFIG.kerb_clearance_m, abs=CONFIG.sample_step_m
    )


@pytest.mark.parametrize(
    "path",
    [
        # replanned on the road: the path starts where the agent stands, 0.5 m onto it
        np.array([[30.0, 18.5], [30.0, 26.0]]),
        # along the kerb's edge: off the road 0.6 m back, on the road again beyond that
        np.array([[29.0, 19.0], [29.0, 17.75], [30.0, 17.75], [30.0, 26.0]]),
    ],
)
def test_with_no_kerb_to_step_back_to_on_its_path_the_agent_never_steps_back(path):
    # the car that makes an agent 0.5 m in step back to the sidewalk above; with no
    # sidewalk behind on the path (village reactive 66 and 90 at 5a40653: "stepped back"
    # to its own spot, or to a road point behind it, and stood in the lane) it does not:
    # hurrying would not clear the far lane before the car, and where it stops is out of
    # the car's way, so it holds there
    samples = PathSamples.of(path, CONFIG.sample_step_m)
    assert entered_m(samples, samples.locate((30.0, 18.5)), TOWN.label_at, CONFIG) == math.inf
    escape = _watch(18.5, _westbound(40.0, 14.0), path=path)
    assert escape is not None and escape.move == HOLD and escape.vehicle_id == "west"


def test_the_agent_holds_only_where_no_vehicle_comes():
    # 1 m in, no stepping back: the far lane's car reaches the line before the agent is
    # across; it stops 0.5 m on, 2.5 m from that car's lane centre, out of its way
    no_back = replace(CONFIG, max_step_back_m=0.2)
    assert _watch(19.0, _westbound(40.0, 14.0), config=no_back).move == HOLD
    # in the car's own lane there is no holding: on it hurries
    assert _watch(21.5, _westbound(40.0, 14.0)).move == HURRY
    # nor in the lane of a car that will not stop for it (the near lane's, 15 m off)
    hurried = _watch(19.0, _eastbound(15.0, 10.0, decel_mps2=0.5), config=no_back)
    assert hurried is not None and hurried.move == HURRY


def test_near_the_far_side_the_agent_hurries_on():
    escape = _watch(22.0, _westbound(47.75, 11.0), speed_mps=1.4)
    assert escape is not None and escape.move == HURRY


def test_no_escape_without_a_threat():
    assert _watch(18.5, None) is None
    assert _watch(18.5, _westbound(-10.0, 14.0)) is None  # already past the crosswalk
    # past the far lane, a car in the near lane is behind the agent
    assert _watch(23.0, _westbound(40.0, 14.0, lane_y_m=19.5)) is None


def _eastbound(front_x_m, speed_mps, decel_mps2):
    """A car in the near (eastbound) lane, the one the agent at y 18.5-21 stands in."""
    car = MovingObstacle(
        "east", front_x_m - 2.25, 19.5, speed_mps, 0.0, 0.0, length_m=4.5, width_m=1.8
    )
    route = VehicleRoute(
        "east", np.array([[front_x_m, 19.5], [60.0, 19.5]]), speed_mps, 14.0, 2.6, 4.5, 1.8,
        decel_mps2,
    )
    return car, route


def test_a_car_that_can_stop_in_comfort_is_no_threat_but_one_that_will_not_is():
    # the agent is all but in the car's lane: SUMO's car sees it in a second, 40 m off
    comfortable = _eastbound(-10.0, 10.0, decel_mps2=4.5)
    assert _watch(18.5, comfortable) is None
    assert _watch(18.5, comfortable, config=replace(CONFIG, vehicles_yield=False)) is not None


def test_off_the_crossing_there_is_nothing_to_watch():
    samples = PathSamples.of(ACROSS, CONFIG.sample_step_m)
    stretch = find_stretch(samples, 0.0, (30.0, 16.0), TOWN.label_at, CONFIG)
    car, route = _westbound(40.0, 14.0)
    assert not stretch.on_crossing
    assert watch_crossing(
        samples, 0.0, math.pi / 2, 1.0, stretch, 0.0, [car], lambda h: {"west": route},
        CONFIG, DWA,
    ) is None


def test_a_car_standing_by_the_line_is_held_for_the_agent_not_a_threat():
    standing = _eastbound(27.0, 0.0, decel_mps2=4.5)  # stopped at the crosswalk's edge
    assert _watch(19.0, standing) is None
    # ... unless the simulator's vehicles are not taken to yield
    assert _watch(19.0, standing, config=replace(CONFIG, vehicles_yield=False)) is not None


def test_far_into_the_crossing_the_agent_never_turns_back():
    # 3.5 m in, past max_step_back_m: the same car as above makes it hurry, not step back
    escape = _watch(21.5, _westbound(40.0, 14.0))
    assert escape is not None and escape.move == HURRY
    # just on (0.5 m), where it stepped back above, but allowed back only 0.2 m: it does
    # not turn back (it holds short of the far lane, see above)
    no_back = replace(CONFIG, max_step_back_m=0.2)
    assert _watch(18.5, _westbound(40.0, 14.0), config=no_back).move == HOLD
