"""Signal phase arithmetic: how long a light keeps showing what it shows (no libsumo).

A light's program is a cycle of phases, each a duration and a state string with one
character per signal link (SUMO's ``r``, ``y``, ``g``/``G``, ``s``, ``u``, ``o``/``O``).
:class:`PhaseNow` is where the program is now; from it follow a pedestrian link's
:class:`SignalState` and how long a vehicle's link stays red. Both walk the cycle the same
way (:func:`_run`): from the running phase on (or back), as long as a link keeps its state.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from rcr_sumo.sim.interface import PedestrianSignal

Phases = Sequence[tuple[float, str]]  # (duration [s], state string) of each phase


@dataclass(frozen=True)
class SignalState:
    """A pedestrian light: ``state`` is ``green``, ``red``, ``yellow`` or ``off``.

    ``seconds_to_switch``: until the light shows another state (over as many phases of its
    program as keep this one); ``seconds_since_switch``: since it began showing this one;
    ``clearance_s`` (green only): how long after this green ends every vehicle stream it
    held at red stays red (the amber and all-red time of the crossing traffic).
    """

    crossing_id: str
    state: str
    seconds_to_switch: float
    seconds_since_switch: float | None = None
    clearance_s: float = 0.0

    @property
    def green(self) -> bool:
        return self.state == "green"

    def seen_from(self, distance_m: float) -> PedestrianSignal:
        """This light as the navigator sees it from ``distance_m`` away."""
        return PedestrianSignal(
            self.crossing_id, self.green, distance_m, self.seconds_to_switch, self.state,
            self.seconds_since_switch, self.clearance_s,
        )


@dataclass(frozen=True)
class PhaseNow:
    """Where a light's program is: its phases, the running one's index, the seconds left of it.

    ``index`` may be outside ``phases`` (a light switched off runs a phase of no program).
    """

    phases: Phases
    index: int
    left_s: float

    @property
    def in_program(self) -> bool:
        return 0 <= self.index < len(self.phases)

    def pedestrian_state(
        self, crossing_id: str, state: str, done_s: float, link_index: int, walkers: set[int]
    ) -> SignalState:
        """The light of a crossing's ``link_index`` showing ``state`` (its name), ``done_s``
        into the running phase; ``walkers``: the light's links of crossings."""
        phases, index = self.phases, self.index
        clearance_s = 0.0
        if state == "green":
            clearance_s = clearance_after_green_s(phases, index, link_index, walkers)
        return SignalState(
            crossing_id,
            state,
            self.left_s + same_state_s(phases, index, link_index, state, +1),
            done_s + same_state_s(phases, index, link_index, state, -1),
            clearance_s,
        )

    def red_for_s(self, link_index: int) -> float:
        return red_for_s(self.phases, self.index, self.left_s, link_index)


def signal_name(state: str) -> str:
    if state in "Gg":
        return "green"
    if state in "yY":
        return "yellow"
    if state in "oO":
        return "off"
    return "red"  # r, s (stop), u (red-yellow)


def _run(phases: Phases, index: int, direction: int, keeps: Callable[[str], bool]) -> list[int]:
    """The phases right after (``direction`` +1) or before (-1) phase ``index`` whose state
    string ``keeps`` holds for, nearest first, going round the cycle at most once."""
    kept = []
    for step in range(1, len(phases)):
        candidate = (index + direction * step) % len(phases)
        if not keeps(phases[candidate][1]):
            break
        kept.append(candidate)
    return kept


def phases_keeping(
    phases: Phases, index: int, link_index: int, state: str, direction: int
) -> list[int]:
    """The phases right after (``direction`` +1) or before (-1) phase ``index`` that keep
    showing ``state`` on the link, nearest first, going round the cycle at most once."""

    def shows_state(states: str) -> bool:
        return link_index < len(states) and signal_name(states[link_index]) == state

    return _run(phases, index, direction, shows_state)


def same_state_s(
    phases: Phases, index: int, link_index: int, state: str, direction: int
) -> float:
    """How long the phases after (+1) or before (-1) phase ``index`` keep showing ``state``."""
    return sum(phases[i][0] for i in phases_keeping(phases, index, link_index, state, direction))


def clearance_after_green_s(
    phases: Phases, index: int, link_index: int, walkers: set[int]
) -> float:
    """Seconds from the end of the green run phase ``index`` is in (for ``link_index``) to
    the first phase that gives green to a vehicle link held red at that green's end."""
    last = ([index] + phases_keeping(phases, index, link_index, "green", +1))[-1]
    end_states = phases[last][1]
    held = [i for i, c in enumerate(end_states) if c in "rs" and i not in walkers]

    def keeps_them_held(states: str) -> bool:
        return not any(states[i] in "Gg" for i in held if i < len(states))

    total_s = 0.0
    for i in _run(phases, last, +1, keeps_them_held):
        total_s += phases[i][0]
    return total_s


def red_for_s(phases: Phases, index: int, phase_left_s: float, link_index: int) -> float:
    """How long a signal link stays red (``r``, or red-yellow ``u``: no vehicle may go)
    from now: the rest of phase ``index`` and the red phases after it (round the cycle at
    most once); 0 if it is not red now."""
    if not phases or not 0 <= index < len(phases) or not _red(phases[index][1], link_index):
        return 0.0
    total_s = phase_left_s
    for i in _run(phases, index, +1, lambda states: _red(states, link_index)):
        total_s += phases[i][0]
    return total_s


def _red(states: str, link_index: int) -> bool:
    return link_index < len(states) and states[link_index] in "ru"
