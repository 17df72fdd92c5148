"""Signal phase arithmetic on a hand-made program (no SUMO needed).

Links: 0 and 1 are the vehicle streams of two crossing roads, 2 the pedestrian crossing
over road 1, which walks while road 0 drives.
"""

from __future__ import annotations

from rcr_sumo.sim.sumo.signal_phases import (
    PhaseNow,
    SignalState,
    clearance_after_green_s,
    red_for_s,
    same_state_s,
    signal_name,
)

PROGRAM = (
    (20.0, "GrG"),  # 0: road 0 and the walkers go
    (5.0, "Grr"),  # 1: walkers' red, road 0 still goes
    (3.0, "yrr"),  # 2: road 0's amber
    (2.0, "rrr"),  # 3: all red
    (30.0, "rGr"),  # 4: road 1 goes
    (3.0, "ryr"),  # 5
    (2.0, "rrr"),  # 6
)
WALKERS = {2}


def test_signal_names():
    assert [signal_name(c) for c in "GgyYoOrsu"] == [
        "green", "green", "yellow", "yellow", "off", "off", "red", "red", "red"]


def test_a_green_light_switches_at_its_phase_end_and_its_crossing_traffic_waits_after():
    now = PhaseNow(PROGRAM, 0, 10.0)
    state = now.pedestrian_state(":J_c0", "green", 10.0, 2, WALKERS)
    assert state == SignalState(":J_c0", "green", 10.0, 10.0, 5.0 + 3.0 + 2.0)
    assert state.green
    # road 1 (held red at the green's end) gets green 10 s after the walkers' green ends
    assert clearance_after_green_s(PROGRAM, 0, 2, WALKERS) == 10.0


def test_a_red_light_counts_every_phase_that_keeps_it_red_both_ways():
    now = PhaseNow(PROGRAM, 4, 12.0)
    state = now.pedestrian_state(":J_c0", "red", 18.0, 2, WALKERS)
    assert state.seconds_to_switch == 12.0 + 3.0 + 2.0  # phases 5 and 6, then green
    assert state.seconds_since_switch == 18.0 + 2.0 + 3.0 + 5.0  # phases 3, 2 and 1
    assert state.clearance_s == 0.0  # only a green has one
    assert same_state_s(PROGRAM, 4, 2, "red", +1) == 5.0


def test_a_vehicle_link_stays_red_to_its_next_green():
    assert red_for_s(PROGRAM, 3, 1.0, 0) == 1.0 + 30.0 + 3.0 + 2.0
    assert PhaseNow(PROGRAM, 3, 1.0).red_for_s(0) == 36.0
    assert red_for_s(PROGRAM, 0, 10.0, 0) == 0.0  # green now
    assert red_for_s(PROGRAM, 2, 1.0, 0) == 0.0  # amber is not red
    # red-yellow (u) lets no vehicle go either; stop (s) is not a light's red
    assert red_for_s(((10.0, "r"), (2.0, "u"), (20.0, "G")), 0, 4.0, 0) == 6.0
    assert red_for_s(((10.0, "r"), (2.0, "s"), (20.0, "G")), 0, 4.0, 0) == 4.0


def test_a_light_that_never_changes_is_counted_round_the_cycle_once():
    always_red = ((10.0, "r"), (5.0, "r"))
    assert red_for_s(always_red, 0, 3.0, 0) == 3.0 + 5.0
    always_green = ((10.0, "G"), (5.0, "G"))
    assert same_state_s(always_green, 0, 0, "green", +1) == 5.0
    assert same_state_s(always_green, 0, 0, "green", -1) == 5.0


def test_outside_the_program_nothing_is_known():
    assert not PhaseNow(PROGRAM, 7, 1.0).in_program
    assert not PhaseNow((), 0, 1.0).in_program
    assert PhaseNow(PROGRAM, 6, 1.0).in_program
    assert red_for_s(PROGRAM, -1, 1.0, 0) == 0.0
    assert red_for_s(PROGRAM, 3, 1.0, 9) == 0.0  # no such link


def test_the_navigator_sees_the_light_with_its_distance():
    signal = SignalState(":J_c0", "red", 4.0, 6.0).seen_from(2.5)
    assert (signal.crossing_id, signal.green, signal.distance_m) == (":J_c0", False, 2.5)
    assert (signal.state, signal.seconds_to_switch, signal.seconds_since_switch) == (
        "red", 4.0, 6.0)
