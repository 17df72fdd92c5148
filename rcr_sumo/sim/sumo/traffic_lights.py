"""The town's traffic lights: which crossings they signal, and where each one's program is.

The arithmetic on a program's phases is :mod:`rcr_sumo.sim.sumo.signal_phases`; this module
reads from SUMO what it needs: the links of each light, its running program and phase.
"""

from __future__ import annotations

from collections.abc import Iterable

from rcr_sumo.sim.sumo.signal_phases import PhaseNow, Phases, SignalState, signal_name
from rcr_sumo.sim.sumo.simulation import Simulation
from rcr_sumo.sim.sumo.streets import edge_of_lane


class TrafficLights:
    """The pedestrian lights of the crossings, and the phase of any light, from SUMO."""

    def __init__(self, simulation: Simulation):
        self._simulation = simulation
        self.api = simulation.api
        self._links: dict[str, list[tuple[str, int]]] = {}  # crossing -> (light, link)
        self._walkers: dict[str, set[int]] = {}  # light -> its crossings' links
        self._programs: dict[tuple[str, str], Phases] = {}

    def read_links(self, crossing_ids: Iterable[str]) -> None:
        """Which links of which lights signal each of these crossings (once, at the start)."""
        crossings = set(crossing_ids)
        links: dict[str, list[tuple[str, int]]] = {}
        for tls_id in self.api.trafficlight.getIDList():
            for index, link_group in enumerate(self.api.trafficlight.getControlledLinks(tls_id)):
                for in_lane, out_lane, _via in link_group:
                    for lane in (in_lane, out_lane):
                        crossing = edge_of_lane(lane)  # lane ":J_c0_0" of edge ":J_c0"
                        if crossing in crossings and (tls_id, index) not in links.get(crossing, []):
                            links.setdefault(crossing, []).append((tls_id, index))
        self._links = links
        for pairs in links.values():
            for tls_id, link_index in pairs:
                self._walkers.setdefault(tls_id, set()).add(link_index)

    def signalled_crossings(self) -> tuple[str, ...]:
        return tuple(sorted(self._links))

    def pedestrian_signal(self, crossing_id: str) -> SignalState | None:
        """State of a crossing's pedestrian light and seconds to its next switch.

        None for a crossing no traffic light controls. A crossing has one link from each
        walking area; SUMO gives them the same state, the first is reported. A light due
        to switch at time t still shows its old state after the step to t, with 0 s to
        the switch; the new state shows from the next step.
        """
        links = self._links.get(crossing_id)
        if not links:
            return None
        tls_id, link_index = links[0]
        lights = self.api.trafficlight
        state = signal_name(lights.getRedYellowGreenState(tls_id)[link_index])
        now = self.phase_now(tls_id)
        if not now.in_program:  # e.g. a light switched off: this phase only
            return SignalState(crossing_id, state, now.left_s)
        done_s = max(0.0, lights.getPhaseDuration(tls_id) - now.left_s)
        return now.pedestrian_state(crossing_id, state, done_s, link_index, self._walkers[tls_id])

    def phase_now(self, tls_id: str) -> PhaseNow:
        """The light's running program, phase and the seconds left of that phase."""
        lights = self.api.trafficlight
        left_s = max(0.0, lights.getNextSwitch(tls_id) - self._simulation.sumo_time_s)
        return PhaseNow(self._phases(tls_id), lights.getPhase(tls_id), left_s)

    def _phases(self, tls_id: str) -> Phases:
        """(duration, state string) of each phase of the light's running program (cached;
        an actuated program's durations are its nominal ones)."""
        program = self.api.trafficlight.getProgram(tls_id)
        key = (tls_id, program)
        if key not in self._programs:
            logics = self.api.trafficlight.getAllProgramLogics(tls_id)
            logic = next((lg for lg in logics if lg.programID == program), None)
            self._programs[key] = (
                () if logic is None else tuple((p.duration, p.state) for p in logic.phases)
            )
        return self._programs[key]
