"""Pedestrian lights from SUMO's traffic lights, against the net's own programs."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import sumolib

from rcr_sumo.sim.interface import Pose
from rcr_sumo.sim.sumo.config import SumoConfig
from rcr_sumo.sim.sumo.traffic import TrafficConfig, TrafficFiles, random_traffic
from rcr_sumo.sim.sumo.world import SumoWorld
from tests.sim.sumo.helpers import sumo_world

pytestmark = pytest.mark.sumo


def _static_signal(net_path: Path):
    """crossing id -> function(time_s) -> (state char, when its colour last changed, when it
    next changes, when a vehicle link red at that change gets green) [s], from the net's
    programs."""
    net = sumolib.net.readNet(
        str(net_path), withInternal=True, withPedestrianConnections=True, withPrograms=True
    )
    expected = {}
    for tls in net.getTrafficLights():
        program = next(iter(tls.getPrograms().values()))
        phases = [(float(p.duration), p.state) for p in program.getPhases()]
        walkers = {
            index for _in, out_lane, index in tls.getConnections()
            if out_lane.getEdge().getFunction() == "crossing"
        }
        for _in_lane, out_lane, index in tls.getConnections():
            if out_lane.getEdge().getFunction() == "crossing":
                expected[out_lane.getEdge().getID()] = (phases, index, walkers)

    def at(crossing_id: str, time_s: float):
        phases, index, walkers = expected[crossing_id]
        cycle = sum(d for d, _ in phases)
        # the phases of four cycles from one before time_s, as (start, end, green?, states)
        first = time_s - time_s % cycle - cycle
        spans, start = [], first
        for _ in range(4):
            for duration, state in phases:
                spans.append((start, start + duration, state[index] in "Gg", state))
                start += duration
        now = next(i for i, (a, b, _, _) in enumerate(spans) if a <= time_s < b)
        green = spans[now][2]
        begin, end = now, now
        while spans[begin - 1][2] == green:
            begin -= 1
        while spans[end + 1][2] == green:
            end += 1
        held = [i for i, c in enumerate(spans[end][3]) if c in "rs" and i not in walkers]
        released = next(a for a, _, _, states in spans[end + 1 :]
                        if any(states[i] in "Gg" for i in held))
        return ("G" if green else "r"), spans[begin][0], spans[end][1], released

    return expected, at


def test_pedestrian_signal_matches_the_traffic_light_program(signal_net, cache_dir):
    expected, at = _static_signal(signal_net)
    checked = {"green": 0, "red": 0}
    with sumo_world(TrafficFiles(), Pose(-20.0, -20.0, 0.0), cache_dir, net=signal_net) as world:
        assert set(world.signalled_crossings()) == set(expected)
        for _ in range(1200):
            world.apply_command(0.0, 0.0)
            world.step()
            now_s = world.sumo_time_s
            for crossing_id in expected:
                # a light due to switch at t still shows its old state after the step to t
                # (it reports 0 s to the switch); the new one shows from the next step
                # the light's colour, not the program's phase, is what changes
                char, since_s, switch_s, released_s = at(crossing_id, now_s - 1e-6)
                signal = world.pedestrian_signal(crossing_id)
                assert signal.state == ("green" if char in "Gg" else "red"), (crossing_id, now_s)
                assert signal.seconds_to_switch == pytest.approx(switch_s - now_s, abs=1e-6)
                assert signal.seconds_since_switch == pytest.approx(now_s - since_s, abs=1e-6)
                if signal.green:  # crossing traffic is held a while after the green ends
                    assert signal.clearance_s == pytest.approx(released_s - switch_s, abs=1e-6)
                    assert signal.clearance_s > 0
                checked[signal.state] += 1
        assert world.pedestrian_signal(":no_such_c0") is None
    assert checked["green"] > 100 and checked["red"] > 100


def test_signal_ahead_is_the_crossing_the_agent_walks_into(signal_net, cache_dir):
    # walk north on the east sidewalk of the road into junction B1 at (100, 100): the
    # crossing south of it is under the agent's feet first, then stays until it is left
    net = sumolib.net.readNet(str(signal_net), withInternal=True)
    crossing = next(e for e in net.getEdges(withInternal=True) if e.getFunction() == "crossing"
                    and {c.getID() for c in e.getCrossingEdges()} == {"B1B0", "B0B1"})
    (cx0, cy), (cx1, _) = crossing.getLanes()[0].getShape()
    start = Pose(max(cx0, cx1) - 1.5, cy - 10.0, math.pi / 2)
    seen = []
    lookahead = {"signal_lookahead_m": 5.0}
    with sumo_world(TrafficFiles(), start, cache_dir, net=signal_net, **lookahead) as world:
        assert world.pedestrian_signal_ahead() is None  # 10 m away, looking 5 m ahead
        world.apply_command(1.0, 0.0)
        for _ in range(100):
            world.step()
            signal = world.pedestrian_signal_ahead()
            seen.append(None if signal is None else (signal.crossing_id, signal.distance_m))
            if signal is not None:
                state = world.pedestrian_signal(signal.crossing_id)
                assert signal.green == state.green
                assert (signal.state, signal.seconds_to_switch) == (
                    state.state, state.seconds_to_switch)
    ids = {s[0] for s in seen if s is not None}
    assert ids == {crossing.getID()}
    distances = [s[1] for s in seen if s is not None]
    assert distances[0] == pytest.approx(5.0, abs=0.15)
    assert distances == sorted(distances, reverse=True) and distances[-1] == 0.0


@pytest.mark.slow
def test_the_navigator_crosses_a_signalled_crossing_on_green_only(signal_net, cache_dir):
    # north on the west sidewalk of the road B0-B1, over the crossing south of junction B1
    # (x 96.8 -> 103.2 at y 94.8) to the east sidewalk; the agent sets off at the end of a
    # red phase and among random traffic, so it waits for the light and for vehicles
    from rcr_sumo.maps.nets import resolve_net
    from rcr_sumo.maps.rasterise import rasterise_net
    from rcr_sumo.maps.semantic_map import Label
    from rcr_sumo.navigator import NavigationStatus, Navigator, NavigatorConfig
    from rcr_sumo.sim.perception import SensorConfig

    ground = rasterise_net(resolve_net(signal_net), resolution_m=0.5)
    traffic = random_traffic(signal_net, cache_dir, TrafficConfig(seed=3, end_s=400))
    crossing_id = ":B1_c2"
    start, goal = Pose(95.75, 82.75, math.pi / 2), (104.25, 82.75)
    assert ground.label_at(start.x_m, start.y_m) == ground.label_at(*goal) == Label.SIDEWALK
    config = NavigatorConfig(sensor=SensorConfig(range_m=20.0))
    entries, waits, on_crossing = [], set(), []
    sumo = SumoConfig(warmup_s=40.0)
    with SumoWorld(signal_net, traffic, ground, start, sumo, cache_dir=cache_dir) as world:
        signal = world.pedestrian_signal_at(100.0, 94.8)
        assert signal.crossing_id == crossing_id
        assert signal.green == world.pedestrian_signal(crossing_id).green
        assert world.pedestrian_signal_at(90.0, 80.0) is None  # no crossing there
        navigator = Navigator(world, "F goal & G(!road & !grass)", goal, config)
        was_on = False
        for _ in range(900):
            report = navigator.step()
            waits.add(report.waiting)
            pose = world.agent_pose()
            on = ground.label_at(pose.x_m, pose.y_m) == Label.CROSSWALK
            if on:
                on_crossing.append(world.crossing_ahead())
                if not was_on:
                    entries.append(world.pedestrian_signal(crossing_id).state)
            was_on = on
            assert not world.safety_report().collision
            if report.status is not NavigationStatus.RUNNING:
                break
    assert report.status is NavigationStatus.REACHED, report.reason
    assert "red signal" in waits
    assert entries == ["green"]
    assert {c[0] for c in on_crossing if c is not None} == {crossing_id}
